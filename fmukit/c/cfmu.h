/* cfmu.h: the interface between the generic co-simulation slaves (FMI 2.0: fmi2_slave.c,
 * FMI 3.0: fmi3_slave.c) and one model written in C; one model source builds with either.
 *
 * A model writes only its equations, in two hooks (the Python adapter's initialize and
 * advance, fmukit/slave.py):
 *   fmi2Status cfmu_initialize(ModelInstance *m);   at fmi2/fmi3ExitInitializationMode
 *   fmi2Status cfmu_advance(ModelInstance *m, double t, double h);   fmi2DoStep / fmi3DoStep
 * and reads/writes its variables as R(name), I(name), B(name), S(name) (Real, Integer,
 * Boolean, String), the names being those of modelDescription.xml. Those come from
 * cfmu_vars.h, which fmukit/c_slave.py generates from the model description (slot per
 * variable, start values, which variables may be set when), so the XML is the single
 * source of truth for value references and start values.
 *
 * All instance values live in one plain struct (ModelValues), which is what makes FMU
 * state get/set/serialise a memcpy: keep every piece of model state in FMI variables
 * (use causality="local" for internal states).
 *
 * The hooks speak FMI 2.0's names for status codes and types (fmi2Status, fmi2OK ..
 * fmi2Fatal, fmi2Real, fmi2Integer, fmi2Boolean). In an FMI 3.0 build (cfmu_vars.h
 * generated from an FMI 3.0 model description defines CFMU_FMI3) those names stand for
 * FMI 3.0's: its status codes have the same order and meaning (fmi3OK .. fmi3Fatal), a
 * Real is an fmi3Float64, an Integer an fmi3Int32, a Boolean an fmi3Boolean.
 */
#ifndef CFMU_H
#define CFMU_H

#include "cfmu_vars.h"  /* first: it says which FMI version this build is */
#ifdef CFMU_FMI3
#include "fmi3Functions.h"
typedef fmi3Status fmi2Status;
#define fmi2OK fmi3OK
#define fmi2Warning fmi3Warning
#define fmi2Discard fmi3Discard
#define fmi2Error fmi3Error
#define fmi2Fatal fmi3Fatal
typedef fmi3Float64 fmi2Real;
typedef fmi3Int32 fmi2Integer;
typedef fmi3Boolean fmi2Boolean;
#define fmi2True fmi3True
#define fmi2False fmi3False
#else
#include "fmi2Functions.h"
#endif

/* CFMU_STEP: co-simulation step mode; CFMU_EVENT, CFMU_CONTINUOUS: model exchange's event
 * and continuous-time modes */
typedef enum { CFMU_INSTANTIATED, CFMU_INIT, CFMU_STEP, CFMU_TERMINATED, CFMU_ERROR, CFMU_EVENT,
               CFMU_CONTINUOUS } CfmuMode;

typedef struct {
    ModelValues v;       /* every variable value: the whole FMU state */
    double time;         /* current communication point, or the last successful time [s] */
    CfmuMode mode;
    int terminate;       /* the model asks to end the simulation (FMI 2.0: fmi2GetBooleanStatus(fmi2Terminated),
                            FMI 3.0: fmi3DoStep's terminateSimulation) */
} CfmuState;

typedef struct ModelInstance {
    CfmuState s;
    double start_time, stop_time, tolerance;
    int stop_time_defined, tolerance_defined;
    char *instance_name;
    char *resource_location;     /* FMI 2.0: fmuResourceLocation URI, FMI 3.0: resourcePath, as given */
#ifdef CFMU_FMI3
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;   /* may be NULL */
#else
    const fmi2CallbackFunctions *functions;
#endif
    int logging_on;
    int outputs_stale;           /* initialization mode: a value was set since outputs were computed */
    int deferring;               /* outputs computed in initialization mode: errors wait for its exit */
#ifdef CFMU_MODEL_EXCHANGE
    int model_exchange;          /* instantiated as fmi2ModelExchange */
    int me_stale;                /* time, a state or an input changed since cfmu_me_evaluate */
#endif
} ModelInstance;

#define R(name) (m->s.v.r[V_##name])
#define I(name) (m->s.v.i[V_##name])
#define B(name) (m->s.v.b[V_##name])
#define S(name) (m->s.v.s[V_##name])

/* model hooks (defined by each model) */
fmi2Status cfmu_initialize(ModelInstance *m);
fmi2Status cfmu_advance(ModelInstance *m, double t, double h);

/* From cfmu_advance: the model reached its end at time t_end inside the step. The slave
 * reports t_end as fmi2LastSuccessfulTime and fmi2Terminated true (FMI 3.0: fmi3Discard with
 * lastSuccessfulTime t_end and terminateSimulation true); return fmi2Discard. */
#define CFMU_TERMINATE_AT(t_end) (m->s.time = (t_end), m->s.terminate = 1, fmi2Discard)

/* optional hook, if cfmu_vars.h defines CFMU_HAS_INPUT_HOOK: after every fmi2Set* / fmi3Set*
 * in step mode (outputs with direct feedthrough) */
fmi2Status cfmu_inputs_set(ModelInstance *m);

#ifdef CFMU_MODEL_EXCHANGE
/* Model-exchange hooks (FMI 2.0, when the model description has <ModelExchange>: cfmu_vars.h
 * defines CFMU_MODEL_EXCHANGE, CFMU_N_STATES, CFMU_N_EVENT_INDICATORS and the Real slots of
 * the states and their derivatives, CFMU_STATE_SLOT / CFMU_DERIVATIVE_SLOT). The states
 * are FMI variables: the slave reads and writes them in their slots. A model computes
 * with the same functions its cfmu_advance uses (one right-hand side per model).
 *
 *   cfmu_me_start(m)        after cfmu_initialize (fmi2ExitInitializationMode): the state
 *                           variables from the initialised model
 *   cfmu_me_evaluate(m)     at m->s.time from the states, inputs and discrete states: the
 *                           outputs and the derivative variables (called when a getter
 *                           needs them after fmi2SetTime, fmi2SetContinuousStates or a set)
 *   cfmu_me_event_indicators(m, z)   after cfmu_me_evaluate: z[CFMU_N_EVENT_INDICATORS]
 *   cfmu_me_event(m, &next)  event mode (fmi2NewDiscreteStates) at m->s.time: update the
 *                           discrete states; next = the next time event, or -1 for none
 *   cfmu_me_nominals(m, x)  typical magnitudes of the states (absolute tolerances) */
fmi2Status cfmu_me_start(ModelInstance *m);
fmi2Status cfmu_me_evaluate(ModelInstance *m);
void cfmu_me_event_indicators(ModelInstance *m, fmi2Real z[]);
fmi2Status cfmu_me_event(ModelInstance *m, double *next_event_time);
void cfmu_me_nominals(ModelInstance *m, fmi2Real nominal[]);
#endif

/* log through the host's callback; debug-level messages (fmi2OK) only if logging is on */
void cfmu_log(ModelInstance *m, fmi2Status status, const char *category, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

#endif
