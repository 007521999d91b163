/* fmi2_slave.c: generic FMI 2.0 co-simulation slave shared by every C FMU of the project.
 *
 * Everything that is not a model's equations: instantiation, the FMI state machine,
 * get/set by value reference (checked against the causality/variability rules of
 * FMI 2.0 section 4.2.4), doStep calling the model hook, FMU state get/set/serialise
 * (a memcpy of CfmuState), logging through the host's callback. Compiled together with
 * one model file by fmukit/c_slave.py, which also generates cfmu_vars.h and passes
 * -DCFMU_GUID="..." from the model description.
 *
 * When the model description also has <ModelExchange> (cfmu_vars.h defines
 * CFMU_MODEL_EXCHANGE) the same binary is an FMI 2.0 model-exchange FMU too, chosen by
 * fmi2Instantiate's fmuType: event and continuous-time modes, fmi2SetTime,
 * fmi2Get/SetContinuousStates, fmi2GetDerivatives, fmi2GetEventIndicators,
 * fmi2NewDiscreteStates, fmi2CompletedIntegratorStep, on the model's cfmu_me_* hooks
 * (cfmu.h). The outputs and derivatives are evaluated lazily: once after the time, a
 * state or an input changed, when a getter needs them.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CFMU_TABLES
#include "cfmu.h"
#include "cfmu_slave.h"

#ifndef CFMU_GUID
#error "CFMU_GUID must be defined (fmukit/c_slave.py passes it from modelDescription.xml)"
#endif

#define STATE_MAGIC 0x43464d55u  /* "CFMU" */

void cfmu_log(ModelInstance *m, fmi2Status status, const char *category, const char *fmt, ...) {
    char buffer[1024];
    va_list args;
    if (!m || !m->functions || !m->functions->logger) return;
    if (status == fmi2OK && !m->logging_on) return;
    if (status > fmi2Warning && m->deferring) return;  /* reported by fmi2ExitInitializationMode */
    va_start(args, fmt);
    vsnprintf(buffer, sizeof buffer, fmt, args);
    va_end(args);
    m->functions->logger(m->functions->componentEnvironment, m->instance_name, status, category, buffer);
}

/* ---- inquiry, logging ------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    ModelInstance *m = (ModelInstance *)c;
    (void)nCategories; (void)categories;
    if (!allowed(m, "fmi2SetDebugLogging", M_ANY)) return fmi2Error;
    m->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

/* ---- creation, destruction ------------------------------------------------------------- */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    ModelInstance *m;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->functions = functions;
    m->logging_on = loggingOn ? 1 : 0;
    m->instance_name = copy_string(instanceName);
    m->resource_location = copy_string(fmuResourceLocation);
    if (!m->instance_name || !m->resource_location) goto error;
#ifdef CFMU_MODEL_EXCHANGE
    m->model_exchange = fmuType == fmi2ModelExchange;
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        cfmu_log(m, fmi2Error, "logStatusError", "fmi2Instantiate: fmuType %d is neither co-simulation nor "
                 "model exchange", (int)fmuType);
        goto error;
    }
#else
    if (fmuType != fmi2CoSimulation) {
        cfmu_log(m, fmi2Error, "logStatusError", "fmi2Instantiate: only co-simulation is supported");
        goto error;
    }
#endif
    if (!fmuGUID || strcmp(fmuGUID, CFMU_GUID) != 0) {
        cfmu_log(m, fmi2Error, "logStatusError", "fmi2Instantiate: GUID %s does not match the binary's %s",
                 fmuGUID ? fmuGUID : "(null)", CFMU_GUID);
        goto error;
    }
    reset_values(m);
    return m;
error:
    free(m->instance_name);
    free(m->resource_location);
    free(m);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (!m) return;
    free(m->instance_name);
    free(m->resource_location);
    free(m);
}

/* ---- initialisation, termination ------------------------------------------------------- */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2SetupExperiment", M_INST)) return fmi2Error;
    m->tolerance_defined = toleranceDefined ? 1 : 0;
    m->tolerance = tolerance;
    m->start_time = startTime;
    m->stop_time_defined = stopTimeDefined ? 1 : 0;
    m->stop_time = stopTime;
    m->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2EnterInitializationMode", M_INST)) return fmi2Error;
    m->s.mode = CFMU_INIT;
    m->outputs_stale = 1;
    return fmi2OK;
}

/* In initialization mode a host may read outputs (libcosim does): compute them from the
 * parameters and inputs set so far, as fmukit/slave.py does for the Python units. A bad
 * value found here leaves the outputs as they were and is reported (logged, fmi2Error) by
 * fmi2ExitInitializationMode, once the values are final. */
