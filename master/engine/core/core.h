/*
 * The compiled stepping core: the fixed-step co-simulation loop (Jacobi, with or without
 * the propagation of consistent communication points, and Gauss-Seidel) over the FMUs'
 * own FMI 2.0 / 3.0 function pointers, for a block of steps at a time.
 *
 * Plain C99, no dependency on Python, no dlopen (the caller hands in every function
 * pointer), no allocation (the caller owns every array; the core only reads and writes
 * them). The same source is the stepping loop of `master run` (loaded through ctypes,
 * master/engine/core/binding.py) and the master inside an exported FMU.
 *
 * ------------------------------------------------------------------------------------
 * Data
 * ------------------------------------------------------------------------------------
 * Banks (core_banks): one output bank per value kind (real: double, int and bool: int32)
 * holds every connected output, one input bank per kind every connected input. A unit's
 * outputs and inputs are contiguous slices, grouped by FMI type within the slice.
 *
 * Transfers (core_transfer): one Get or Set call of n values of one FMI type between a
 * unit and its slice of a bank. When the FMU's element type is the bank's (fmi2Real,
 * fmi3Float64 with the real bank; fmi2Integer, fmi2Boolean, fmi3Int32 with an int32
 * bank) `values` is the bank slice itself and the FMU reads and writes the bank. Otherwise
 * `values` is a staging buffer of the FMU's element type and the core converts as a C
 * cast does (round to nearest for Float32, modulo 2^bits for integers, != 0 for
 * fmi3Boolean); a set whose value the FMU's type cannot hold (an integer that would wrap,
 * a finite Real that becomes inf as Float32) and a get of an UInt32 / Int64 / UInt64 value
 * outside int32 stop the block with CORE_STOP_RANGE (flag `check`).
 *
 * Gather (core_gather): per unit and kind, in_bank[dst + i] = out_bank[src[i]] for
 * i < n, then for the conversions in_bank[dst + at[j]] = x * scale[j] + offset[j] (two
 * roundings: compile without floating-point contraction, -ffp-contract=off). An int32
 * destination with a conversion receives the product truncated toward zero.
 *
 * ------------------------------------------------------------------------------------
 * Call order of one step k (t = t0 + k * h, the doStep from t to t + h)
 * ------------------------------------------------------------------------------------
 * CORE_JACOBI:
 *   1. every unit's gather (scenario order);
 *   2. for each unit in scenario order: its sets (time t), its doStep(t, h);
 *   3. for each unit in scenario order: its gets (time t + h);
 *   4. with a propagation plan (core_plan), for each visit in order:
 *        not a loop: for its one unit: gather, sets, gets (time t + h);
 *        a loop: sweep = copy every output bank aside, then for each of its units:
 *          gather, sets, gets; repeated until every output bank entry a satisfies
 *          |a - b| <= rtol * |b| against its copy b (a NaN never does, equal infinities
 *          do), or, from the third sweep, every entry equals its value two sweeps
 *          before and lies within cycle_rtol of b (a two-cycle at rounding level), at
 *          most max_sweeps times, else CORE_STOP_LOOP;
 *      then for each unit of final_sets: gather, sets.
 * CORE_GAUSS_SEIDEL: for each unit of `order`: gather, sets (time t), doStep(t, h),
 *   gets (time t + h).
 * After the step: when `screen`, every entry of the real output bank must be finite, else
 * CORE_STOP_NON_FINITE (the step is not counted); then the beacon's steps completed is
 * k + 1 and its call in progress -1.
 *
 * Beacon (the supervisor's page, master/engine/beacon.py), written exactly as the Python
 * loop writes it: before a unit's sets ints[0] = marks[0] (unit * 8 + 1), before its doStep
 * ints[0] = marks[1] (unit * 8 + 2), ints[1] += 1 and reals[0] = t, before its gets
 * ints[0] = marks[2] (unit * 8 + 3); after each completed step ints[2] = k + 1 and
 * ints[0] = -1. A NULL beacon is not written.
 *
 * Statuses: OK goes on; Warning (1) goes on and adds one to the unit's `warnings`, for
 * every call; any other status of a get or set stops the block (CORE_STOP_STATUS) right
 * after that call. A doStep stops the block (CORE_STOP_STATUS) right after the call when
 * its status is neither OK nor Warning (a Warning then is not counted: the caller judges
 * the status), and, for FMI 3.0, when it sets terminateSimulation or earlyReturn (its
 * out-arguments are in the unit's fmi3 fields for the caller to read). The caller decides;
 * when the step goes on (a completed step), it calls core_run_block again with
 * k_first = stop.k and resume = stop.resume, and the core continues step k right after
 * that doStep.
 *
 * Timers: step_ns accumulates the time inside each doStep, io_ns inside the gets and sets
 * (counted in ticks of the time-stamp counter on x86-64, else of the monotonic clock, and
 * added in nanoseconds when core_run_block returns; the nanosecond clock is
 * CLOCK_MONOTONIC on POSIX, QueryPerformanceCounter on Windows). Only every
 * CORE_TIME_EVERY-th step entered is timed (a clock read costs about as much as a get
 * of a C FMU): a caller scales the timers by steps_entered / steps_timed.
 */
