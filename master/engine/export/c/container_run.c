/* What the container does, whatever its FMI version: instantiation (the configuration,
 * every embedded FMU loaded and instantiated, the core's system built), set-up and
 * initialisation as master/engine/lifecycle.py does them, doStep as whole inner steps of
 * the scenario's step through the compiled core (core_run_block), the exposed variables,
 * terminate and free. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "container.h"

static const char *const KIND_NAME[] = {"Real", "Integer", "Boolean", "String"};

static int hexval(char ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* a file URI (FMI 2.0 fmuResourceLocation) as a path: file:///p, file:/p, file://localhost/p;
 * a drive letter (file:///C:/p) loses the leading '/'; %XX decoded */
int cx_path_from_uri(const char *uri, char *out, size_t size) {
    const char *p = uri;
    size_t n = 0;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    else if (strncmp(p, "file:", 5) == 0) return -1;
    if (p[0] == '/' && p[1] && p[2] == ':') p++;
    for (; *p && n + 1 < size; p++) {
        if (*p == '%' && hexval(p[1]) >= 0 && hexval(p[2]) >= 0) {
            out[n++] = (char)(hexval(p[1]) * 16 + hexval(p[2]));
            p += 2;
        } else {
            out[n++] = *p;
        }
    }
    out[n] = 0;
    return 0;
}

cx_container *cx_instantiate(const char *instance_name, const char *resources, cx_host_log log, void *host_env,
                             int logging_on) {
    char path[4096], why[1024] = "";
    size_t n = strlen(resources);
    cx_container *c;
    int i, st = CX_OK;
    const char *sep = n && (resources[n - 1] == '/' || resources[n - 1] == '\\') ? "" : "/";
    snprintf(path, sizeof path, "%s%scontainer.txt", resources, sep);
    c = cx_read_config(path, log, host_env, why, sizeof why);
    if (!c) {
        cx_container shell;
        memset(&shell, 0, sizeof shell);
        shell.log = log;
        shell.host_env = host_env;
        shell.instance_name = (char *)instance_name;
        cx_log(&shell, CX_ERROR, "%s", why[0] ? why : "cannot read the container's configuration");
        return NULL;
    }
    c->instance_name = cx_strdup(instance_name ? instance_name : "");
    c->logging_on = logging_on;
    snprintf(path, sizeof path, "%s%s", resources, sep);
    c->resources = cx_strdup(path);
    for (i = 0; i < c->n_units && st == CX_OK; i++) st = cx_load_unit(c, &c->units[i]);
    for (i = 0; i < c->n_units && st == CX_OK; i++) st = cx_unit_instantiate(c, &c->units[i]);
    if (st == CX_OK) st = cx_build_core(c);
    if (st != CX_OK) {
        cx_free(c);
        return NULL;
    }
    return c;
}

static int apply_pending(cx_container *c) {
    int i, st = CX_OK;
    for (i = 0; i < c->n_exposed; i++) {
        cx_exposed *e = &c->exposed[i];
        if (!e->pending) continue;
        e->pending = 0;
        if (cx_unit_set(c, &c->units[e->unit], e->kind, e->uvr, e->r, e->i, e->s) != CX_OK) st = CX_ERROR;
    }
    return st;
}

int cx_setup(cx_container *c, double start, double stop) {
    int i, st = CX_OK;
    c->t0 = start;
    c->stop = stop;
    for (i = 0; i < c->n_units; i++)
        if (cx_unit_setup(c, &c->units[i], start, stop) != CX_OK) st = CX_ERROR;
    if (st != CX_OK) return st;
    for (i = 0; i < c->n_values; i++) {   /* the scenario's parameters, then its start values */
        const cx_value *v = &c->values[i];
        if (cx_unit_set(c, &c->units[v->unit], v->kind, v->vr, v->r, v->i, v->s) != CX_OK) st = CX_ERROR;
    }
    c->set_up = 1;
    if (st == CX_OK) st = apply_pending(c);   /* the host's values win over the scenario's */
    return st;
}

int cx_enter(cx_container *c) {
    int i, st = CX_OK;
    for (i = 0; i < c->n_units; i++)
        if (cx_unit_enter(c, &c->units[i], c->t0, c->stop) != CX_OK) st = CX_ERROR;
    return st;
}

static int visit(cx_container *c, int unit) {
    cx_gather_unit(c, unit);
    if (cx_set_inputs(c, unit) != CX_OK) return CX_ERROR;
    return cx_get_outputs(c, unit);
}

static int close_to(double a, double b, double rtol) {
    if (a == b) return 1;     /* equal infinities too */
    return fabs(a - b) <= rtol * fabs(b);   /* a NaN never is */
}

