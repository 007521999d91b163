/* The core's system (master/engine/core/core.h) built from the container's configuration:
 * banks, each unit's transfers (one Get or Set per bank kind: the configuration gives
 * each unit's variables of a kind consecutive bank indices), gathers with their unit
 * conversions, the propagation plan and the Gauss-Seidel order. The initialisation
 * exchanges of one unit (gather, sets, gets) use the same tables. */
#include <stdlib.h>
#include <string.h>

#include "container.h"

static const int32_t ELEM2[CORE_KINDS] = {CORE_F64, CORE_I32, CORE_I32};
static const int32_t ELEM3[CORE_KINDS] = {CORE_F64, CORE_I32, CORE_BOOL8};

static void *bank_at(cx_container *c, int output, int kind, int64_t index) {
    core_banks *b = &c->sys.banks;
    if (kind == CORE_REAL) return (output ? b->out_real : b->in_real) + index;
    if (kind == CORE_INT) return (output ? b->out_int : b->in_int) + index;
    return (output ? b->out_bool : b->in_bool) + index;
}

static core_transfer transfer(cx_container *c, cx_unit *u, int kind, const cx_port *ports, int n, int output) {
    core_transfer t;
    uint32_t *vrs = (uint32_t *)calloc((size_t)n, sizeof(uint32_t));
    int i;
    memset(&t, 0, sizeof t);
    for (i = 0; i < n; i++) vrs[i] = ports[i].vr;
    t.fn = output ? u->get[kind] : u->set[kind];
    t.vrs = vrs;
    t.n = n;
    t.kind = kind;
    t.elem = u->fmi == 3 ? ELEM3[kind] : ELEM2[kind];
    t.bank = bank_at(c, output, kind, ports[0].index);
    t.staged = t.elem == CORE_BOOL8;
    t.values = t.staged ? calloc((size_t)n, sizeof(bool)) : t.bank;
    return t;
}

static int gathers(cx_container *c, cx_unit *u, core_unit *cu, int64_t **fed) {
    int kind, n = 0;
    cu->gathers = (core_gather *)calloc(CORE_KINDS, sizeof(core_gather));
    for (kind = 0; kind < CORE_KINDS; kind++) {
        int m = u->n_ins[kind], i, conv = 0;
        core_gather *g = &cu->gathers[n];
        int64_t *src, *at;
        double *scale, *offset;
        if (m == 0) continue;
        src = (int64_t *)calloc((size_t)m, sizeof(int64_t));
        at = (int64_t *)calloc((size_t)m, sizeof(int64_t));
        scale = (double *)calloc((size_t)m, sizeof(double));
        offset = (double *)calloc((size_t)m, sizeof(double));
        g->kind = kind;
        g->n = m;
        g->dst = u->ins[kind][0].index;
        for (i = 0; i < m; i++) {
            int64_t link = fed[kind][u->ins[kind][i].index];
            const cx_link *l;
            if (link < 0 || u->ins[kind][i].index != g->dst + i) {
                cx_log(c, CX_ERROR, "container.txt: input '%s' of unit '%s' is fed by no link, or the unit's inputs "
                       "are not consecutive in the bank", u->ins[kind][i].name, u->name);
                return CX_ERROR;
            }
            l = &c->links[link];
            src[i] = l->src;
            if (l->scale != 1.0 || l->offset != 0.0) {
                at[conv] = i;
                scale[conv] = l->scale;
                offset[conv] = l->offset;
                conv++;
            }
        }
        g->src = src;
        g->n_conv = conv;
        g->at = at;
        g->scale = scale;
        g->offset = offset;
        n++;
    }
    cu->n_gathers = n;
    return CX_OK;
}

static int transfers(cx_container *c, cx_unit *u, core_unit *cu) {
    int kind;
    cu->gets = (core_transfer *)calloc(CORE_KINDS, sizeof(core_transfer));
    cu->sets = (core_transfer *)calloc(CORE_KINDS, sizeof(core_transfer));
    for (kind = 0; kind < CORE_KINDS; kind++) {
        int i;
        for (i = 1; i < u->n_outs[kind]; i++)
            if (u->outs[kind][i].index != u->outs[kind][0].index + i) goto scattered;
        for (i = 1; i < u->n_ins[kind]; i++)
            if (u->ins[kind][i].index != u->ins[kind][0].index + i) goto scattered;
        if (u->n_outs[kind]) cu->gets[cu->n_gets++] = transfer(c, u, kind, u->outs[kind], u->n_outs[kind], 1);
        if (u->n_ins[kind]) cu->sets[cu->n_sets++] = transfer(c, u, kind, u->ins[kind], u->n_ins[kind], 0);
    }
    return CX_OK;
scattered:
    cx_log(c, CX_ERROR, "container.txt: the bank indices of unit '%s' are not consecutive", u->name);
    return CX_ERROR;
}

