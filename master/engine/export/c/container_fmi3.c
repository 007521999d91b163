/* The FMI 3.0 co-simulation interface of the container (container_run.c does the work):
 * no event mode, no early return, no intermediate update. Float64, Int32, Boolean and
 * String variables; the other types, FMU state, clocks, derivatives, configuration mode
 * and model exchange are not provided: each logs why and returns fmi3Error. The
 * independent variable time (value reference 0) reads the time the system is at. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "container.h"

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} host3;

static void host_log3(cx_container *c, int status, const char *category, const char *message) {
    host3 *h = (host3 *)c->host_env;
    if (h && h->log) h->log(h->env, (fmi3Status)status, category, message);
}

#define C ((cx_container *)instance)

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t n, const fmi3String categories[]) {
    (void)n; (void)categories;
    C->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference required[],
                                         size_t nRequired, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    host3 *h;
    cx_container *c;
    (void)token; (void)visible; (void)earlyReturnAllowed; (void)required; (void)nRequired; (void)intermediateUpdate;
    if (eventModeUsed || !resourcePath) {
        if (logMessage)
            logMessage(env, fmi3Error, "logStatusError",
                       eventModeUsed ? "event mode is not provided (hasEventMode is false)" : "no resourcePath");
        return NULL;
    }
    h = (host3 *)calloc(1, sizeof *h);
    h->env = env;
    h->log = logMessage;
    c = cx_instantiate(name, resourcePath, host_log3, h, loggingOn);
    if (!c) { free(h); return NULL; }
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logMessage) {
    (void)name; (void)token; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage) logMessage(env, fmi3Error, "logStatusError", "this FMU is co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    (void)name; (void)token; (void)resourcePath; (void)visible; (void)loggingOn; (void)clockUpdate; (void)lock;
    (void)unlock;
    if (logMessage) logMessage(env, fmi3Error, "logStatusError", "this FMU is co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    void *h;
    if (!instance) return;
    h = C->host_env;
    cx_free(C);
    free(h);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance;
    if (cx_setup(C, startTime, stopTimeDefined ? stopTime : C->stop) != CX_OK) return fmi3Error;
    return (fmi3Status)cx_enter(C);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { return (fmi3Status)cx_exit(C); }
fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)cx_terminate(C); }

static fmi3Status refuse(fmi3Instance instance, const char *function, const char *why) {
    cx_log(C, CX_ERROR, "%s: not provided (%s)", function, why);
    return fmi3Error;
}

fmi3Status fmi3Reset(fmi3Instance instance) { return refuse(instance, "fmi3Reset", "instantiate the FMU anew"); }

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    int st;
    (void)noSetFMUStatePriorToCurrentPoint;
    st = cx_do_step(C, t, h);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = st == CX_OK ? t + h : C->t0 + (double)C->k * C->step;
    return (fmi3Status)st;
}

/* Float64: time (value reference 0) and the exposed Real variables */
fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 values[],
                          size_t nValues) {
    size_t j;
    if (nValues < n) return refuse(instance, "fmi3GetFloat64", "arrays are not provided");
    for (j = 0; j < n; j++) {
        double r = 0; int32_t i = 0; const char *s = NULL;
        cx_exposed *e;
        if (vr[j] == 0) { values[j] = C->t0 + (double)C->k * C->step; continue; }
        e = cx_find(C, vr[j], CX_REAL, "fmi3GetFloat64");
        if (!e || cx_get_exposed(C, e, &r, &i, &s) != CX_OK) return fmi3Error;
        values[j] = r;
    }
    return fmi3OK;
}