static int settled(cx_container *c) {
    const core_banks *b = &c->sys.banks;
    int64_t i;
    for (i = 0; i < b->n_out[CORE_REAL]; i++) if (!close_to(b->out_real[i], b->before_real[i], c->init_rtol)) return 0;
    for (i = 0; i < b->n_out[CORE_INT]; i++)
        if (!close_to((double)b->out_int[i], (double)b->before_int[i], c->init_rtol)) return 0;
    for (i = 0; i < b->n_out[CORE_BOOL]; i++)
        if (!close_to((double)b->out_bool[i], (double)b->before_bool[i], c->init_rtol)) return 0;
    return 1;
}

static void copy_aside(cx_container *c) {
    core_banks *b = &c->sys.banks;
    memcpy(b->before_real, b->out_real, (size_t)b->n_out[CORE_REAL] * sizeof(double));
    memcpy(b->before_int, b->out_int, (size_t)b->n_out[CORE_INT] * sizeof(int32_t));
    memcpy(b->before_bool, b->out_bool, (size_t)b->n_out[CORE_BOOL] * sizeof(int32_t));
}

/* step 6 of the call order: outputs propagated to inputs, component by component
 * (loops_only: the components with a loop alone, swept again after exit for FMUs that
 * compute their outputs only there) */
static int propagate_initial(cx_container *c, int loops_only) {
    int g, j, sweep;
    for (g = 0; g < c->n_init; g++) {
        const cx_group *grp = &c->init[g];
        if (loops_only && !grp->loop) continue;
        for (sweep = 1; sweep <= (grp->loop ? c->init_max_sweeps : 1); sweep++) {
            if (grp->loop) copy_aside(c);
            for (j = 0; j < grp->n; j++)
                if (visit(c, grp->units[j]) != CX_OK) return CX_ERROR;
            if (!grp->loop || settled(c)) break;
        }
    }
    return CX_OK;
}

/* step 7: exit in the same order, each unit's inputs from the units that exited before it;
 * the loops swept once more; then every connected input set once more from the outputs at t0 */
int cx_exit(cx_container *c) {
    int g, j, st = CX_OK;
    if (propagate_initial(c, 0) != CX_OK) {
        cx_log(c, CX_ERROR, "initialisation (propagating outputs to inputs) failed");
        c->failed = 1;
        return CX_ERROR;
    }
    for (g = 0; g < c->n_init; g++) {
        for (j = 0; j < c->init[g].n; j++) {
            int u = c->init[g].units[j];
            if (c->units[u].failed) continue;
            cx_gather_unit(c, u);
            if (cx_set_inputs(c, u) != CX_OK || cx_unit_exit(c, &c->units[u]) != CX_OK || cx_get_outputs(c, u) != CX_OK)
                st = CX_ERROR;
        }
    }
    if (st == CX_OK && propagate_initial(c, 1) != CX_OK) {
        cx_log(c, CX_ERROR, "initialisation (propagating outputs to inputs after exit) failed");
        st = CX_ERROR;
    }
    if (st == CX_OK) {
        for (j = 0; j < c->n_units; j++) cx_gather_unit(c, j);
        for (j = 0; j < c->n_units && st == CX_OK; j++) st = cx_set_inputs(c, j);
    }
    c->initialized = st == CX_OK;
    c->failed = st != CX_OK;
    c->k = 0;
    return st;
}

static void name_non_finite(cx_container *c, double t) {
    int i, j;
    for (i = 0; i < c->n_units; i++) {
        const cx_unit *u = &c->units[i];
        for (j = 0; j < u->n_outs[CORE_REAL]; j++) {
            double x = c->sys.banks.out_real[u->outs[CORE_REAL][j].index];
            if (!isfinite(x)) {
                cx_log(c, CX_ERROR, "unit '%s': output '%s' is %s at t = %.9g s (the non-finite screen)", u->name,
                       u->outs[CORE_REAL][j].name, isnan(x) ? "NaN" : "inf", t);
                return;
            }
        }
    }
}

static const char *call_name(const cx_unit *u, int call) {
    if (call == CORE_CALL_STEP) return u->fmi == 3 ? "fmi3DoStep" : "fmi2DoStep";
    if (call == CORE_CALL_SET) return "setting its inputs";
    if (call == CORE_CALL_GET) return "getting its outputs";
    return "a call";
}