int cx_build_core(cx_container *c) {
    core_system *s = &c->sys;
    core_banks *b = &s->banks;
    int64_t *fed[CORE_KINDS];
    int i, kind, st = CX_OK;
    memset(s, 0, sizeof *s);
    s->abi = CORE_ABI;
    s->algorithm = c->algorithm;
    s->screen = c->screen;
    b->out_real = (double *)calloc((size_t)c->n_out[CORE_REAL] + 1, sizeof(double));
    b->in_real = (double *)calloc((size_t)c->n_in[CORE_REAL] + 1, sizeof(double));
    b->before_real = (double *)calloc((size_t)c->n_out[CORE_REAL] + 1, sizeof(double));
    b->out_int = (int32_t *)calloc((size_t)c->n_out[CORE_INT] + 1, sizeof(int32_t));
    b->in_int = (int32_t *)calloc((size_t)c->n_in[CORE_INT] + 1, sizeof(int32_t));
    b->before_int = (int32_t *)calloc((size_t)c->n_out[CORE_INT] + 1, sizeof(int32_t));
    b->out_bool = (int32_t *)calloc((size_t)c->n_out[CORE_BOOL] + 1, sizeof(int32_t));
    b->in_bool = (int32_t *)calloc((size_t)c->n_in[CORE_BOOL] + 1, sizeof(int32_t));
    b->before_bool = (int32_t *)calloc((size_t)c->n_out[CORE_BOOL] + 1, sizeof(int32_t));
    b->before2_real = (double *)calloc((size_t)c->n_out[CORE_REAL] + 1, sizeof(double));
    b->before2_int = (int32_t *)calloc((size_t)c->n_out[CORE_INT] + 1, sizeof(int32_t));
    b->before2_bool = (int32_t *)calloc((size_t)c->n_out[CORE_BOOL] + 1, sizeof(int32_t));
    for (kind = 0; kind < CORE_KINDS; kind++) {
        b->n_out[kind] = c->n_out[kind];
        fed[kind] = (int64_t *)malloc(((size_t)c->n_in[kind] + 1) * sizeof(int64_t));
        for (i = 0; i <= c->n_in[kind]; i++) fed[kind][i] = -1;
    }
    for (i = 0; i < c->n_links; i++) fed[c->links[i].kind][c->links[i].dst] = i;
    s->units = (core_unit *)calloc((size_t)c->n_units, sizeof(core_unit));
    s->n_units = c->n_units;
    for (i = 0; i < c->n_units && st == CX_OK; i++) {
        cx_unit *u = &c->units[i];
        core_unit *cu = &s->units[i];
        cu->fmi = u->fmi;
        cu->no_prior_state = 1;
        cu->component = u->inst;
        cu->do_step = u->do_step;
        cu->marks[0] = (int64_t)i * 8 + CORE_CALL_SET;
        cu->marks[1] = (int64_t)i * 8 + CORE_CALL_STEP;
        cu->marks[2] = (int64_t)i * 8 + CORE_CALL_GET;
        cu->event_needed = &u->event_needed;
        cu->terminate = &u->terminate_requested;
        cu->early_return = &u->early_return;
        cu->last_successful_time = &u->last_successful_time;
        st = transfers(c, u, cu);
        if (st == CX_OK) st = gathers(c, u, cu, fed);
    }
    for (kind = 0; kind < CORE_KINDS; kind++) free(fed[kind]);
    if (c->algorithm == CORE_GAUSS_SEIDEL) {
        s->order = c->order;
        s->n_order = c->n_units;
    } else if (c->propagate) {
        s->plan = &c->plan;
    }
    return st;
}

