/*
 * The compiled stepping core (the interface, its call order and its stop reasons: core.h).
 *
 * Every function here works on arrays the caller owns: nothing is allocated, nothing is
 * written but the banks, the staging buffers, the beacon, the unit's counters and the
 * stop record. Compile with -ffp-contract=off: a conversion x * scale + offset is two
 * roundings, as the Python loop computes it.
 */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#endif
#include "core.h"

#include <math.h>
#include <string.h>

#if defined(_WIN32)
#include <windows.h>
#else
#include <time.h>
#endif

/* The timers count ticks of the cheapest clock there is (the x86-64 time-stamp counter,
 * a few nanoseconds to read, constant rate on current processors; elsewhere the
 * monotonic clock itself), turned into nanoseconds when a block returns by the rate
 * measured against core_clock_ns since the system's first block. Consecutive calls of a
 * unit share their boundary reading: the end of one call is the start of the next. */
#if defined(__x86_64__) || defined(_M_X64)
#if defined(_MSC_VER)
#include <intrin.h>
#else
#include <x86intrin.h>
#endif
#define CORE_TSC 1
static int64_t ticks(void) { return (int64_t)__rdtsc(); }
#else
#define CORE_TSC 0
static int64_t ticks(void) { return core_clock_ns(); }
#endif

int32_t core_abi_version(void) { return CORE_ABI; }

int64_t core_clock_ns(void)
{
#if defined(_WIN32)
    static LARGE_INTEGER freq;
    LARGE_INTEGER now;
    if (freq.QuadPart == 0)
        QueryPerformanceFrequency(&freq);
    QueryPerformanceCounter(&now);
    return (int64_t)(now.QuadPart / freq.QuadPart) * 1000000000LL
           + (int64_t)(now.QuadPart % freq.QuadPart) * 1000000000LL / freq.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
#endif
}

/* ------------------------------------------------------------------ stops */
/* fills the stop record; returns 1 (stopped) */
static int stop_at(core_stop *st, int32_t reason, int32_t unit, int32_t call, int32_t transfer, int32_t status,
                   double time)
{
    st->reason = reason, st->unit = unit, st->call = call, st->transfer = transfer, st->status = status;
    st->time = time;
    return 1;
}

/* ------------------------------------------------------------------ staging */
/* bank -> staging buffer before a set; 0 when a value does not fit (check) */
static int stage_in(const core_transfer *tr)
{
    int64_t i, n = tr->n;
    const int32_t *b = (const int32_t *)tr->bank;
    switch (tr->elem) {
    case CORE_F32: {
        const double *x = (const double *)tr->bank;
        float *v = (float *)tr->values;
        for (i = 0; i < n; i++) {
            v[i] = (float)x[i];
            if (tr->check && isinf(v[i]) && isfinite(x[i]))
                return 0;
        }
        return 1;
    }
#define CORE_STAGE_INT(T)                                            \
    {                                                                \
        T *v = (T *)tr->values;                                      \
        for (i = 0; i < n; i++) {                                    \
            v[i] = (T)b[i];                                          \
            if (tr->check && (int64_t)v[i] != (int64_t)b[i])          \
                return 0;                                            \
        }                                                            \
        return 1;                                                    \
    }
    case CORE_I8: CORE_STAGE_INT(int8_t)
    case CORE_U8: CORE_STAGE_INT(uint8_t)
    case CORE_I16: CORE_STAGE_INT(int16_t)
    case CORE_U16: CORE_STAGE_INT(uint16_t)
    case CORE_I32: CORE_STAGE_INT(int32_t)
    case CORE_U32: CORE_STAGE_INT(uint32_t)
    case CORE_I64: CORE_STAGE_INT(int64_t)
    case CORE_U64: {
        uint64_t *v = (uint64_t *)tr->values;
        for (i = 0; i < n; i++) {
            v[i] = (uint64_t)(int64_t)b[i];
            if (tr->check && b[i] < 0)
                return 0;
        }
        return 1;
    }
#undef CORE_STAGE_INT
    case CORE_BOOL8: {
        bool *v = (bool *)tr->values;
        for (i = 0; i < n; i++)
            v[i] = b[i] != 0;
        return 1;
    }
    case CORE_F64:
        memcpy(tr->values, tr->bank, (size_t)n * sizeof(double));
        return 1;
    }
    return 0;
}