static int stopped(cx_container *c, const core_stop *stop) {
    cx_unit *u = stop->unit >= 0 && stop->unit < c->n_units ? &c->units[stop->unit] : NULL;
    double t = stop->time;
    c->failed = 1;
    switch (stop->reason) {
    case CORE_STOP_STATUS:
        if (u && stop->status <= CX_WARNING) {
            cx_log(c, CX_ERROR, "unit '%s': %s at t = %.9g s asked to %s, which an exported FMU does not pass on",
                   u->name, call_name(u, stop->call), t, u->terminate_requested ? "end the simulation" : "return early");
        } else if (u) {
            u->failed = stop->status >= CX_ERROR;
            u->fatal = stop->status == CX_FATAL;
            cx_log(c, CX_ERROR, "unit '%s': %s at t = %.9g s returned status %d", u->name, call_name(u, stop->call), t,
                   stop->status);
        }
        break;
    case CORE_STOP_NON_FINITE:
        name_non_finite(c, c->t0 + (double)(stop->k + 1) * c->step);
        break;
    case CORE_STOP_RANGE:
        cx_log(c, CX_ERROR, "unit '%s': a value of %s at t = %.9g s does not fit its type", u ? u->name : "?",
               u ? call_name(u, stop->call) : "a call", t);
        break;
    case CORE_STOP_LOOP:
        cx_log(c, CX_ERROR, "the algebraic loop of direct-feedthrough units (visit %d of the propagation plan) did not "
               "converge in %d sweeps at t = %.9g s", stop->visit, (int)c->plan.max_sweeps, t);
        break;
    default:
        cx_log(c, CX_ERROR, "the compiled core refused the system (reason %d)", stop->reason);
    }
    return CX_ERROR;
}

int cx_do_step(cx_container *c, double t, double h) {
    double n_real = h / c->step, expected = c->t0 + (double)c->k * c->step;
    int64_t n = (int64_t)llround(n_real), k_end;
    core_stop stop;
    if (c->failed || !c->initialized) {
        cx_log(c, CX_ERROR, "doStep: the container %s", c->failed ? "has failed before" : "is not initialised");
        return CX_ERROR;
    }
    if (n < 1 || fabs((double)n * c->step - h) > 1e-9 * h) {
        cx_log(c, CX_ERROR, "doStep: the communication step %.17g s is not a whole number of the system's inner steps "
               "(%.17g s); use a multiple of it", h, c->step);
        return CX_ERROR;
    }
    if (fabs(t - expected) > 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0)) {
        cx_log(c, CX_ERROR, "doStep: the communication point %.17g s is not where the system is (%.17g s)", t,
               expected);
        return CX_ERROR;
    }
    k_end = c->k + n;
    memset(&stop, 0, sizeof stop);
    for (;;) {
        core_run_block(&c->sys, c->t0, c->step, c->k, k_end, 0, 0, &stop);
        c->k = stop.k;
        if (stop.reason == CORE_FINISHED) return CX_OK;
        if (stop.reason != CORE_BUDGET && stop.reason != CORE_STOPPED) return stopped(c, &stop);
    }
}

int cx_terminate(cx_container *c) {
    int i;
    for (i = 0; i < c->n_units; i++) cx_unit_terminate(c, &c->units[i]);
    return CX_OK;
}

void cx_free(cx_container *c) {
    int i;
    if (!c) return;
    for (i = 0; i < c->n_units; i++) cx_unit_free(c, &c->units[i]);
    cx_free_core(c);
    cx_free_config(c);
}

cx_exposed *cx_find(cx_container *c, uint32_t vr, int kind, const char *function) {
    cx_exposed *e;
    if (vr < 1 || vr > (uint32_t)c->n_exposed || c->exposed[vr - 1].vr != vr) {
        cx_log(c, CX_ERROR, "%s: no variable has value reference %u", function, (unsigned)vr);
        return NULL;
    }
    e = &c->exposed[vr - 1];
    if (e->kind != kind) {
        cx_log(c, CX_ERROR, "%s: variable '%s' (value reference %u) is a %s, not a %s", function, e->name,
               (unsigned)vr, KIND_NAME[e->kind], KIND_NAME[kind]);
        return NULL;
    }
    return e;
}

int cx_set_exposed(cx_container *c, cx_exposed *e, double r, int32_t i, const char *s) {
    if (e->causality == CX_OUTPUT) {
        cx_log(c, CX_ERROR, "variable '%s' is an output; it cannot be set", e->name);
        return CX_ERROR;
    }
    if (!c->set_up) {   /* kept until the units are set up (after the scenario's own values) */
        e->pending = 1;
        e->r = r;
        e->i = i;
        if (e->kind == CX_STRING) {
            free(e->s);
            e->s = cx_strdup(s ? s : "");
        }
        return CX_OK;
    }
    return cx_unit_set(c, &c->units[e->unit], e->kind, e->uvr, r, i, s);
}

int cx_get_exposed(cx_container *c, cx_exposed *e, double *r, int32_t *i, const char **s) {
    if (e->pending) {
        *r = e->r;
        *i = e->i;
        *s = e->s;
        return CX_OK;
    }
    return cx_unit_get(c, &c->units[e->unit], e->kind, e->uvr, r, i, s);
}