static fmi2Status refresh_initial_outputs(ModelInstance *m) {
    fmi2Status status;
    ModelValues saved = m->s.v;
    m->outputs_stale = 0;
    m->deferring = 1;
    status = cfmu_initialize(m);
    m->deferring = 0;
    if (status > fmi2Warning) m->s.v = saved;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    fmi2Status status;
    if (!allowed(m, "fmi2ExitInitializationMode", M_INIT)) return fmi2Error;
    m->outputs_stale = 0;
    status = cfmu_initialize(m);
    if (status > fmi2Warning) { m->s.mode = CFMU_ERROR; return status; }
    m->s.mode = CFMU_STEP;
#ifdef CFMU_MODEL_EXCHANGE
    if (m->model_exchange) {   /* model exchange: event mode, the state variables set */
        fmi2Status started = cfmu_me_start(m);
        if (started > fmi2Warning) { m->s.mode = CFMU_ERROR; return started; }
        if (started > status) status = started;
        m->s.mode = CFMU_EVENT;
        m->me_stale = 1;
    }
#endif
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2Terminate", M_RUN)) return fmi2Error;
    m->s.mode = CFMU_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2Reset", M_ANY)) return fmi2Error;
    reset_values(m);
    m->s.time = m->start_time = 0.0;
    return fmi2OK;
}

/* ---- model exchange: the outputs and derivatives at the current time and states ---------- */
#ifdef CFMU_MODEL_EXCHANGE
static fmi2Status me_refresh(ModelInstance *m) {
    fmi2Status status;
    if (!m->model_exchange || !m->me_stale || !(m->s.mode == CFMU_EVENT || m->s.mode == CFMU_CONTINUOUS))
        return fmi2OK;
    status = cfmu_me_evaluate(m);
    if (status > fmi2Warning) { m->s.mode = CFMU_ERROR; return status; }
    m->me_stale = 0;
    return status;
}
#define ME_REFRESH(m) (me_refresh(m) > fmi2Warning)
#define ME_CHANGED(m) ((m)->me_stale = 1)
#else
#define ME_REFRESH(m) 0
#define ME_CHANGED(m) ((void)0)
#endif