/* staging buffer -> bank after a get; 0 when a value does not fit int32 (check) */
static int stage_out(const core_transfer *tr)
{
    int64_t i, n = tr->n;
    int32_t *b = (int32_t *)tr->bank;
    switch (tr->elem) {
    case CORE_F32: {
        double *x = (double *)tr->bank;
        const float *v = (const float *)tr->values;
        for (i = 0; i < n; i++)
            x[i] = (double)v[i];
        return 1;
    }
    case CORE_F64:
        memcpy(tr->bank, tr->values, (size_t)n * sizeof(double));
        return 1;
#define CORE_UNSTAGE_INT(T)                                                     \
    {                                                                           \
        const T *v = (const T *)tr->values;                                     \
        if (tr->check)                                                          \
            for (i = 0; i < n; i++)                                             \
                if ((double)v[i] < -2147483648.0 || (double)v[i] > 2147483647.0) \
                    return 0;                                                   \
        for (i = 0; i < n; i++)                                                 \
            b[i] = (int32_t)v[i];                                               \
        return 1;                                                               \
    }
    case CORE_I8: CORE_UNSTAGE_INT(int8_t)
    case CORE_U8: CORE_UNSTAGE_INT(uint8_t)
    case CORE_I16: CORE_UNSTAGE_INT(int16_t)
    case CORE_U16: CORE_UNSTAGE_INT(uint16_t)
    case CORE_I32: CORE_UNSTAGE_INT(int32_t)
    case CORE_U32: CORE_UNSTAGE_INT(uint32_t)
    case CORE_I64: CORE_UNSTAGE_INT(int64_t)
    case CORE_U64: CORE_UNSTAGE_INT(uint64_t)
#undef CORE_UNSTAGE_INT
    case CORE_BOOL8: {
        const unsigned char *v = (const unsigned char *)tr->values;
        for (i = 0; i < n; i++)
            b[i] = (int32_t)v[i];
        return 1;
    }
    }
    return 0;
}

/* ------------------------------------------------------------------ exchange */
static int transfer_call(const core_unit *u, const core_transfer *tr)
{
    if (u->fmi == 3)
        return ((core_fmi3_get_set)tr->fn)(u->component, tr->vrs, (size_t)tr->n, tr->values, (size_t)tr->n);
    return ((core_fmi2_get_set)tr->fn)(u->component, tr->vrs, (size_t)tr->n, tr->values);
}

/* the time since *mark into *counter, and *mark to now */
static void tick(int64_t *counter, int64_t *mark)
{
    int64_t now;
    if (mark == NULL)   /* a step that is not timed */
        return;
    now = ticks();
    *counter += now - *mark;
    *mark = now;
}

/* the unit's sets from the input bank (timed from *mark) */
static int set_inputs(core_system *s, int32_t ui, double t, int64_t *mark, core_stop *st)
{
    core_unit *u = &s->units[ui];
    int32_t i;
    if (s->beacon_ints)
        s->beacon_ints[0] = u->marks[0];
    for (i = 0; i < u->n_sets; i++) {
        const core_transfer *tr = &u->sets[i];
        int status;
        if (tr->staged && !stage_in(tr)) {
            tick(&u->io_ticks, mark);
            return stop_at(st, CORE_STOP_RANGE, ui, CORE_CALL_SET, i, 0, t);
        }
        status = transfer_call(u, tr);
        if (status == 1) {
            u->warnings++;
        } else if (status != 0) {
            tick(&u->io_ticks, mark);
            return stop_at(st, CORE_STOP_STATUS, ui, CORE_CALL_SET, i, status, t);
        }
    }
    tick(&u->io_ticks, mark);
    return 0;
}

