/* The generic C slave (fmukit/c/fmi2_slave.c) with every fmi2 function wrapped: each
 * call is appended to the file named by the environment variable CFMU_CALL_LOG as
 * "FUNCTION STATUS" (STATUS -1 for functions without a status), then the slave's own
 * function answers. A test reads the file to see which calls the master made, in order,
 * e.g. that none follows an fmi2Fatal. Compiled with a model source of cfmu.h's hooks. */
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

/* the slave's functions get the prefix slave_ (its file includes fmi2Functions.h again,
 * which the include guard skips, so these renames stand while it is compiled) */
#undef fmi2GetTypesPlatform
#undef fmi2GetVersion
#undef fmi2SetDebugLogging
#undef fmi2Instantiate
#undef fmi2FreeInstance
#undef fmi2SetupExperiment
#undef fmi2EnterInitializationMode
#undef fmi2ExitInitializationMode
#undef fmi2Terminate
#undef fmi2Reset
#undef fmi2GetReal
#undef fmi2GetInteger
#undef fmi2GetBoolean
#undef fmi2GetString
#undef fmi2SetReal
#undef fmi2SetInteger
#undef fmi2SetBoolean
#undef fmi2SetString
#undef fmi2GetFMUstate
#undef fmi2SetFMUstate
#undef fmi2FreeFMUstate
#undef fmi2SerializedFMUstateSize
#undef fmi2SerializeFMUstate
#undef fmi2DeSerializeFMUstate
#undef fmi2GetDirectionalDerivative
#undef fmi2SetRealInputDerivatives
#undef fmi2GetRealOutputDerivatives
#undef fmi2DoStep
#undef fmi2CancelStep
#undef fmi2GetStatus
#undef fmi2GetRealStatus
#undef fmi2GetIntegerStatus
#undef fmi2GetBooleanStatus
#undef fmi2GetStringStatus

#define fmi2GetTypesPlatform slave_fmi2GetTypesPlatform
#define fmi2GetVersion slave_fmi2GetVersion
#define fmi2SetDebugLogging slave_fmi2SetDebugLogging
#define fmi2Instantiate slave_fmi2Instantiate
#define fmi2FreeInstance slave_fmi2FreeInstance
#define fmi2SetupExperiment slave_fmi2SetupExperiment
#define fmi2EnterInitializationMode slave_fmi2EnterInitializationMode
#define fmi2ExitInitializationMode slave_fmi2ExitInitializationMode
#define fmi2Terminate slave_fmi2Terminate
#define fmi2Reset slave_fmi2Reset
#define fmi2GetReal slave_fmi2GetReal
#define fmi2GetInteger slave_fmi2GetInteger
#define fmi2GetBoolean slave_fmi2GetBoolean
#define fmi2GetString slave_fmi2GetString
#define fmi2SetReal slave_fmi2SetReal
#define fmi2SetInteger slave_fmi2SetInteger
#define fmi2SetBoolean slave_fmi2SetBoolean
#define fmi2SetString slave_fmi2SetString
#define fmi2GetFMUstate slave_fmi2GetFMUstate
#define fmi2SetFMUstate slave_fmi2SetFMUstate
#define fmi2FreeFMUstate slave_fmi2FreeFMUstate
#define fmi2SerializedFMUstateSize slave_fmi2SerializedFMUstateSize
#define fmi2SerializeFMUstate slave_fmi2SerializeFMUstate
#define fmi2DeSerializeFMUstate slave_fmi2DeSerializeFMUstate
#define fmi2GetDirectionalDerivative slave_fmi2GetDirectionalDerivative
#define fmi2SetRealInputDerivatives slave_fmi2SetRealInputDerivatives
#define fmi2GetRealOutputDerivatives slave_fmi2GetRealOutputDerivatives
#define fmi2DoStep slave_fmi2DoStep
#define fmi2CancelStep slave_fmi2CancelStep
#define fmi2GetStatus slave_fmi2GetStatus
#define fmi2GetRealStatus slave_fmi2GetRealStatus
#define fmi2GetIntegerStatus slave_fmi2GetIntegerStatus
#define fmi2GetBooleanStatus slave_fmi2GetBooleanStatus
#define fmi2GetStringStatus slave_fmi2GetStringStatus

#include "fmi2_slave.c"