#define GET_SET(T, KIND, NAME, OUT, IN)                                                                   \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, T values[],  \
                             size_t nValues) {                                                          \
        size_t j;                                                                                       \
        if (nValues < n) return refuse(instance, "fmi3Get" #NAME, "arrays are not provided");           \
        for (j = 0; j < n; j++) {                                                                       \
            double r = 0; int32_t i = 0; const char *s = NULL;                                          \
            cx_exposed *e = cx_find(C, vr[j], KIND, "fmi3Get" #NAME);                                   \
            if (!e || cx_get_exposed(C, e, &r, &i, &s) != CX_OK) return fmi3Error;                       \
            values[j] = OUT;                                                                            \
        }                                                                                               \
        return fmi3OK;                                                                                  \
    }                                                                                                   \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const T values[], \
                             size_t nValues) {                                                          \
        size_t j;                                                                                       \
        if (nValues < n) return refuse(instance, "fmi3Set" #NAME, "arrays are not provided");           \
        for (j = 0; j < n; j++) {                                                                       \
            cx_exposed *e = cx_find(C, vr[j], KIND, "fmi3Set" #NAME);                                   \
            if (!e || IN != CX_OK) return fmi3Error;                                                    \
        }                                                                                               \
        return fmi3OK;                                                                                  \
    }

GET_SET(fmi3Int32, CX_INT, Int32, i, cx_set_exposed(C, e, 0.0, values[j], NULL))
GET_SET(fmi3Boolean, CX_BOOL, Boolean, i != 0, cx_set_exposed(C, e, 0.0, values[j] ? 1 : 0, NULL))
GET_SET(fmi3String, CX_STRING, String, s, cx_set_exposed(C, e, 0.0, 0, values[j]))

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 values[],
                          size_t nValues) {
    size_t j;
    if (nValues < n) return refuse(instance, "fmi3SetFloat64", "arrays are not provided");
    for (j = 0; j < n; j++) {
        cx_exposed *e = cx_find(C, vr[j], CX_REAL, "fmi3SetFloat64");
        if (!e || cx_set_exposed(C, e, values[j], 0, NULL) != CX_OK) return fmi3Error;
    }
    return fmi3OK;
}

/* the types no exposed variable has */
#define NO_TYPE(T, NAME)                                                                                 \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, T values[], \
                             size_t nValues) {                                                         \
        (void)vr; (void)n; (void)values; (void)nValues;                                                \
        return refuse(instance, "fmi3Get" #NAME, "no variable of this type");                          \
    }                                                                                                  \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const T values[], \
                             size_t nValues) {                                                         \
        (void)vr; (void)n; (void)values; (void)nValues;                                                \
        return refuse(instance, "fmi3Set" #NAME, "no variable of this type");                          \
    }
NO_TYPE(fmi3Float32, Float32)
NO_TYPE(fmi3Int8, Int8)
NO_TYPE(fmi3UInt8, UInt8)
NO_TYPE(fmi3Int16, Int16)
NO_TYPE(fmi3UInt16, UInt16)
NO_TYPE(fmi3UInt32, UInt32)
NO_TYPE(fmi3Int64, Int64)
NO_TYPE(fmi3UInt64, UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)vr; (void)n; (void)sizes; (void)values; (void)nValues;
    return refuse(instance, "fmi3GetBinary", "no variable of this type");
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)vr; (void)n; (void)sizes; (void)values; (void)nValues;
    return refuse(instance, "fmi3SetBinary", "no variable of this type");
}

