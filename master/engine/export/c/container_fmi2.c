/* The FMI 2.0 co-simulation interface of the container (container_run.c does the work).
 * Not provided (canGetAndSetFMUstate false, no derivatives): FMU state, directional and
 * input/output derivatives, asynchronous steps, reset; each logs why and returns fmi2Error. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "container.h"

typedef struct {
    fmi2CallbackFunctions callbacks;
} host2;

static void host_log2(cx_container *c, int status, const char *category, const char *message) {
    host2 *h = (host2 *)c->host_env;
    char text[4096];
    size_t n = 0;
    const char *p;
    if (!h || !h->callbacks.logger) return;
    for (p = message; *p && n + 2 < sizeof text; p++) {   /* the host formats it: '%' doubled */
        if (*p == '%') text[n++] = '%';
        text[n++] = *p;
    }
    text[n] = 0;
    h->callbacks.logger(h->callbacks.componentEnvironment, c->instance_name, (fmi2Status)status, category, text);
}

#define C ((cx_container *)c)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    (void)n; (void)categories;
    C->logging_on = loggingOn != 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    host2 *h;
    cx_container *c;
    char path[4096];
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    h = (host2 *)calloc(1, sizeof *h);
    h->callbacks = *functions;
    if (type != fmi2CoSimulation || !location || cx_path_from_uri(location, path, sizeof path) != 0) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          type != fmi2CoSimulation ? "this FMU is co-simulation only"
                                                   : "fmuResourceLocation is not a file URI");
        free(h);
        return NULL;
    }
    c = cx_instantiate(name, path, host_log2, h, loggingOn != 0);
    if (!c) { free(h); return NULL; }
    (void)guid;
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    void *h;
    if (!c) return;
    h = C->host_env;
    cx_free(C);
    free(h);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance;
    return (fmi2Status)cx_setup(C, startTime, stopTimeDefined ? stopTime : C->stop);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!C->set_up && cx_setup(C, C->start, C->stop) != CX_OK) return fmi2Error;
    return (fmi2Status)cx_enter(C);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return (fmi2Status)cx_exit(C); }
fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)cx_terminate(C); }

static fmi2Status refuse(fmi2Component c, const char *function, const char *why) {
    cx_log(C, CX_ERROR, "%s: not provided (%s)", function, why);
    return fmi2Error;
}

fmi2Status fmi2Reset(fmi2Component c) { return refuse(c, "fmi2Reset", "instantiate the FMU anew"); }

/* get and set: one exposed variable per value reference */
#define GET_SET(T, KIND, NAME)                                                                          \
    fmi2Status fmi2Get##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, T value[]) {      \
        size_t j;                                                                                     \
        for (j = 0; j < n; j++) {                                                                     \
            cx_exposed *e = cx_find(C, vr[j], KIND, "fmi2Get" #NAME);                                 \
            double r = 0; int32_t i = 0; const char *s = NULL;                                        \
            if (!e || cx_get_exposed(C, e, &r, &i, &s) != CX_OK) return fmi2Error;                     \
            CONVERT_OUT(value[j]);                                                                    \
        }                                                                                             \
        return fmi2OK;                                                                                \
    }                                                                                                 \
    fmi2Status fmi2Set##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T value[]) { \
        size_t j;                                                                                     \
        for (j = 0; j < n; j++) {                                                                     \
            cx_exposed *e = cx_find(C, vr[j], KIND, "fmi2Set" #NAME);                                 \
            if (!e || CONVERT_IN(value[j]) != CX_OK) return fmi2Error;                                \
        }                                                                                             \
        return fmi2OK;                                                                                \
    }

#define CONVERT_OUT(x) (x) = r
#define CONVERT_IN(x) cx_set_exposed(C, e, (x), 0, NULL)
GET_SET(fmi2Real, CX_REAL, Real)
#undef CONVERT_OUT
#undef CONVERT_IN
#define CONVERT_OUT(x) (x) = i
#define CONVERT_IN(x) cx_set_exposed(C, e, 0.0, (x), NULL)
GET_SET(fmi2Integer, CX_INT, Integer)
#undef CONVERT_OUT
#undef CONVERT_IN
#define CONVERT_OUT(x) (x) = i ? fmi2True : fmi2False
#define CONVERT_IN(x) cx_set_exposed(C, e, 0.0, (x) != 0, NULL)
GET_SET(fmi2Boolean, CX_BOOL, Boolean)
#undef CONVERT_OUT
#undef CONVERT_IN
#define CONVERT_OUT(x) (x) = s
#define CONVERT_IN(x) cx_set_exposed(C, e, 0.0, 0, (x))
GET_SET(fmi2String, CX_STRING, String)
#undef CONVERT_OUT
#undef CONVERT_IN

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)cx_do_step(C, t, h);
}

fmi2Status fmi2CancelStep(fmi2Component c) { return refuse(c, "fmi2CancelStep", "doStep never runs asynchronously"); }

#define NO_STATE "canGetAndSetFMUstate is false"
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return refuse(c, "fmi2GetFMUstate", NO_STATE); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return refuse(c, "fmi2SetFMUstate", NO_STATE); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return refuse(c, "fmi2FreeFMUstate", NO_STATE); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n; return refuse(c, "fmi2SerializedFMUstateSize", NO_STATE);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n; return refuse(c, "fmi2SerializeFMUstate", NO_STATE);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)s; (void)b; (void)n; return refuse(c, "fmi2DeSerializeFMUstate", NO_STATE);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return refuse(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return refuse(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return refuse(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value; return refuse(c, "fmi2GetStatus", "doStep never returns fmi2Pending");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s == fmi2LastSuccessfulTime) { *value = C->t0 + (double)C->k * C->step; return fmi2OK; }
    return refuse(c, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value; return refuse(c, "fmi2GetIntegerStatus", "no integer status");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (s == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    return refuse(c, "fmi2GetBooleanStatus", "only fmi2Terminated");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value; return refuse(c, "fmi2GetStringStatus", "no string status");
}