void cx_free_core(cx_container *c) {
    core_system *s = &c->sys;
    int i, j;
    for (i = 0; s->units && i < s->n_units; i++) {
        core_unit *cu = &s->units[i];
        for (j = 0; j < cu->n_gets; j++) {
            free((void *)cu->gets[j].vrs);
            if (cu->gets[j].staged) free(cu->gets[j].values);
        }
        for (j = 0; j < cu->n_sets; j++) {
            free((void *)cu->sets[j].vrs);
            if (cu->sets[j].staged) free(cu->sets[j].values);
        }
        for (j = 0; j < cu->n_gathers; j++) {
            free((void *)cu->gathers[j].src); free((void *)cu->gathers[j].at);
            free((void *)cu->gathers[j].scale); free((void *)cu->gathers[j].offset);
        }
        free(cu->gets); free(cu->sets); free(cu->gathers);
    }
    free(s->units);
    free(s->banks.out_real); free(s->banks.in_real); free(s->banks.before_real);
    free(s->banks.out_int); free(s->banks.in_int); free(s->banks.before_int);
    free(s->banks.out_bool); free(s->banks.in_bool); free(s->banks.before_bool);
    free(s->banks.before2_real); free(s->banks.before2_int); free(s->banks.before2_bool);
    memset(s, 0, sizeof *s);
}

/* ---- the exchange of one unit during initialisation (the core's tables) ---- */

int cx_gather_unit(cx_container *c, int unit) {
    const core_unit *cu = &c->sys.units[unit];
    int j;
    for (j = 0; j < cu->n_gathers; j++) {
        const core_gather *g = &cu->gathers[j];
        int i;
        if (g->kind == CORE_REAL) {
            double *dst = c->sys.banks.in_real + g->dst;
            for (i = 0; i < g->n; i++) dst[i] = c->sys.banks.out_real[g->src[i]];
            for (i = 0; i < g->n_conv; i++) dst[g->at[i]] = dst[g->at[i]] * g->scale[i] + g->offset[i];
        } else {
            int32_t *dst = (g->kind == CORE_INT ? c->sys.banks.in_int : c->sys.banks.in_bool) + g->dst;
            const int32_t *src = g->kind == CORE_INT ? c->sys.banks.out_int : c->sys.banks.out_bool;
            for (i = 0; i < g->n; i++) dst[i] = src[g->src[i]];
            for (i = 0; i < g->n_conv; i++)
                dst[g->at[i]] = (int32_t)((double)dst[g->at[i]] * g->scale[i] + g->offset[i]);
        }
    }
    return CX_OK;
}

static int call(cx_container *c, int unit, const core_transfer *t, const char *what) {
    cx_unit *u = &c->units[unit];
    int st = u->fmi == 3 ? ((core_fmi3_get_set)t->fn)(u->inst, t->vrs, (size_t)t->n, t->values, (size_t)t->n)
                         : ((core_fmi2_get_set)t->fn)(u->inst, t->vrs, (size_t)t->n, t->values);
    if (st > CX_WARNING) {
        u->failed = st == CX_ERROR || st == CX_FATAL;
        u->fatal = st == CX_FATAL;
        cx_log(c, CX_ERROR, "unit '%s': %s of its exchanged variables returned status %d", u->name, what, st);
        return CX_ERROR;
    }
    return CX_OK;
}

int cx_set_inputs(cx_container *c, int unit) {
    const core_unit *cu = &c->sys.units[unit];
    int j;
    for (j = 0; j < cu->n_sets; j++) {
        const core_transfer *t = &cu->sets[j];
        if (t->staged) {
            int64_t i;
            for (i = 0; i < t->n; i++) ((bool *)t->values)[i] = ((int32_t *)t->bank)[i] != 0;
        }
        if (call(c, unit, t, "setting") != CX_OK) return CX_ERROR;
    }
    return CX_OK;
}

int cx_get_outputs(cx_container *c, int unit) {
    const core_unit *cu = &c->sys.units[unit];
    int j;
    for (j = 0; j < cu->n_gets; j++) {
        const core_transfer *t = &cu->gets[j];
        if (call(c, unit, t, "getting") != CX_OK) return CX_ERROR;
        if (t->staged) {
            int64_t i;
            for (i = 0; i < t->n; i++) ((int32_t *)t->bank)[i] = ((bool *)t->values)[i] ? 1 : 0;
        }
    }
    return CX_OK;
}