/* ---- get / set by value reference ------------------------------------------------------- */
#define GET_SET(Type, fmiType, TABLE, field)                                                   \
fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,          \
                         fmiType value[]) {                                                    \
    ModelInstance *m = (ModelInstance *)c;                                                     \
    size_t k;                                                                                  \
    if (!allowed(m, "fmi2Get" #Type, M_ANY)) return fmi2Error;                                \
    if (m->outputs_stale && refresh_initial_outputs(m) > fmi2Warning) return fmi2Error;       \
    if (ME_REFRESH(m)) return fmi2Error;                                                       \
    for (k = 0; k < nvr; k++) {                                                                \
        long slot = find_slot(TABLE, vr[k]);                       \
        if (slot < 0) {                                                                        \
            char text[32]; snprintf(text, sizeof text, "%u", (unsigned)vr[k]);                 \
            return fail(m, "fmi2Get" #Type ": unknown value reference %s", text);              \
        }                                                                                      \
        value[k] = m->s.v.field[slot];                                                         \
    }                                                                                          \
    return fmi2OK;                                                                             \
}                                                                                              \
fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,          \
                         const fmiType value[]) {                                              \
    ModelInstance *m = (ModelInstance *)c;                                                     \
    size_t k;                                                                                  \
    if (!allowed(m, "fmi2Set" #Type, M_INST | M_INIT | M_RUN)) return fmi2Error;              \
    for (k = 0; k < nvr; k++) {                                                                \
        long slot = find_slot(TABLE, vr[k]);                       \
        unsigned need = IN_RUN(m->s.mode) ? SET_IN_STEP : SET_BEFORE_STEP;                     \
        if (slot < 0) {                                                                        \
            char text[32]; snprintf(text, sizeof text, "%u", (unsigned)vr[k]);                 \
            return fail(m, "fmi2Set" #Type ": unknown value reference %s", text);              \
        }                                                                                      \
        if (!(CFMU_##TABLE##_SET[slot] & need)) {                                              \
            cfmu_log(m, fmi2Error, "logStatusError", "fmi2Set" #Type ": variable %s cannot be set in %s mode", \
                     CFMU_##TABLE##_NAME[slot], mode_name(m->s.mode));                        \
            m->s.mode = CFMU_ERROR;                                                            \
            return fmi2Error;                                                                  \
        }                                                                                      \
        m->s.v.field[slot] = value[k];                                                         \
    }                                                                                          \
    m->outputs_stale = m->s.mode == CFMU_INIT;                                                 \
    ME_CHANGED(m);                                                                             \
    return INPUTS_SET(m);                                                                      \
}

GET_SET(Real, fmi2Real, REAL, r)
GET_SET(Integer, fmi2Integer, INTEGER, i)
GET_SET(Boolean, fmi2Boolean, BOOLEAN, b)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t k;
    if (!allowed(m, "fmi2GetString", M_ANY)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        long slot = find_slot(STRING, vr[k]);
        if (slot < 0) return fail(m, "fmi2GetString: unknown value reference %s", "");
        value[k] = m->s.v.s[slot];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t k;
    if (!allowed(m, "fmi2SetString", M_INST | M_INIT | M_RUN)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        long slot = find_slot(STRING, vr[k]);
        unsigned need = IN_RUN(m->s.mode) ? SET_IN_STEP : SET_BEFORE_STEP;
        if (slot < 0) return fail(m, "fmi2SetString: unknown value reference %s", "");
        if (!(CFMU_STRING_SET[slot] & need)) return fail(m, "fmi2SetString: variable %s cannot be set now", CFMU_STRING_NAME[slot]);
        if (!value[k] || strlen(value[k]) >= CFMU_STRING_MAX)
            return fail(m, "fmi2SetString: value of %s is NULL or too long", CFMU_STRING_NAME[slot]);
        strcpy(m->s.v.s[slot], value[k]);
    }
    return fmi2OK;
}

/* ---- FMU state: a copy of CfmuState --------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    ModelInstance *m = (ModelInstance *)c;
    CfmuState *copy;
    if (!allowed(m, "fmi2GetFMUstate", M_INST | M_INIT | M_RUN | M_TERM)) return fmi2Error;
    copy = *state ? (CfmuState *)*state : malloc(sizeof *copy);  /* reuse a given state */
    if (!copy) return fail(m, "fmi2GetFMUstate: %s", "out of memory");
    memcpy(copy, &m->s, sizeof *copy);
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2SetFMUstate", M_INST | M_INIT | M_RUN | M_TERM)) return fmi2Error;
    if (!state) return fail(m, "fmi2SetFMUstate: %s", "NULL state");
    memcpy(&m->s, state, sizeof m->s);
    ME_CHANGED(m);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state && *state) { free(*state); *state = NULL; }
    return fmi2OK;
}

/* serialised form: magic, size of CfmuState, the GUID (so a foreign state is refused), state */
#define HEADER_SIZE (2 * sizeof(unsigned) + sizeof CFMU_GUID)

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c; (void)state;
    *size = HEADER_SIZE + sizeof(CfmuState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    ModelInstance *m = (ModelInstance *)c;
    unsigned header[2] = {STATE_MAGIC, (unsigned)sizeof(CfmuState)};
    if (!m || !state) return fmi2Error;
    if (size < HEADER_SIZE + sizeof(CfmuState)) return fail(m, "fmi2SerializeFMUstate: %s", "buffer too small");
    memcpy(bytes, header, sizeof header);
    memcpy(bytes + sizeof header, CFMU_GUID, sizeof CFMU_GUID);
    memcpy(bytes + HEADER_SIZE, state, sizeof(CfmuState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    ModelInstance *m = (ModelInstance *)c;
    unsigned header[2];
    CfmuState *copy;
    if (!m) return fmi2Error;
    if (size != HEADER_SIZE + sizeof(CfmuState)) return fail(m, "fmi2DeSerializeFMUstate: %s", "wrong size");
    memcpy(header, bytes, sizeof header);
    if (header[0] != STATE_MAGIC || header[1] != sizeof(CfmuState)
        || memcmp(bytes + sizeof header, CFMU_GUID, sizeof CFMU_GUID) != 0)
        return fail(m, "fmi2DeSerializeFMUstate: %s", "not a state of this FMU");
    copy = malloc(sizeof *copy);
    if (!copy) return fail(m, "fmi2DeSerializeFMUstate: %s", "out of memory");
    memcpy(copy, bytes + HEADER_SIZE, sizeof *copy);
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return fail((ModelInstance *)c, "fmi2GetDirectionalDerivative: %s", "not provided");
}

/* ---- co-simulation ------------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((ModelInstance *)c, "fmi2SetRealInputDerivatives: %s", "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((ModelInstance *)c, "fmi2GetRealOutputDerivatives: %s", "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ModelInstance *m = (ModelInstance *)c;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(m, "fmi2DoStep", M_STEP)) return fmi2Error;
    if (!(communicationStepSize > 0.0)) {
        cfmu_log(m, fmi2Error, "logStatusError", "fmi2DoStep: communicationStepSize %g s must be > 0",
                 communicationStepSize);
        return fmi2Error;
    }
    status = cfmu_advance(m, currentCommunicationPoint, communicationStepSize);
    if (status > fmi2Warning) {
        if (status != fmi2Discard) m->s.mode = CFMU_ERROR;
        if (status == fmi2Discard && !m->s.terminate) m->s.time = currentCommunicationPoint;
        return status;
    }
    m->s.time = currentCommunicationPoint + communicationStepSize;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return fail((ModelInstance *)c, "fmi2CancelStep: %s", "steps are never asynchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    cfmu_log((ModelInstance *)c, fmi2Error, "logStatusError", "fmi2GetStatus: steps are never asynchronous");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ModelInstance *m = (ModelInstance *)c;
    if (!m) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = m->s.time; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ModelInstance *m = (ModelInstance *)c;
    if (!m) return fmi2Error;
    if (s == fmi2Terminated) { *value = m->s.terminate ? fmi2True : fmi2False; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}


/* ---- model exchange ----------------------------------------------------------------- */
#ifdef CFMU_MODEL_EXCHANGE
#include "fmi2_model_exchange.h"
#endif