#ifndef MASTER_CORE_H
#define MASTER_CORE_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

/* one step in this many is timed (core_system.steps_timed) */
#define CORE_TIME_EVERY 8

#ifdef __cplusplus
extern "C" {
#endif

/* how the entry points are declared; define CORE_API before including to change it
 * (e.g. empty, for a core linked into another shared library) */
#ifndef CORE_API
#if defined(_WIN32)
#define CORE_API __declspec(dllexport)
#else
#define CORE_API __attribute__((visibility("default")))
#endif
#endif

/* the version of the structures below; core_abi_version() returns it */
#define CORE_ABI 2

/* ---- element types of a transfer's `values` (the FMU's side) ---- */
enum core_elem {
    CORE_F64 = 0,   /* fmi2Real, fmi3Float64 */
    CORE_F32 = 1,
    CORE_I8 = 2,
    CORE_U8 = 3,
    CORE_I16 = 4,
    CORE_U16 = 5,
    CORE_I32 = 6,   /* fmi2Integer, fmi2Boolean (int), fmi3Int32 */
    CORE_U32 = 7,
    CORE_I64 = 8,
    CORE_U64 = 9,
    CORE_BOOL8 = 10 /* fmi3Boolean (C bool, one byte) */
};

/* ---- bank kinds ---- */
enum core_kind { CORE_REAL = 0, CORE_INT = 1, CORE_BOOL = 2, CORE_KINDS = 3 };

/* ---- the call a stop happened in (the beacon's codes) ---- */
enum core_call { CORE_CALL_NONE = 0, CORE_CALL_SET = 1, CORE_CALL_STEP = 2, CORE_CALL_GET = 3 };

/* ---- algorithms ---- */
enum core_algorithm { CORE_JACOBI = 0, CORE_GAUSS_SEIDEL = 1 };

/* ---- why core_run_block returned ---- */
enum core_reason {
    CORE_FINISHED = 0,      /* k_end reached */
    CORE_BUDGET = 1,        /* budget_ns spent (checked after each step): k steps done, go on */
    CORE_STOPPED = 2,       /* *stop_flag was non-zero after a step: k steps done */
    CORE_STOP_STATUS = 3,   /* a call returned a status the caller must judge (unit, call,
                               transfer, status, k, time, resume) */
    CORE_STOP_NON_FINITE = 4, /* a real output is NaN or inf after step k (k steps done) */
    CORE_STOP_RANGE = 5,    /* a staged transfer's value does not fit (unit, call, transfer);
                               for a set the FMU was not called, for a get it was */
    CORE_STOP_LOOP = 6,     /* the loop visit `visit` did not converge in step k */
    CORE_STOP_INVALID = 7   /* the system is malformed (unknown algorithm, element type) */
};

/* a function pointer of any signature (cast to one of those below to be called) */
typedef void (*core_fn)(void);

/* FMI 2.0 and 3.0 signatures the core calls (value references are 32-bit unsigned in both) */
typedef int (*core_fmi2_get_set)(void *c, const uint32_t *vr, size_t nvr, void *values);
typedef int (*core_fmi3_get_set)(void *c, const uint32_t *vr, size_t nvr, void *values, size_t nvalues);
typedef int (*core_fmi2_do_step)(void *c, double t, double h, int no_set_prior);
typedef int (*core_fmi3_do_step)(void *c, double t, double h, bool no_set_prior, bool *event_needed,
                                 bool *terminate, bool *early_return, double *last_successful_time);

typedef struct core_transfer {
    core_fn fn;             /* fmi2Get/Set<T> or fmi3Get/Set<T> of the unit */
    const uint32_t *vrs;    /* n value references */
    int64_t n;
    int32_t elem;           /* enum core_elem of `values` */
    int32_t kind;           /* enum core_kind of the bank slice */
    void *values;           /* what the FMU reads / writes: the bank slice, or the staging buffer */
    void *bank;             /* the bank slice (double* for CORE_REAL, int32_t* otherwise) */
    int32_t staged;         /* 1: values is a staging buffer, converted to / from bank */
    int32_t check;          /* 1: a value that does not fit is CORE_STOP_RANGE (see file doc) */
} core_transfer;

typedef struct core_gather {
    int32_t kind;           /* enum core_kind */
    int32_t n;              /* inputs of this kind of the unit */
    int64_t dst;            /* first entry of the unit's slice in the input bank */
    const int64_t *src;     /* n indices into the output bank */
    int32_t n_conv;         /* conversions: at (relative to dst), scale, offset */
    const int64_t *at;
    const double *scale;
    const double *offset;
} core_gather;

typedef struct core_unit {
    int32_t fmi;            /* 2 or 3 */
    int32_t no_prior_state; /* doStep's noSetFMUStatePriorToCurrentPoint */
    void *component;        /* fmi2Component / fmi3Instance */
    core_fn do_step;        /* core_fmi2_do_step or core_fmi3_do_step */
    core_transfer *sets;
    int32_t n_sets;
    core_transfer *gets;
    int32_t n_gets;
    core_gather *gathers;
    int32_t n_gathers;
    int64_t marks[3];       /* beacon codes while setting, stepping, getting */
    /* kept by the core */
    int64_t step_ns;        /* time inside doStep [ns] */
    int64_t io_ns;          /* time inside gets and sets [ns] */
    int64_t warnings;       /* Warning statuses returned */
    /* fmi3DoStep's out-arguments (required for an FMI 3.0 unit; the caller may point
     * them at its own, to read them after a CORE_STOP_STATUS of the doStep) */
    bool *event_needed;
    bool *terminate;
    bool *early_return;
    double *last_successful_time;
    /* the core's scratch: ticks of the block in progress */
    int64_t step_ticks;
    int64_t io_ticks;
} core_unit;

typedef struct core_banks {
    double *out_real;
    int32_t *out_int;
    int32_t *out_bool;
    double *in_real;
    int32_t *in_int;
    int32_t *in_bool;
    int64_t n_out[CORE_KINDS]; /* entries of each output bank (all compared in a loop sweep) */
    /* scratch of n_out entries per kind for a loop sweep's copy */
    double *before_real;
    int32_t *before_int;
    int32_t *before_bool;
    /* the same, of the sweep before that (a two-cycle at rounding level) */
    double *before2_real;
    int32_t *before2_int;
    int32_t *before2_bool;
} core_banks;

typedef struct core_visit {
    int32_t first;          /* its units are plan.units[first .. first + n) */
    int32_t n;
    int32_t loop;           /* 1: swept until converged */
    int32_t sweeps;         /* kept by the core: sweeps of its latest propagation */
    int32_t max_sweeps;     /* kept by the core: the most any step needed */
} core_visit;

typedef struct core_plan {
    core_visit *visits;
    int32_t n_visits;
    const int32_t *units;   /* unit indices of the visits */
    const int32_t *final_sets;
    int32_t n_final;
    double rtol;
    int32_t max_sweeps;
    /* also converged: from the third sweep, outputs equal to those two sweeps before and
     * within cycle_rtol of the last (the fixed point reached to rounding) */
    double cycle_rtol;
} core_plan;

typedef struct core_system {
    int32_t abi;            /* CORE_ABI */
    int32_t algorithm;      /* enum core_algorithm */
    core_unit *units;
    int32_t n_units;
    const int32_t *order;   /* Gauss-Seidel: unit indices in stepping order */
    int32_t n_order;
    core_plan *plan;        /* Jacobi: the propagation plan, NULL: none (classic Jacobi) */
    core_banks banks;
    int32_t screen;         /* 1: the non-finite screen after every step */
    int64_t *beacon_ints;   /* the beacon (NULL: none) */
    double *beacon_reals;
    volatile const int32_t *stop_flag; /* checked after every step, NULL: never */
    /* the core's: where its tick clock was calibrated (set by the first block; zero them
     * to start again) */
    int64_t clock_origin_ns;
    int64_t clock_origin_ticks;
    /* the core's: the steps entered and those of them timed (every CORE_TIME_EVERY-th);
     * the timers hold the timed steps' time: scale by steps_entered / steps_timed */
    int64_t steps_entered;
    int64_t steps_timed;
} core_system;

typedef struct core_stop {
    int32_t reason;         /* enum core_reason */
    int32_t unit;           /* the unit's index (-1: none) */
    int32_t call;           /* enum core_call */
    int32_t transfer;       /* index into the unit's sets or gets (-1: none) */
    int32_t status;         /* the status the call returned */
    int32_t resume;         /* CORE_STOP_STATUS of a doStep: give it back to continue step k */
    int32_t visit;          /* CORE_STOP_LOOP: the visit */
    int32_t pad;
    int64_t k;              /* steps completed (the stop is inside step k, or after it) */
    double time;            /* the time argument of the call (t for sets and doStep, t + h for gets) */
} core_stop;

/* CORE_ABI */
CORE_API int32_t core_abi_version(void);

/* Run steps k_first .. k_end - 1 (step k from t0 + k * h to t0 + k * h + h). resume: 0 to
 * begin step k_first, or stop->resume of a CORE_STOP_STATUS doStep to continue that step
 * right after the doStep. budget_ns > 0: return CORE_BUDGET after the first step that ends
 * when that much time has passed since the call. Returns the steps completed (also
 * stop->k); stop->reason says why it returned. */
CORE_API int64_t core_run_block(core_system *s, double t0, double h, int64_t k_first, int64_t k_end,
                                int32_t resume, int64_t budget_ns, core_stop *stop);

/* the core's clock [ns], monotonic */
CORE_API int64_t core_clock_ns(void);

#ifdef __cplusplus
}
#endif
#endif /* MASTER_CORE_H */
