/* The one reader of the container's configuration, resources/container.txt (format:
 * master/engine/export/config.py). Two passes over the text: count the records, then
 * fill the arrays. Every problem names the line. */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "container.h"

#define MAX_FIELDS 64

typedef struct {
    char *why;
    size_t size;
    int line;
    int bad;
} reader;

static void fail(reader *r, const char *fmt, ...) {
    va_list ap;
    int n;
    if (r->bad) return;
    r->bad = 1;
    n = snprintf(r->why, r->size, "container.txt line %d: ", r->line);
    if (n < 0 || (size_t)n >= r->size) return;
    va_start(ap, fmt);
    vsnprintf(r->why + n, r->size - (size_t)n, fmt, ap);
    va_end(ap);
}

char *cx_strdup(const char *text) {
    size_t n = strlen(text) + 1;
    char *out = (char *)malloc(n);
    if (out) memcpy(out, text, n);
    return out;
}

static int hex(char ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* a text field: %XX decoded, "-" the empty text */
static char *text_field(reader *r, const char *field) {
    char *out = (char *)malloc(strlen(field) + 1), *w = out;
    if (!out) { fail(r, "out of memory"); return NULL; }
    if (strcmp(field, "-") == 0) { *out = 0; return out; }
    for (; *field; field++) {
        if (*field == '%') {
            int a = hex(field[1]), b = a < 0 ? -1 : hex(field[2]);
            if (b < 0) { fail(r, "bad %%XX escape in '%s'", field); break; }
            *w++ = (char)(a * 16 + b);
            field += 2;
        } else {
            *w++ = *field;
        }
    }
    *w = 0;
    return out;
}

static double real_field(reader *r, const char *field) {
    char *end;
    double x = strtod(field, &end);
    if (end == field || *end) fail(r, "'%s' is not a number", field);
    return x;
}

static long long int_field(reader *r, const char *field, long long lo, long long hi) {
    char *end;
    long long x;
    errno = 0;
    x = strtoll(field, &end, 10);
    if (end == field || *end || errno) fail(r, "'%s' is not an integer", field);
    else if (x < lo || x > hi) fail(r, "%lld is outside %lld..%lld", x, lo, hi);
    return x;
}

static int kind_field(reader *r, const char *field, int allow_string) {
    if (strcmp(field, "real") == 0) return CX_REAL;
    if (strcmp(field, "int") == 0) return CX_INT;
    if (strcmp(field, "bool") == 0) return CX_BOOL;
    if (allow_string && strcmp(field, "string") == 0) return CX_STRING;
    fail(r, "unknown kind '%s'", field);
    return CX_REAL;
}

static int split(char *line, char **fields) {
    int n = 0;
    char *tok = strtok(line, " \r");
    while (tok && n < MAX_FIELDS) {
        fields[n++] = tok;
        tok = strtok(NULL, " \r");
    }
    return n;
}

static char *read_all(const char *path, reader *r) {
    FILE *f = fopen(path, "rb");
    long size;
    char *text;
    if (!f) { fail(r, "cannot open %s", path); return NULL; }
    fseek(f, 0, SEEK_END);
    size = ftell(f);
    fseek(f, 0, SEEK_SET);
    text = (char *)malloc((size_t)size + 1);
    if (text && fread(text, 1, (size_t)size, f) != (size_t)size) { free(text); text = NULL; }
    fclose(f);
    if (!text) { fail(r, "cannot read %s", path); return NULL; }
    text[size] = 0;
    return text;
}

static int32_t *unit_list(reader *r, cx_container *c, char **f, int n) {
    int32_t *out = (int32_t *)calloc((size_t)(n > 0 ? n : 1), sizeof(int32_t));
    int i;
    for (i = 0; i < n && out; i++) out[i] = (int32_t)int_field(r, f[i], 0, c->n_units - 1);
    return out;
}

static void port(reader *r, cx_container *c, char **f, int n, int output) {
    cx_unit *u;
    int kind;
    cx_port *p;
    if (n != 6) { fail(r, "%s needs UNIT KIND VR INDEX NAME", f[0]); return; }
    u = &c->units[int_field(r, f[1], 0, c->n_units - 1)];
    kind = kind_field(r, f[2], 0);
    if (r->bad) return;
    p = output ? &u->outs[kind][u->n_outs[kind]++] : &u->ins[kind][u->n_ins[kind]++];
    p->vr = (uint32_t)int_field(r, f[3], 0, 0xFFFFFFFFLL);
    p->index = int_field(r, f[4], 0, 1LL << 40);
    p->name = text_field(r, f[5]);
    if (output && p->index + 1 > c->n_out[kind]) c->n_out[kind] = p->index + 1;
    if (!output && p->index + 1 > c->n_in[kind]) c->n_in[kind] = p->index + 1;
}

static void value(reader *r, cx_container *c, char **f, int n, cx_value *v) {
    if (n != 5) { fail(r, "value needs UNIT KIND VR VALUE"); return; }
    v->unit = (int)int_field(r, f[1], 0, c->n_units - 1);
    v->kind = kind_field(r, f[2], 1);
    v->vr = (uint32_t)int_field(r, f[3], 0, 0xFFFFFFFFLL);
    if (v->kind == CX_REAL) v->r = real_field(r, f[4]);
    else if (v->kind == CX_STRING) v->s = text_field(r, f[4]);
    else v->i = (int32_t)int_field(r, f[4], INT32_MIN, INT32_MAX);
}

static void exposed(reader *r, cx_container *c, char **f, int n, cx_exposed *e) {
    if (n != 7) { fail(r, "expose needs VR CAUSALITY KIND UNIT UVR NAME"); return; }
    e->vr = (uint32_t)int_field(r, f[1], 1, c->n_exposed);
    if (strcmp(f[2], "input") == 0) e->causality = CX_INPUT;
    else if (strcmp(f[2], "output") == 0) e->causality = CX_OUTPUT;
    else if (strcmp(f[2], "parameter") == 0) e->causality = CX_PARAMETER;
    else fail(r, "unknown causality '%s'", f[2]);
    e->kind = kind_field(r, f[3], 1);
    e->unit = (int)int_field(r, f[4], 0, c->n_units - 1);
    e->uvr = (uint32_t)int_field(r, f[5], 0, 0xFFFFFFFFLL);
    e->name = text_field(r, f[6]);
}

static void unit_record(reader *r, cx_container *c, char **f, int n, cx_unit *u) {
    if (n != 7) { fail(r, "unit needs NAME FMI ID TOKEN FOLDER TOL"); return; }
    u->owner = c;
    u->name = text_field(r, f[1]);
    u->fmi = (int)int_field(r, f[2], 2, 3);
    u->id = text_field(r, f[3]);
    u->token = text_field(r, f[4]);
    u->folder = text_field(r, f[5]);
    u->has_tolerance = strcmp(f[6], "-") != 0;
    if (u->has_tolerance) u->tolerance = real_field(r, f[6]);
}

/* pass 1: counts (units, links, values, groups, exposed; each unit's ports) */
static void count(reader *r, cx_container *c, char *text) {
    char *copy = cx_strdup(text), *line, *next, *f[MAX_FIELDS];
    int n, units = 0;
    r->line = 0;
    for (line = copy; line && *line && !r->bad; line = next) {
        next = strchr(line, '\n');
        if (next) *next++ = 0;
        r->line++;
        n = split(line, f);
        if (n == 0) continue;
        if (strcmp(f[0], "unit") == 0) units++;
        else if (strcmp(f[0], "link") == 0) c->n_links++;
        else if (strcmp(f[0], "value") == 0) c->n_values++;
        else if (strcmp(f[0], "init") == 0) c->n_init++;
        else if (strcmp(f[0], "visit") == 0) c->plan.n_visits++;
        else if (strcmp(f[0], "expose") == 0) c->n_exposed++;
        else if ((strcmp(f[0], "out") == 0 || strcmp(f[0], "in") == 0) && n >= 3) {
            int u = (int)int_field(r, f[1], 0, units - 1), kind = kind_field(r, f[2], 0);
            if (!r->bad) {
                if (f[0][0] == 'o') c->units[u].n_outs[kind]++;
                else c->units[u].n_ins[kind]++;
            }
        }
        if (strcmp(f[0], "unit") == 0) {
            c->units = (cx_unit *)realloc(c->units, (size_t)units * sizeof(cx_unit));
            memset(&c->units[units - 1], 0, sizeof(cx_unit));
            c->n_units = units;
        }
    }
    free(copy);
}

static void allocate(cx_container *c) {
    int i, k;
    for (i = 0; i < c->n_units; i++) {
        cx_unit *u = &c->units[i];
        for (k = 0; k < CORE_KINDS; k++) {
            u->outs[k] = (cx_port *)calloc((size_t)u->n_outs[k] + 1, sizeof(cx_port));
            u->ins[k] = (cx_port *)calloc((size_t)u->n_ins[k] + 1, sizeof(cx_port));
            u->n_outs[k] = u->n_ins[k] = 0;   /* counted again while filling */
        }
    }
    c->links = (cx_link *)calloc((size_t)c->n_links + 1, sizeof(cx_link));
    c->values = (cx_value *)calloc((size_t)c->n_values + 1, sizeof(cx_value));
    c->init = (cx_group *)calloc((size_t)c->n_init + 1, sizeof(cx_group));
    c->exposed = (cx_exposed *)calloc((size_t)c->n_exposed + 1, sizeof(cx_exposed));
    c->plan.visits = (core_visit *)calloc((size_t)c->plan.n_visits + 1, sizeof(core_visit));
}

/* a visit of the propagation plan: its units appended to the plan's unit list */
static void visit(reader *r, cx_container *c, char **f, int n, core_visit *v, int32_t **plan_units,
                  int *n_plan_units) {
    int32_t *more = unit_list(r, c, f + 2, n - 2);
    v->loop = (int)int_field(r, f[1], 0, 1);
    v->first = *n_plan_units;
    v->n = n - 2;
    *plan_units = (int32_t *)realloc(*plan_units, (size_t)(*n_plan_units + n - 2) * sizeof(int32_t));
    memcpy(*plan_units + *n_plan_units, more, (size_t)(n - 2) * sizeof(int32_t));
    *n_plan_units += n - 2;
    free(more);
}

static void record(reader *r, cx_container *c, char **f, int n, int *counters, int32_t **plan_units,
                   int *n_plan_units) {
    const char *w = f[0];
    if (strcmp(w, "time") == 0 && n == 4) {
        c->start = real_field(r, f[1]);
        c->stop = real_field(r, f[2]);
        c->step = real_field(r, f[3]);
        if (!(c->step > 0)) fail(r, "the inner step must be positive");
    } else if (strcmp(w, "algorithm") == 0 && n >= 2) {
        if (strcmp(f[1], "jacobi") == 0 && n == 3) {
            c->algorithm = CORE_JACOBI;
            c->propagate = (int)int_field(r, f[2], 0, 1);
        } else if (strcmp(f[1], "gauss-seidel") == 0) {
            c->algorithm = CORE_GAUSS_SEIDEL;
        } else {
            fail(r, "unknown algorithm '%s' (jacobi PROPAGATE, gauss-seidel)", f[1]);
        }
    } else if (strcmp(w, "sweeps") == 0 && n == 6) {
        c->init_rtol = real_field(r, f[1]);
        c->init_max_sweeps = (int)int_field(r, f[2], 1, 1000000);
        c->plan.rtol = real_field(r, f[3]);
        c->plan.max_sweeps = (int32_t)int_field(r, f[4], 1, 1000000);
        c->plan.cycle_rtol = real_field(r, f[5]);
    } else if (strcmp(w, "screen") == 0 && n == 2) {
        c->screen = (int)int_field(r, f[1], 0, 1);
    } else if (strcmp(w, "unit") == 0) {
        unit_record(r, c, f, n, &c->units[counters[0]++]);
    } else if (strcmp(w, "out") == 0 || strcmp(w, "in") == 0) {
        port(r, c, f, n, w[0] == 'o');
    } else if (strcmp(w, "link") == 0 && n == 6) {
        cx_link *l = &c->links[counters[1]++];
        l->kind = kind_field(r, f[1], 0);
        l->src = int_field(r, f[2], 0, 1LL << 40);
        l->dst = int_field(r, f[3], 0, 1LL << 40);
        l->scale = real_field(r, f[4]);
        l->offset = real_field(r, f[5]);
    } else if (strcmp(w, "value") == 0) {
        value(r, c, f, n, &c->values[counters[2]++]);
    } else if (strcmp(w, "init") == 0 && n >= 3) {
        cx_group *g = &c->init[counters[3]++];
        g->loop = (int)int_field(r, f[1], 0, 1);
        g->n = n - 2;
        g->units = unit_list(r, c, f + 2, n - 2);
    } else if (strcmp(w, "visit") == 0 && n >= 3) {
        visit(r, c, f, n, &c->plan.visits[counters[4]++], plan_units, n_plan_units);
    } else if (strcmp(w, "final") == 0 && n >= 2) {
        c->plan.final_sets = unit_list(r, c, f + 1, n - 1);
        c->plan.n_final = n - 1;
    } else if (strcmp(w, "order") == 0 && n >= 2) {
        c->order = unit_list(r, c, f + 1, n - 1);
        if (n - 1 != c->n_units) fail(r, "order must list every unit once");
    } else if (strcmp(w, "expose") == 0) {
        exposed(r, c, f, n, &c->exposed[counters[5]++]);
    } else if (strcmp(w, "end") != 0 && strcmp(w, "fmu-container") != 0) {
        fail(r, "unknown record '%s' or wrong number of fields (%d)", w, n);
    }
}

/* pass 2: the records */
static void fill(reader *r, cx_container *c, char *text) {
    char *line, *next, *f[MAX_FIELDS];
    int n, counters[6] = {0, 0, 0, 0, 0, 0}, n_plan_units = 0, first = 1, ended = 0;
    int32_t *plan_units = NULL;
    r->line = 0;
    for (line = text; line && *line && !r->bad; line = next) {
        next = strchr(line, '\n');
        if (next) *next++ = 0;
        r->line++;
        n = split(line, f);
        if (n == 0) continue;
        if (first && (n != 2 || strcmp(f[0], "fmu-container") != 0 || strcmp(f[1], "1") != 0))
            fail(r, "not an FMU container configuration of format 1 (first line 'fmu-container 1')");
        first = 0;
        if (strcmp(f[0], "end") == 0) ended = 1;
        record(r, c, f, n, counters, &plan_units, &n_plan_units);
    }
    if (!r->bad && !ended) fail(r, "the configuration ends before its 'end' record");
    c->plan.units = plan_units;
}

cx_container *cx_read_config(const char *path, cx_host_log log, void *host_env, char *why, size_t why_size) {
    reader r = {why, why_size, 0, 0};
    cx_container *c = (cx_container *)calloc(1, sizeof(cx_container));
    char *text = read_all(path, &r);
    if (!c || !text) { free(text); free(c); return NULL; }
    c->log = log;
    c->host_env = host_env;
    c->screen = 1;
    count(&r, c, text);
    if (!r.bad) {
        allocate(c);
        fill(&r, c, text);
    }
    free(text);
    if (r.bad) { cx_free_config(c); return NULL; }
    return c;
}

void cx_free_config(cx_container *c) {
    int i, k;
    if (!c) return;
    for (i = 0; i < c->n_units; i++) {
        cx_unit *u = &c->units[i];
        for (k = 0; k < CORE_KINDS; k++) {
            int j;
            for (j = 0; u->outs[k] && j < u->n_outs[k]; j++) free(u->outs[k][j].name);
            for (j = 0; u->ins[k] && j < u->n_ins[k]; j++) free(u->ins[k][j].name);
            free(u->outs[k]);
            free(u->ins[k]);
        }
        free(u->name); free(u->id); free(u->token); free(u->folder);
    }
    for (i = 0; i < c->n_values; i++) free(c->values[i].s);
    for (i = 0; i < c->n_init; i++) free(c->init[i].units);
    for (i = 0; i < c->n_exposed; i++) { free(c->exposed[i].name); free(c->exposed[i].s); }
    free(c->units); free(c->links); free(c->values); free(c->init); free(c->exposed);
    free(c->plan.visits); free((void *)c->plan.units); free((void *)c->plan.final_sets); free(c->order);
    free(c->instance_name); free(c->resources);
    free(c);
}