#define NO_EVENTS "hasEventMode is false"
#define NO_CLOCKS "the FMU has no clocks"
#define NO_STATE "canGetAndSetFMUState is false"
#define CS_ONLY "the FMU is co-simulation only"
#define NO_DERIVATIVES "providesDirectionalDerivatives and providesAdjointDerivatives are false"
#define UNUSED4(a, b, c, d) (void)(a); (void)(b); (void)(c); (void)(d)

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return refuse(instance, "fmi3EnterEventMode", NO_EVENTS); }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return refuse(instance, "fmi3EnterStepMode", NO_EVENTS); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return refuse(instance, "fmi3EnterConfigurationMode", "the FMU has no structural parameters");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return refuse(instance, "fmi3ExitConfigurationMode", "the FMU has no structural parameters");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return refuse(instance, "fmi3EvaluateDiscreteStates", NO_EVENTS);
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c,
                                    fmi3Boolean *d, fmi3Boolean *e, fmi3Float64 *f) {
    UNUSED4(a, b, c, d); (void)e; (void)f;
    return refuse(instance, "fmi3UpdateDiscreteStates", NO_EVENTS);
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock values[]) {
    (void)vr; (void)n; (void)values; return refuse(instance, "fmi3GetClock", NO_CLOCKS);
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[]) {
    (void)vr; (void)n; (void)values; return refuse(instance, "fmi3SetClock", NO_CLOCKS);
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 iv[],
                                  fmi3IntervalQualifier q[]) {
    UNUSED4(vr, n, iv, q); return refuse(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],
                                   fmi3UInt64 r[], fmi3IntervalQualifier q[]) {
    UNUSED4(vr, n, c, r); (void)q; return refuse(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]) {
    (void)vr; (void)n; (void)s; return refuse(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],
                                fmi3UInt64 r[]) {
    UNUSED4(vr, n, c, r); return refuse(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 iv[]) {
    (void)vr; (void)n; (void)iv; return refuse(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 c[], const fmi3UInt64 r[]) {
    UNUSED4(vr, n, c, r); return refuse(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[]) {
    (void)vr; (void)n; (void)s; return refuse(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[],
                                const fmi3UInt64 r[]) {
    UNUSED4(vr, n, c, r); return refuse(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clock, fmi3Float64 t) {
    (void)clock; (void)t; return refuse(instance, "fmi3ActivateModelPartition", NO_CLOCKS);
}
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n; return refuse(instance, "fmi3GetNumberOfVariableDependencies", "see the model description");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t e[],
                                       fmi3ValueReference i[], size_t l[], fmi3DependencyKind k[], size_t n) {
    UNUSED4(dependent, e, i, l); (void)k; (void)n;
    return refuse(instance, "fmi3GetVariableDependencies", "see the model description");
}
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s) {
    (void)s; return refuse(instance, "fmi3GetFMUState", NO_STATE);
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s) {
    (void)s; return refuse(instance, "fmi3SetFMUState", NO_STATE);
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *s) {
    (void)s; return refuse(instance, "fmi3FreeFMUState", NO_STATE);
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState s, size_t *n) {
    (void)s; (void)n; return refuse(instance, "fmi3SerializedFMUStateSize", NO_STATE);
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState s, fmi3Byte b[], size_t n) {
    (void)s; (void)b; (void)n; return refuse(instance, "fmi3SerializeFMUState", NO_STATE);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte b[], size_t n, fmi3FMUState *s) {
    (void)s; (void)b; (void)n; return refuse(instance, "fmi3DeserializeFMUState", NO_STATE);
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
                                        fmi3Float64 r[], size_t nr) {
    UNUSED4(u, nu, k, nk); UNUSED4(s, ns, r, nr);
    return refuse(instance, "fmi3GetDirectionalDerivative", NO_DERIVATIVES);
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
                                    fmi3Float64 r[], size_t nr) {
    UNUSED4(u, nu, k, nk); UNUSED4(s, ns, r, nr);
    return refuse(instance, "fmi3GetAdjointDerivative", NO_DERIVATIVES);
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 order[], fmi3Float64 values[], size_t nValues) {
    UNUSED4(vr, n, order, values); (void)nValues;
    return refuse(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return refuse(instance, "fmi3EnterContinuousTimeMode", CS_ONLY);
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSet, fmi3Boolean *enter,
                                       fmi3Boolean *terminate) {
    (void)noSet; (void)enter; (void)terminate; return refuse(instance, "fmi3CompletedIntegratorStep", CS_ONLY);
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) { (void)t; return refuse(instance, "fmi3SetTime", CS_ONLY); }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n) {
    (void)x; (void)n; return refuse(instance, "fmi3SetContinuousStates", CS_ONLY);
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 d[], size_t n) {
    (void)d; (void)n; return refuse(instance, "fmi3GetContinuousStateDerivatives", CS_ONLY);
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 e[], size_t n) {
    (void)e; (void)n; return refuse(instance, "fmi3GetEventIndicators", CS_ONLY);
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) {
    (void)x; (void)n; return refuse(instance, "fmi3GetContinuousStates", CS_ONLY);
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) {
    (void)x; (void)n; return refuse(instance, "fmi3GetNominalsOfContinuousStates", CS_ONLY);
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    (void)n; return refuse(instance, "fmi3GetNumberOfEventIndicators", CS_ONLY);
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    (void)n; return refuse(instance, "fmi3GetNumberOfContinuousStates", CS_ONLY);
}