/* the unit's gets into the output bank (timed from *mark) */
static int get_outputs(core_system *s, int32_t ui, double t, int64_t *mark, core_stop *st)
{
    core_unit *u = &s->units[ui];
    int32_t i;
    if (s->beacon_ints)
        s->beacon_ints[0] = u->marks[2];
    for (i = 0; i < u->n_gets; i++) {
        const core_transfer *tr = &u->gets[i];
        int status = transfer_call(u, tr);
        if (status == 1) {
            u->warnings++;
        } else if (status != 0) {
            tick(&u->io_ticks, mark);
            return stop_at(st, CORE_STOP_STATUS, ui, CORE_CALL_GET, i, status, t);
        }
        if (tr->staged && !stage_out(tr)) {
            tick(&u->io_ticks, mark);
            return stop_at(st, CORE_STOP_RANGE, ui, CORE_CALL_GET, i, 0, t);
        }
    }
    tick(&u->io_ticks, mark);
    return 0;
}

static void gather_unit(core_system *s, const core_unit *u)
{
    int32_t g, i;
    for (g = 0; g < u->n_gathers; g++) {
        const core_gather *ga = &u->gathers[g];
        if (ga->kind == CORE_REAL) {
            double *dst = s->banks.in_real + ga->dst;
            const double *src = s->banks.out_real;
            for (i = 0; i < ga->n; i++)
                dst[i] = src[ga->src[i]];
            for (i = 0; i < ga->n_conv; i++) {
                double x = dst[ga->at[i]] * ga->scale[i];
                dst[ga->at[i]] = x + ga->offset[i];
            }
        } else {
            int32_t *dst = (ga->kind == CORE_INT ? s->banks.in_int : s->banks.in_bool) + ga->dst;
            const int32_t *src = ga->kind == CORE_INT ? s->banks.out_int : s->banks.out_bool;
            for (i = 0; i < ga->n; i++)
                dst[i] = src[ga->src[i]];
            for (i = 0; i < ga->n_conv; i++) {
                double x = (double)dst[ga->at[i]] * ga->scale[i];
                dst[ga->at[i]] = (int32_t)(x + ga->offset[i]);
            }
        }
    }
}

/* ------------------------------------------------------------------ doStep */
static int step_unit(core_system *s, int32_t ui, double t, double h, int64_t *mark, core_stop *st)
{
    core_unit *u = &s->units[ui];
    int status;
    if (s->beacon_ints) {
        s->beacon_ints[0] = u->marks[1];
        s->beacon_ints[1] += 1;
    }
    if (s->beacon_reals)
        s->beacon_reals[0] = t;
    if (u->fmi == 3) {
        status = ((core_fmi3_do_step)u->do_step)(u->component, t, h, u->no_prior_state != 0, u->event_needed,
                                                 u->terminate, u->early_return, u->last_successful_time);
        tick(&u->step_ticks, mark);
        if (status > 1 || *u->terminate || *u->early_return)
            return stop_at(st, CORE_STOP_STATUS, ui, CORE_CALL_STEP, -1, status, t);
    } else {
        status = ((core_fmi2_do_step)u->do_step)(u->component, t, h, u->no_prior_state ? 1 : 0);
        tick(&u->step_ticks, mark);
        if (status > 1)
            return stop_at(st, CORE_STOP_STATUS, ui, CORE_CALL_STEP, -1, status, t);
    }
    if (status == 1)
        u->warnings++;
    return 0;
}

/* ------------------------------------------------------------------ propagation */
static int close_enough(double x, double y, double rtol)
{
    return (fabs(x - y) <= rtol * fabs(y) && isfinite(y)) || x == y;
}

static int converged(const core_banks *b, double rtol)
{
    int64_t i;
    for (i = 0; i < b->n_out[CORE_REAL]; i++)
        if (!close_enough(b->out_real[i], b->before_real[i], rtol))
            return 0;
    for (i = 0; i < b->n_out[CORE_INT]; i++)
        if (!close_enough((double)b->out_int[i], (double)b->before_int[i], rtol))
            return 0;
    for (i = 0; i < b->n_out[CORE_BOOL]; i++)
        if (!close_enough((double)b->out_bool[i], (double)b->before_bool[i], rtol))
            return 0;
    return 1;
}

/* the mark of a timed step (now), NULL for one that is not timed */
static int64_t *start_mark(int64_t *mark, int timed)
{
    if (!timed)
        return NULL;
    *mark = ticks();
    return mark;
}

