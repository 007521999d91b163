/* fmi3_slave.c: generic FMI 3.0 co-simulation slave shared by every C FMU of the project,
 * over the same model hooks as fmi2_slave.c (cfmu.h), so one model source gives both.
 *
 * What it offers: fmi3InstantiateCoSimulation (no event mode; early return is never
 * used, so earlyReturnAllowed changes nothing), the FMI 3.0 state machine with the same
 * rules as the FMI 2.0 slave, get/set of Float64, Int32, Boolean and String variables
 * by value reference (the independent variable time can be read), fmi3DoStep with its
 * out-arguments, FMU state get/set/free/serialise (a memcpy of CfmuState, serialised
 * with the instantiation token so a foreign state is refused), fmi3Reset, fmi3Terminate,
 * logging through the host's logMessage callback. The other variable types have no
 * variables: any value reference given to them is unknown. Every other function of
 * fmi3Functions.h is in fmi3_unsupported.c. Compiled together with it and one model
 * file by fmukit/twins.py; cfmu_vars.h,
 * generated from the FMI 3.0 model description, defines CFMU_FMI3, the token and the
 * value reference of time.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CFMU_TABLES
#include "cfmu.h"
#include "cfmu_slave.h"

#ifndef CFMU_FMI3
#error "fmi3_slave.c needs a cfmu_vars.h generated from an FMI 3.0 model description"
#endif

#define STATE_MAGIC 0x43464d33u  /* "CFM3" */

void cfmu_log(ModelInstance *m, fmi3Status status, const char *category, const char *fmt, ...) {
    char buffer[1024];
    va_list args;
    if (!m || !m->log_message) return;
    if (status == fmi3OK && !m->logging_on) return;
    if (status > fmi3Warning && m->deferring) return;  /* reported by fmi3ExitInitializationMode */
    va_start(args, fmt);
    vsnprintf(buffer, sizeof buffer, fmt, args);
    va_end(args);
    m->log_message(m->environment, status, category, buffer);
}

/* ---- inquiry, logging ------------------------------------------------------------------ */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    ModelInstance *m = (ModelInstance *)instance;
    (void)nCategories; (void)categories;
    if (!allowed(m, "fmi3SetDebugLogging", M_ANY)) return fmi3Error;
    m->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