/* the renames end here: the names below are the exported ones */
#undef fmi2GetTypesPlatform
#undef fmi2GetVersion
#undef fmi2SetDebugLogging
#undef fmi2Instantiate
#undef fmi2FreeInstance
#undef fmi2SetupExperiment
#undef fmi2EnterInitializationMode
#undef fmi2ExitInitializationMode
#undef fmi2Terminate
#undef fmi2Reset
#undef fmi2GetReal
#undef fmi2GetInteger
#undef fmi2GetBoolean
#undef fmi2GetString
#undef fmi2SetReal
#undef fmi2SetInteger
#undef fmi2SetBoolean
#undef fmi2SetString
#undef fmi2GetFMUstate
#undef fmi2SetFMUstate
#undef fmi2FreeFMUstate
#undef fmi2SerializedFMUstateSize
#undef fmi2SerializeFMUstate
#undef fmi2DeSerializeFMUstate
#undef fmi2GetDirectionalDerivative
#undef fmi2SetRealInputDerivatives
#undef fmi2GetRealOutputDerivatives
#undef fmi2DoStep
#undef fmi2CancelStep
#undef fmi2GetStatus
#undef fmi2GetRealStatus
#undef fmi2GetIntegerStatus
#undef fmi2GetBooleanStatus
#undef fmi2GetStringStatus

static void note(const char *function, int status) {
    const char *path = getenv("CFMU_CALL_LOG");
    FILE *f;
    if (!path || !*path) return;
    f = fopen(path, "a");
    if (!f) return;
    fprintf(f, "%s %d\n", function, status);
    fclose(f);
}

#define LOGGED(call) do { fmi2Status s_ = slave_##call; note(__func__, (int)s_); return s_; } while (0)

const char *fmi2GetTypesPlatform(void) { note(__func__, -1); return slave_fmi2GetTypesPlatform(); }
const char *fmi2GetVersion(void) { note(__func__, -1); return slave_fmi2GetVersion(); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    LOGGED(fmi2SetDebugLogging(c, on, n, cat));
}
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean on) {
    note(__func__, -1);
    return slave_fmi2Instantiate(name, type, guid, resources, functions, visible, on);
}
void fmi2FreeInstance(fmi2Component c) { note(__func__, -1); slave_fmi2FreeInstance(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd,
                               fmi2Real t1) {
    LOGGED(fmi2SetupExperiment(c, td, tol, t0, sd, t1));
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { LOGGED(fmi2EnterInitializationMode(c)); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { LOGGED(fmi2ExitInitializationMode(c)); }
fmi2Status fmi2Terminate(fmi2Component c) { LOGGED(fmi2Terminate(c)); }
fmi2Status fmi2Reset(fmi2Component c) { LOGGED(fmi2Reset(c)); }
#define LOGGED_GET_SET(Type, fmiType)                                                                  \
fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmiType value[]) {    \
    LOGGED(fmi2Get##Type(c, vr, n, value));                                                            \
}                                                                                                      \
fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmiType value[]) { \
    LOGGED(fmi2Set##Type(c, vr, n, value));                                                            \
}
LOGGED_GET_SET(Real, fmi2Real)
LOGGED_GET_SET(Integer, fmi2Integer)
LOGGED_GET_SET(Boolean, fmi2Boolean)
LOGGED_GET_SET(String, fmi2String)
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { LOGGED(fmi2GetFMUstate(c, s)); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { LOGGED(fmi2SetFMUstate(c, s)); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { LOGGED(fmi2FreeFMUstate(c, s)); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    LOGGED(fmi2SerializedFMUstateSize(c, s, size));
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    LOGGED(fmi2SerializeFMUstate(c, s, bytes, size));
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s) {
    LOGGED(fmi2DeSerializeFMUstate(c, bytes, size, s));
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[],
                                        fmi2Real du[]) {
    LOGGED(fmi2GetDirectionalDerivative(c, u, nu, k, nk, dk, du));
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    LOGGED(fmi2SetRealInputDerivatives(c, vr, n, order, value));
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    LOGGED(fmi2GetRealOutputDerivatives(c, vr, n, order, value));
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    LOGGED(fmi2DoStep(c, t, h, no_prior));
}
fmi2Status fmi2CancelStep(fmi2Component c) { LOGGED(fmi2CancelStep(c)); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { LOGGED(fmi2GetStatus(c, s, v)); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    LOGGED(fmi2GetRealStatus(c, s, v));
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    LOGGED(fmi2GetIntegerStatus(c, s, v));
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    LOGGED(fmi2GetBooleanStatus(c, s, v));
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    LOGGED(fmi2GetStringStatus(c, s, v));
}