static int visit_unit(core_system *s, int32_t ui, double t, int timed, core_stop *st)
{
    int64_t mark, *m;
    gather_unit(s, &s->units[ui]);
    m = start_mark(&mark, timed);
    if (set_inputs(s, ui, t, m, st))
        return 1;
    return get_outputs(s, ui, t, m, st);
}

/* every output equals its value two sweeps before (before2) */
static int repeats(const core_banks *b)
{
    return memcmp(b->out_real, b->before2_real, (size_t)b->n_out[CORE_REAL] * sizeof(double)) == 0
        && memcmp(b->out_int, b->before2_int, (size_t)b->n_out[CORE_INT] * sizeof(int32_t)) == 0
        && memcmp(b->out_bool, b->before2_bool, (size_t)b->n_out[CORE_BOOL] * sizeof(int32_t)) == 0;
}

static int sweep(core_system *s, core_visit *v, int32_t vi, double t, int timed, core_stop *st)
{
    core_banks *b = &s->banks;
    const core_plan *p = s->plan;
    int32_t n_sweep, j;
    for (n_sweep = 1; n_sweep <= p->max_sweeps; n_sweep++) {
        memcpy(b->before2_real, b->before_real, (size_t)b->n_out[CORE_REAL] * sizeof(double));
        memcpy(b->before2_int, b->before_int, (size_t)b->n_out[CORE_INT] * sizeof(int32_t));
        memcpy(b->before2_bool, b->before_bool, (size_t)b->n_out[CORE_BOOL] * sizeof(int32_t));
        memcpy(b->before_real, b->out_real, (size_t)b->n_out[CORE_REAL] * sizeof(double));
        memcpy(b->before_int, b->out_int, (size_t)b->n_out[CORE_INT] * sizeof(int32_t));
        memcpy(b->before_bool, b->out_bool, (size_t)b->n_out[CORE_BOOL] * sizeof(int32_t));
        for (j = 0; j < v->n; j++)
            if (visit_unit(s, p->units[v->first + j], t, timed, st))
                return 1;
        if (converged(b, p->rtol) || (n_sweep > 2 && repeats(b) && converged(b, p->cycle_rtol))) {
            v->sweeps = n_sweep;
            if (n_sweep > v->max_sweeps)
                v->max_sweeps = n_sweep;
            return 0;
        }
    }
    st->visit = vi;
    return stop_at(st, CORE_STOP_LOOP, -1, CORE_CALL_NONE, -1, 0, t);
}

static int propagate(core_system *s, double t, int timed, core_stop *st)
{
    const core_plan *p = s->plan;
    int32_t i;
    for (i = 0; i < p->n_visits; i++) {
        core_visit *v = &p->visits[i];
        if (v->loop) {
            if (sweep(s, v, i, t, timed, st))
                return 1;
        } else if (visit_unit(s, p->units[v->first], t, timed, st)) {
            return 1;
        }
    }
    for (i = 0; i < p->n_final; i++) {
        int32_t ui = p->final_sets[i];
        int64_t mark;
        gather_unit(s, &s->units[ui]);
        if (set_inputs(s, ui, t, start_mark(&mark, timed), st))
            return 1;
    }
    return 0;
}

/* ------------------------------------------------------------------ one step */
static int jacobi_step(core_system *s, double t, double h, int32_t resume, int timed, core_stop *st)
{
    int32_t i;
    int64_t mark, *m;
    if (resume == 0)
        for (i = 0; i < s->n_units; i++)
            gather_unit(s, &s->units[i]);
    m = start_mark(&mark, timed);
    for (i = resume; i < s->n_units; i++) {
        if (set_inputs(s, i, t, m, st))
            return 1;
        if (step_unit(s, i, t, h, m, st)) {
            st->resume = i + 1;
            return 1;
        }
    }
    for (i = 0; i < s->n_units; i++)
        if (get_outputs(s, i, t + h, m, st))
            return 1;
    if (s->plan != NULL && propagate(s, t + h, timed, st))
        return 1;
    return 0;
}