/* ---- creation, destruction ------------------------------------------------------------- */
fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    ModelInstance *m;
    (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables; (void)intermediateUpdate;
    m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->environment = instanceEnvironment;
    m->log_message = logMessage;
    m->logging_on = loggingOn ? 1 : 0;
    m->instance_name = copy_string(instanceName);
    m->resource_location = copy_string(resourcePath);
    if (!m->instance_name || !m->resource_location) goto error;
    if (!instantiationToken || strcmp(instantiationToken, CFMU_GUID) != 0) {
        cfmu_log(m, fmi3Error, "logStatusError",
                 "fmi3InstantiateCoSimulation: instantiation token %s does not match the binary's %s",
                 instantiationToken ? instantiationToken : "(null)", CFMU_GUID);
        goto error;
    }
    if (eventModeUsed) {
        cfmu_log(m, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: hasEventMode is false");
        goto error;
    }
    if (nRequiredIntermediateVariables > 0) {
        cfmu_log(m, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: providesIntermediateUpdate is false");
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

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                               "fmi3InstantiateModelExchange: this FMU is co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                               "fmi3InstantiateScheduledExecution: this FMU is co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    ModelInstance *m = (ModelInstance *)instance;
    if (!m) return;
    free(m->instance_name);
    free(m->resource_location);
    free(m);
}

/* ---- initialisation, termination ------------------------------------------------------- */
fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    ModelInstance *m = (ModelInstance *)instance;
    if (!allowed(m, "fmi3EnterInitializationMode", M_INST)) return fmi3Error;
    m->tolerance_defined = toleranceDefined ? 1 : 0;
    m->tolerance = tolerance;
    m->start_time = startTime;
    m->stop_time_defined = stopTimeDefined ? 1 : 0;
    m->stop_time = stopTime;
    m->s.time = startTime;
    m->s.mode = CFMU_INIT;
    m->outputs_stale = 1;
    return fmi3OK;
}

/* outputs read in initialization mode: as fmi2_slave.c (errors wait for the exit) */
static void refresh_initial_outputs(ModelInstance *m) {
    fmi3Status status;
    ModelValues saved = m->s.v;
    m->outputs_stale = 0;
    m->deferring = 1;
    status = cfmu_initialize(m);
    m->deferring = 0;
    if (status > fmi3Warning) m->s.v = saved;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ModelInstance *m = (ModelInstance *)instance;
    fmi3Status status;
    if (!allowed(m, "fmi3ExitInitializationMode", M_INIT)) return fmi3Error;
    m->outputs_stale = 0;
    status = cfmu_initialize(m);
    if (status > fmi3Warning) { m->s.mode = CFMU_ERROR; return status; }
    m->s.mode = CFMU_STEP;
    return status;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ModelInstance *m = (ModelInstance *)instance;
    if (!allowed(m, "fmi3Terminate", M_STEP)) return fmi3Error;
    m->s.mode = CFMU_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    ModelInstance *m = (ModelInstance *)instance;
    if (!allowed(m, "fmi3Reset", M_ANY)) return fmi3Error;
    reset_values(m);
    m->start_time = 0.0;
    return fmi3OK;
}

/* ---- get / set by value reference ------------------------------------------------------- */
static fmi3Status unknown_vr(ModelInstance *m, const char *function, fmi3ValueReference vr) {
    char text[96];
    snprintf(text, sizeof text, "%s: unknown value reference %u (or not of this type)", function, (unsigned)vr);
    return fail(m, "%s", text);
}

static int counts_match(ModelInstance *m, const char *function, size_t nvr, size_t nValues) {
    char text[128];
    if (nvr == nValues) return 1;
    snprintf(text, sizeof text, "%s: nValues %zu != nValueReferences %zu (every variable is a scalar)",
             function, nValues, nvr);
    fail(m, "%s", text);
    return 0;
}

/* may the variable in this slot (its set flags) be set in the current mode? */
static int settable(ModelInstance *m, const char *function, unsigned char flags, const char *name) {
    unsigned need = m->s.mode == CFMU_STEP ? SET_IN_STEP : SET_BEFORE_STEP;
    if (flags & need) return 1;
    cfmu_log(m, fmi3Error, "logStatusError", "%s: variable %s cannot be set in %s mode", function, name,
             mode_name(m->s.mode));
    m->s.mode = CFMU_ERROR;
    return 0;
}

#define GET_SET(Type, fmiType, TABLE, field)                                                   \
fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,    \
                         fmiType values[], size_t nValues) {                                   \
    ModelInstance *m = (ModelInstance *)instance;                                              \
    size_t k;                                                                                  \
    if (!allowed(m, "fmi3Get" #Type, M_ANY)) return fmi3Error;                                 \
    if (!counts_match(m, "fmi3Get" #Type, nvr, nValues)) return fmi3Error;                     \
    if (m->outputs_stale) refresh_initial_outputs(m);                                          \
    for (k = 0; k < nvr; k++) {                                                                \
        long slot = find_slot(TABLE, vr[k]);                       \
        if (GET_TIME_##TABLE(vr[k])) { values[k] = (fmiType)m->s.time; continue; }             \
        if (slot < 0) return unknown_vr(m, "fmi3Get" #Type, vr[k]);                            \
        values[k] = m->s.v.field[slot];                                                        \
    }                                                                                          \
    return fmi3OK;                                                                             \
}                                                                                              \
fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,    \
                         const fmiType values[], size_t nValues) {                             \
    ModelInstance *m = (ModelInstance *)instance;                                              \
    size_t k;                                                                                  \
    if (!allowed(m, "fmi3Set" #Type, M_INST | M_INIT | M_STEP)) return fmi3Error;              \
    if (!counts_match(m, "fmi3Set" #Type, nvr, nValues)) return fmi3Error;                     \
    for (k = 0; k < nvr; k++) {                                                                \
        long slot = find_slot(TABLE, vr[k]);                       \
        if (slot < 0) return unknown_vr(m, "fmi3Set" #Type, vr[k]);                            \
        if (!settable(m, "fmi3Set" #Type, CFMU_##TABLE##_SET[slot], CFMU_##TABLE##_NAME[slot])) \
            return fmi3Error;                                                                  \
        m->s.v.field[slot] = values[k];                                                        \
    }                                                                                          \
    m->outputs_stale = m->s.mode == CFMU_INIT;                                                 \
    return INPUTS_SET(m);                                                                      \
}

/* the independent variable time is a Float64 the slave keeps (m->s.time) */
#define GET_TIME_REAL(vr) ((long)(vr) == (long)CFMU_TIME_VR)
#define GET_TIME_INTEGER(vr) 0
#define GET_TIME_BOOLEAN(vr) 0

GET_SET(Float64, fmi3Float64, REAL, r)
GET_SET(Int32, fmi3Int32, INTEGER, i)
GET_SET(Boolean, fmi3Boolean, BOOLEAN, b)

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nValues) {
    ModelInstance *m = (ModelInstance *)instance;
    size_t k;
    if (!allowed(m, "fmi3GetString", M_ANY)) return fmi3Error;
    if (!counts_match(m, "fmi3GetString", nvr, nValues)) return fmi3Error;
    for (k = 0; k < nvr; k++) {
        long slot = find_slot(STRING, vr[k]);
        if (slot < 0) return unknown_vr(m, "fmi3GetString", vr[k]);
        values[k] = m->s.v.s[slot];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nValues) {
    ModelInstance *m = (ModelInstance *)instance;
    size_t k;
    if (!allowed(m, "fmi3SetString", M_INST | M_INIT | M_STEP)) return fmi3Error;
    if (!counts_match(m, "fmi3SetString", nvr, nValues)) return fmi3Error;
    for (k = 0; k < nvr; k++) {
        long slot = find_slot(STRING, vr[k]);
        if (slot < 0) return unknown_vr(m, "fmi3SetString", vr[k]);
        if (!settable(m, "fmi3SetString", CFMU_STRING_SET[slot], CFMU_STRING_NAME[slot])) return fmi3Error;
        if (!values[k] || strlen(values[k]) >= CFMU_STRING_MAX)
            return fail(m, "fmi3SetString: value of %s is NULL or too long", CFMU_STRING_NAME[slot]);
        strcpy(m->s.v.s[slot], values[k]);
    }
    m->outputs_stale = m->s.mode == CFMU_INIT;
    return fmi3OK;
}

/* types of which the FMU has no variables: any value reference is unknown */
#define NO_VARIABLES(Type, fmiType)                                                            \
fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,    \
                         fmiType values[], size_t nValues) {                                   \
    ModelInstance *m = (ModelInstance *)instance;                                              \
    (void)values; (void)nValues;                                                               \
    if (!allowed(m, "fmi3Get" #Type, M_ANY)) return fmi3Error;                                 \
    return nvr ? unknown_vr(m, "fmi3Get" #Type, vr[0]) : fmi3OK;                               \
}                                                                                              \
fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,    \
                         const fmiType values[], size_t nValues) {                             \
    ModelInstance *m = (ModelInstance *)instance;                                              \
    (void)values; (void)nValues;                                                               \
    if (!allowed(m, "fmi3Set" #Type, M_INST | M_INIT | M_STEP)) return fmi3Error;              \
    return nvr ? unknown_vr(m, "fmi3Set" #Type, vr[0]) : fmi3OK;                               \
}

NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    ModelInstance *m = (ModelInstance *)instance;
    (void)valueSizes; (void)values; (void)nValues;
    if (!allowed(m, "fmi3GetBinary", M_ANY)) return fmi3Error;
    return nvr ? unknown_vr(m, "fmi3GetBinary", vr[0]) : fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    ModelInstance *m = (ModelInstance *)instance;
    (void)valueSizes; (void)values; (void)nValues;
    if (!allowed(m, "fmi3SetBinary", M_INST | M_INIT | M_STEP)) return fmi3Error;
    return nvr ? unknown_vr(m, "fmi3SetBinary", vr[0]) : fmi3OK;
}

/* ---- FMU state: a copy of CfmuState --------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    ModelInstance *m = (ModelInstance *)instance;
    CfmuState *copy;
    if (!allowed(m, "fmi3GetFMUState", M_INST | M_INIT | M_STEP | M_TERM)) return fmi3Error;
    if (!state) return fail(m, "fmi3GetFMUState: %s", "NULL FMUState pointer");
    copy = *state ? (CfmuState *)*state : malloc(sizeof *copy);  /* a given state is overwritten */
    if (!copy) return fail(m, "fmi3GetFMUState: %s", "out of memory");
    memcpy(copy, &m->s, sizeof *copy);
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    ModelInstance *m = (ModelInstance *)instance;
    if (!allowed(m, "fmi3SetFMUState", M_INST | M_INIT | M_STEP | M_TERM)) return fmi3Error;
    if (!state) return fail(m, "fmi3SetFMUState: %s", "NULL state");
    memcpy(&m->s, state, sizeof m->s);
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    (void)instance;
    if (state && *state) { free(*state); *state = NULL; }
    return fmi3OK;
}

/* serialised form: magic, size of CfmuState, the token (a foreign state is refused), state */
#define HEADER_SIZE (2 * sizeof(unsigned) + sizeof CFMU_GUID)

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    (void)instance; (void)state;
    *size = HEADER_SIZE + sizeof(CfmuState);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte serializedState[], size_t size) {
    ModelInstance *m = (ModelInstance *)instance;
    unsigned header[2] = {STATE_MAGIC, (unsigned)sizeof(CfmuState)};
    if (!m || !state) return fail(m, "fmi3SerializeFMUState: %s", "NULL state");
    if (size < HEADER_SIZE + sizeof(CfmuState)) return fail(m, "fmi3SerializeFMUState: %s", "buffer too small");
    memcpy(serializedState, header, sizeof header);
    memcpy(serializedState + sizeof header, CFMU_GUID, sizeof CFMU_GUID);
    memcpy(serializedState + HEADER_SIZE, state, sizeof(CfmuState));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *state) {
    ModelInstance *m = (ModelInstance *)instance;
    unsigned header[2];
    CfmuState *copy;
    if (!m) return fmi3Error;
    if (size != HEADER_SIZE + sizeof(CfmuState)) return fail(m, "fmi3DeserializeFMUState: %s", "wrong size");
    memcpy(header, serializedState, sizeof header);
    if (header[0] != STATE_MAGIC || header[1] != sizeof(CfmuState)
        || memcmp(serializedState + sizeof header, CFMU_GUID, sizeof CFMU_GUID) != 0)
        return fail(m, "fmi3DeserializeFMUState: %s", "not a state of this FMU");
    copy = *state ? (CfmuState *)*state : malloc(sizeof *copy);  /* a given state is overwritten */
    if (!copy) return fail(m, "fmi3DeserializeFMUState: %s", "out of memory");
    memcpy(copy, serializedState + HEADER_SIZE, sizeof *copy);
    *state = copy;
    return fmi3OK;
}

/* ---- co-simulation ------------------------------------------------------------------- */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    ModelInstance *m = (ModelInstance *)instance;
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;  /* no event mode */
    if (earlyReturn) *earlyReturn = fmi3False;                  /* never returns early */
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (!allowed(m, "fmi3DoStep", M_STEP)) return fmi3Error;
    if (lastSuccessfulTime) *lastSuccessfulTime = m->s.time;
    if (!(communicationStepSize > 0.0)) {
        cfmu_log(m, fmi3Error, "logStatusError", "fmi3DoStep: communicationStepSize %g s must be > 0",
                 communicationStepSize);
        return fmi3Error;
    }
    status = cfmu_advance(m, currentCommunicationPoint, communicationStepSize);
    if (status > fmi3Warning) {
        if (status != fmi3Discard) m->s.mode = CFMU_ERROR;
        if (status == fmi3Discard && !m->s.terminate) m->s.time = currentCommunicationPoint;
    } else {
        m->s.time = currentCommunicationPoint + communicationStepSize;
    }
    if (terminateSimulation) *terminateSimulation = m->s.terminate ? fmi3True : fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = m->s.time;
    return status;
}
