/*
 * The FMU container of `master export-fmu`: one FMI 2.0 or 3.0 co-simulation FMU whose
 * binary loads the embedded FMUs from its resources/ folder and steps them with the
 * compiled core (master/engine/core/core.c) as its master.
 *
 * Files:
 *   container.h          this: the container's data and the functions the files share
 *   container_config.c   the one reader of resources/container.txt (its format:
 *                        master/engine/export/config.py, the one writer) -> cx_container
 *                        with its core_system (units, transfers, gathers, banks, plan)
 *   container_units.c    the embedded FMUs: loading (dlopen / LoadLibrary), their FMI
 *                        2.0 / 3.0 life-cycle calls, single values, the exchange of one unit
 *   container_run.c      what the container does: initialisation as master/engine/lifecycle.py
 *                        does it, doStep as whole inner steps through core_run_block, the
 *                        exposed variables, shutdown
 *   container_fmi2.c     the FMI 2.0 co-simulation interface on top (CX_FMI == 2)
 *   container_fmi3.c     the FMI 3.0 co-simulation interface on top (CX_FMI == 3)
 */
#ifndef CX_CONTAINER_H
#define CX_CONTAINER_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

#include "core.h"

/* status codes (the same numbers in FMI 2.0 and 3.0) */
enum { CX_OK = 0, CX_WARNING = 1, CX_DISCARD = 2, CX_ERROR = 3, CX_FATAL = 4 };
/* value kinds of the config (the banks' three, and String for values only) */
enum { CX_REAL = CORE_REAL, CX_INT = CORE_INT, CX_BOOL = CORE_BOOL, CX_STRING = 3, CX_NKINDS = 4 };

struct cx_container;

typedef struct cx_port {
    uint32_t vr;
    int64_t index;            /* into the bank of its kind */
    char *name;               /* the unit's variable */
} cx_port;

typedef struct cx_unit {
    char *name;
    int fmi;                  /* 2 or 3 */
    char *id;                 /* model identifier */
    char *token;              /* GUID / instantiation token */
    char *folder;             /* under resources/ */
    int has_tolerance;
    double tolerance;
    struct cx_container *owner;
    void *lib;
    void *inst;
    void *callbacks;          /* FMI 2.0: its fmi2CallbackFunctions (kept while it lives) */
    char *resource_location;  /* what its instantiate is given */
    int entered, initialized, failed, fatal;
    /* life cycle (FMI 2.0 or 3.0 functions of this unit) */
    core_fn instantiate, free_instance, setup, enter, exit_init, terminate, do_step;
    core_fn get[CX_NKINDS], set[CX_NKINDS];
    /* the connected outputs and inputs of each bank kind (consecutive bank indices) */
    cx_port *outs[CORE_KINDS], *ins[CORE_KINDS];
    int n_outs[CORE_KINDS], n_ins[CORE_KINDS];
    /* fmi3DoStep's out-arguments, pointed at by the core unit */
    bool event_needed, terminate_requested, early_return;
    double last_successful_time;
} cx_unit;

typedef struct cx_value {     /* a parameter or start value of the scenario */
    int unit, kind;
    uint32_t vr;
    double r;
    int32_t i;
    char *s;
} cx_value;

typedef struct cx_exposed {   /* a variable of the container */
    uint32_t vr;              /* the container's value reference (1..) */
    int causality;            /* CX_INPUT, CX_OUTPUT, CX_PARAMETER */
    int kind;
    int unit;
    uint32_t uvr;             /* the unit's value reference */
    char *name;
    int pending;              /* set by the host before the units were set up: applied then */
    double r;
    int32_t i;
    char *s;
} cx_exposed;

enum { CX_INPUT = 0, CX_OUTPUT = 1, CX_PARAMETER = 2 };

typedef struct cx_link {
    int kind;
    int64_t src, dst;
    double scale, offset;
} cx_link;

typedef struct cx_group {     /* an initialisation component */
    int loop, n;
    int32_t *units;
} cx_group;

/* the host's logger, set by the FMI 2.0 / 3.0 interface */
typedef void (*cx_host_log)(struct cx_container *c, int status, const char *category, const char *message);

typedef struct cx_container {
    char *instance_name;
    char *resources;          /* the container's resources folder, with a trailing '/' */
    cx_host_log log;
    void *host_env;           /* the interface's own data (callbacks, environment) */
    int logging_on;
    /* the configuration */
    double start, stop, step;
    int algorithm, propagate, screen;
    double init_rtol;         /* an initialisation loop settled: no output changed by more, relative */
    int init_max_sweeps;
    cx_unit *units;
    int n_units;
    cx_link *links;
    int n_links;
    cx_value *values;
    int n_values;
    cx_group *init;
    int n_init;
    cx_exposed *exposed;
    int n_exposed;
    int64_t n_out[CORE_KINDS], n_in[CORE_KINDS];
    /* the core's system, built from the configuration */
    core_system sys;
    core_plan plan;
    int32_t *order;
    /* the run */
    double t0;                /* start time the host set up */
    int64_t k;                /* inner steps done */
    int set_up, initialized, failed;
} cx_container;

/* container_config.c */
cx_container *cx_read_config(const char *path, cx_host_log log, void *host_env, char *why, size_t why_size);
void cx_free_config(cx_container *c);
char *cx_strdup(const char *text);

/* container_units.c */
void cx_log(cx_container *c, int status, const char *fmt, ...);
int cx_load_unit(cx_container *c, cx_unit *u);
int cx_unit_instantiate(cx_container *c, cx_unit *u);
int cx_unit_setup(cx_container *c, cx_unit *u, double start, double stop);
int cx_unit_enter(cx_container *c, cx_unit *u, double start, double stop);
int cx_unit_exit(cx_container *c, cx_unit *u);
void cx_unit_terminate(cx_container *c, cx_unit *u);
void cx_unit_free(cx_container *c, cx_unit *u);
int cx_unit_set(cx_container *c, cx_unit *u, int kind, uint32_t vr, double r, int32_t i, const char *s);
int cx_unit_get(cx_container *c, cx_unit *u, int kind, uint32_t vr, double *r, int32_t *i, const char **s);
int cx_gather_unit(cx_container *c, int unit);
int cx_set_inputs(cx_container *c, int unit);
int cx_get_outputs(cx_container *c, int unit);
int cx_build_core(cx_container *c);
void cx_free_core(cx_container *c);

/* container_run.c */
cx_container *cx_instantiate(const char *instance_name, const char *resources, cx_host_log log, void *host_env,
                             int logging_on);
int cx_setup(cx_container *c, double start, double stop);
int cx_enter(cx_container *c);
int cx_exit(cx_container *c);
int cx_do_step(cx_container *c, double t, double h);
int cx_terminate(cx_container *c);
void cx_free(cx_container *c);
cx_exposed *cx_find(cx_container *c, uint32_t vr, int kind, const char *function);
int cx_set_exposed(cx_container *c, cx_exposed *e, double r, int32_t i, const char *s);
int cx_get_exposed(cx_container *c, cx_exposed *e, double *r, int32_t *i, const char **s);
int cx_path_from_uri(const char *uri, char *out, size_t size);

#endif
