/* cfmu_slave.h: what the FMI 2.0 and FMI 3.0 slaves (fmi2_slave.c, fmi3_slave.c) share,
 * in FMI 2.0's names, which cfmu.h maps onto FMI 3.0's in an FMI 3.0 build: the state
 * machine's mode masks and the check that a call is allowed in the current mode, the
 * permission flags of a set, the input hook of models with direct feedthrough, resetting
 * the values to their start values, looking up a value reference, copying a string.
 * Included once, by the slave, after cfmu.h with CFMU_TABLES defined (the start-value and
 * value-reference tables live in the slave's translation unit). */
#ifndef CFMU_SLAVE_H
#define CFMU_SLAVE_H

#include <stdlib.h>
#include <string.h>

#include "cfmu.h"

#define SET_BEFORE_STEP 1u  /* may be set in instantiated / initialization mode */
#define SET_IN_STEP 2u      /* may be set in step mode (inputs, tunable parameters) */

#define M_INST (1u << CFMU_INSTANTIATED)
#define M_INIT (1u << CFMU_INIT)
#define M_STEP (1u << CFMU_STEP)
#define M_TERM (1u << CFMU_TERMINATED)
#define M_ERR (1u << CFMU_ERROR)
#define M_EVENT (1u << CFMU_EVENT)
#define M_CONT (1u << CFMU_CONTINUOUS)
#define M_RUN (M_STEP | M_EVENT | M_CONT)  /* after initialisation, before termination */
#define M_ANY (M_INST | M_INIT | M_RUN | M_TERM | M_ERR)

/* a model with direct feedthrough defines CFMU_HAS_INPUT_HOOK: its outputs follow the
 * inputs as soon as they are set in step mode */
#ifdef CFMU_HAS_INPUT_HOOK
#define INPUTS_SET(m) ((m)->s.mode == CFMU_STEP ? cfmu_inputs_set(m) : fmi2OK)
#else
#define INPUTS_SET(m) fmi2OK
#endif

/* the mode in which values are set as in step mode (inputs, tunable parameters) */
#define IN_RUN(mode) ((mode) == CFMU_STEP || (mode) == CFMU_EVENT || (mode) == CFMU_CONTINUOUS)

static const char *mode_name(CfmuMode mode) {
    static const char *names[] = {"instantiated", "initialization", "step", "terminated", "error", "event",
                                  "continuous-time"};
    return names[mode];
}

static char *copy_string(const char *s) {
    char *copy;
    if (!s) s = "";
    copy = malloc(strlen(s) + 1);
    if (copy) strcpy(copy, s);
    return copy;
}

/* fmi2Error (fmi3Error), and the instance goes to the error state, as the standard prescribes */
static fmi2Status fail(ModelInstance *m, const char *fmt, const char *detail) {
    if (!m) return fmi2Error;
    cfmu_log(m, fmi2Error, "logStatusError", fmt, detail);
    m->s.mode = CFMU_ERROR;
    return fmi2Error;
}

/* 1 when the current mode is one of ``modes``; otherwise logged, the error state, 0 */
static int allowed(ModelInstance *m, const char *function, unsigned modes) {
    if (!m) return 0;
    if (modes & (1u << m->s.mode)) return 1;
    cfmu_log(m, fmi2Error, "logStatusError", "%s not allowed in %s mode", function, mode_name(m->s.mode));
    m->s.mode = CFMU_ERROR;
    return 0;
}

/* every value at its start value, time 0, no terminate request, instantiated */
static void reset_values(ModelInstance *m) {
    size_t k;
    memset(&m->s.v, 0, sizeof m->s.v);
    for (k = 0; k < CFMU_N_REAL; k++) m->s.v.r[k] = CFMU_REAL_START[k];
    for (k = 0; k < CFMU_N_INTEGER; k++) m->s.v.i[k] = CFMU_INTEGER_START[k];
    for (k = 0; k < CFMU_N_BOOLEAN; k++) m->s.v.b[k] = CFMU_BOOLEAN_START[k];
    for (k = 0; k < CFMU_N_STRING; k++) {
        strncpy(m->s.v.s[k], CFMU_STRING_START[k], CFMU_STRING_MAX - 1);
        m->s.v.s[k][CFMU_STRING_MAX - 1] = '\0';
    }
    m->s.time = 0.0;
    m->s.terminate = 0;
    m->s.mode = CFMU_INSTANTIATED;
}

/* slot of a value reference in one type's table, or -1: one load from the table indexed
 * by the reference (slot_of, covering references below limit; fmukit/c_slave.py), else a
 * search of the type's references (an FMU whose references are too large for a table) */
static long find_slot_in(const unsigned int *vrs, size_t n, const long *slot_of, unsigned limit, unsigned int vr) {
    size_t k;
    if (limit) return vr < limit ? slot_of[vr] : -1;
    for (k = 0; k < n; k++) if (vrs[k] == vr) return (long)k;
    return -1;
}
#define find_slot(TABLE, vr) find_slot_in(CFMU_##TABLE##_VR, CFMU_N_##TABLE, CFMU_##TABLE##_SLOT_OF, CFMU_##TABLE##_VR_LIMIT, vr)

#endif