static int gauss_seidel_step(core_system *s, double t, double h, int32_t resume, int timed, core_stop *st)
{
    int32_t i;
    int64_t mark, *m = start_mark(&mark, timed);
    for (i = resume > 0 ? resume - 1 : 0; i < s->n_order; i++) {
        int32_t ui = s->order[i];
        if (!(resume > 0 && i == resume - 1)) {
            gather_unit(s, &s->units[ui]);
            m = start_mark(&mark, timed);
            if (set_inputs(s, ui, t, m, st))
                return 1;
            if (step_unit(s, ui, t, h, m, st)) {
                st->resume = i + 1;
                return 1;
            }
        }
        if (get_outputs(s, ui, t + h, m, st))
            return 1;
    }
    return 0;
}

static int screen_failed(const core_system *s)
{
    int64_t i;
    const double *x = s->banks.out_real;
    for (i = 0; i < s->banks.n_out[CORE_REAL]; i++)
        if (!isfinite(x[i]))
            return 1;
    return 0;
}

/* ------------------------------------------------------------------ the block */
/* every unit's ticks of this block into its nanoseconds */
static void tally(core_system *s)
{
    int32_t i;
    double per_tick = 1.0;
#if CORE_TSC
    int64_t dt = ticks() - s->clock_origin_ticks, dns = core_clock_ns() - s->clock_origin_ns;
    per_tick = dt > 0 && dns > 0 ? (double)dns / (double)dt : 0.0;
#endif
    for (i = 0; i < s->n_units; i++) {
        core_unit *u = &s->units[i];
        u->step_ns += (int64_t)((double)u->step_ticks * per_tick + 0.5);
        u->io_ns += (int64_t)((double)u->io_ticks * per_tick + 0.5);
        u->step_ticks = u->io_ticks = 0;
    }
}

static int64_t block(core_system *s, double t0, double h, int64_t k_first, int64_t k_end, int32_t resume,
                     int64_t budget_ns, core_stop *stop);

int64_t core_run_block(core_system *s, double t0, double h, int64_t k_first, int64_t k_end, int32_t resume,
                       int64_t budget_ns, core_stop *stop)
{
    int64_t k;
    if (s->clock_origin_ns == 0) {
        s->clock_origin_ns = core_clock_ns();
        s->clock_origin_ticks = ticks();
    }
    k = block(s, t0, h, k_first, k_end, resume, budget_ns, stop);
    tally(s);
    return k;
}

static int64_t block(core_system *s, double t0, double h, int64_t k_first, int64_t k_end, int32_t resume,
                     int64_t budget_ns, core_stop *stop)
{
    int64_t k, start = budget_ns > 0 ? core_clock_ns() : 0;
    memset(stop, 0, sizeof(*stop));
    stop->unit = stop->transfer = stop->visit = -1;
    stop->k = k_first;
    if (s->abi != CORE_ABI || (s->algorithm != CORE_JACOBI && s->algorithm != CORE_GAUSS_SEIDEL)) {
        stop->reason = CORE_STOP_INVALID;
        return k_first;
    }
    for (k = k_first; k < k_end; k++) {
        double t = t0 + (double)k * h;
        int timed = s->steps_entered++ % CORE_TIME_EVERY == 0, failed;
        s->steps_timed += timed;
        failed = s->algorithm == CORE_JACOBI ? jacobi_step(s, t, h, resume, timed, stop)
                                             : gauss_seidel_step(s, t, h, resume, timed, stop);
        resume = 0;
        if (failed) {
            stop->k = k;
            return k;
        }
        if (s->screen && screen_failed(s)) {
            stop->k = k;
            stop_at(stop, CORE_STOP_NON_FINITE, -1, CORE_CALL_NONE, -1, 0, t0 + (double)(k + 1) * h);
            return k;
        }
        if (s->beacon_ints) {
            s->beacon_ints[2] = k + 1;
            s->beacon_ints[0] = -1;
        }
        stop->k = k + 1;
        if (k + 1 < k_end) {
            if (s->stop_flag != NULL && *s->stop_flag) {
                stop->reason = CORE_STOPPED;
                return k + 1;
            }
            if (budget_ns > 0 && core_clock_ns() - start >= budget_ns) {
                stop->reason = CORE_BUDGET;
                return k + 1;
            }
        }
    }
    stop->reason = CORE_FINISHED;
    stop->k = k_end;
    return k_end;
}
