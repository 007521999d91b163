/* The embedded FMUs of the container: loading their binaries from resources/<folder>/
 * (dlopen / LoadLibrary), their FMI 2.0 or 3.0 life-cycle calls, single values, the
 * exchange of one unit during initialisation (the same transfer tables the core steps
 * with), the logger that hands their messages to the host naming the unit, and the
 * core's system built from the configuration. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"
#include "container.h"

#ifdef _WIN32
#include <windows.h>
#define CX_EXT ".dll"
static void *lib_open(const char *path) { return (void *)LoadLibraryA(path); }
static void *lib_symbol(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static void lib_close(void *lib) { FreeLibrary((HMODULE)lib); }
static const char *PLATFORM[4] = {"", "", "win64", "x86_64-windows"};
#else
#include <dlfcn.h>
#define CX_EXT ".so"
static void *lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_symbol(void *lib, const char *name) { return dlsym(lib, name); }
static void lib_close(void *lib) { dlclose(lib); }
static const char *PLATFORM[4] = {"", "", "linux64", "x86_64-linux"};
#endif

#define MESSAGE_MAX 2048

void cx_log(cx_container *c, int status, const char *fmt, ...) {
    char text[MESSAGE_MAX];
    va_list ap;
    if (!c || !c->log) return;
    if (status == CX_OK && !c->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    c->log(c, status, status >= CX_ERROR ? "logStatusError" : status == CX_WARNING ? "logStatusWarning" : "logAll",
           text);
}

static void forward(cx_unit *u, int status, const char *category, const char *message) {
    cx_container *c = u->owner;
    char text[MESSAGE_MAX];
    if (!c || !c->log) return;
    snprintf(text, sizeof text, "unit '%s': %s", u->name, message ? message : "");
    c->log(c, status, category ? category : "", text);
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...) {
    char text[MESSAGE_MAX];
    va_list ap;
    (void)name;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "", ap);
    va_end(ap);
    forward((cx_unit *)env, (int)status, category, text);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    forward((cx_unit *)env, (int)status, category, message);
}

static core_fn need(cx_container *c, cx_unit *u, const char *name, int *missing) {
    core_fn f = (core_fn)lib_symbol(u->lib, name);
    if (!f) {
        cx_log(c, CX_ERROR, "unit '%s': its binary %s%s has no function %s", u->name, u->id, CX_EXT, name);
        *missing = 1;
    }
    return f;
}

static const char *const NAMES2[] = {"fmi2Instantiate", "fmi2FreeInstance", "fmi2SetupExperiment",
                                     "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
                                     "fmi2DoStep"};
static const char *const NAMES3[] = {"fmi3InstantiateCoSimulation", "fmi3FreeInstance", NULL,
                                     "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3Terminate",
                                     "fmi3DoStep"};
static const char *const GET2[] = {"fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString"};
static const char *const SET2[] = {"fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString"};
static const char *const GET3[] = {"fmi3GetFloat64", "fmi3GetInt32", "fmi3GetBoolean", "fmi3GetString"};
static const char *const SET3[] = {"fmi3SetFloat64", "fmi3SetInt32", "fmi3SetBoolean", "fmi3SetString"};

/* a file URI of a path (FMI 2.0 fmuResourceLocation): unreserved bytes and '/', ':' kept */
static void file_uri(const char *path, char *out, size_t size) {
    size_t n = 0;
    const char *p;
    n += (size_t)snprintf(out, size, "file://%s", path[0] == '/' ? "" : "/");
    for (p = path; *p && n + 4 < size; p++) {
        unsigned char ch = (unsigned char)*p;
        if (ch == '\\') ch = '/';
        if ((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || strchr("/:-._~", ch))
            out[n++] = (char)ch;
        else
            n += (size_t)snprintf(out + n, size - n, "%%%02X", ch);
    }
    out[n] = 0;
}

int cx_load_unit(cx_container *c, cx_unit *u) {
    char path[4096], where[4096];
    const char *const *names = u->fmi == 3 ? NAMES3 : NAMES2;
    core_fn *slots[7];
    int i, missing = 0;
    snprintf(path, sizeof path, "%s%s/binaries/%s/%s%s", c->resources, u->folder, PLATFORM[u->fmi], u->id, CX_EXT);
    u->lib = lib_open(path);
    if (!u->lib) {
#ifdef _WIN32
        cx_log(c, CX_ERROR, "unit '%s': cannot load %s (Windows error %lu)", u->name, path,
               (unsigned long)GetLastError());
#else
        cx_log(c, CX_ERROR, "unit '%s': cannot load %s: %s", u->name, path, dlerror());
#endif
        return CX_ERROR;
    }
    slots[0] = &u->instantiate; slots[1] = &u->free_instance; slots[2] = &u->setup; slots[3] = &u->enter;
    slots[4] = &u->exit_init; slots[5] = &u->terminate; slots[6] = &u->do_step;
    for (i = 0; i < 7; i++) *slots[i] = names[i] ? need(c, u, names[i], &missing) : NULL;
    for (i = 0; i < CX_NKINDS; i++) {
        u->get[i] = need(c, u, u->fmi == 3 ? GET3[i] : GET2[i], &missing);
        u->set[i] = need(c, u, u->fmi == 3 ? SET3[i] : SET2[i], &missing);
    }
    snprintf(where, sizeof where, "%s%s/resources", c->resources, u->folder);
    if (u->fmi == 2) {
        char uri[8192];
        file_uri(where, uri, sizeof uri);
        u->resource_location = cx_strdup(uri);
    } else {
        strncat(where, "/", sizeof where - strlen(where) - 1);
        u->resource_location = cx_strdup(where);
    }
    return missing ? CX_ERROR : CX_OK;
}

static int check(cx_container *c, cx_unit *u, const char *function, int status) {
    if (status <= CX_WARNING) return CX_OK;
    if (status == CX_FATAL) u->fatal = 1;
    u->failed = 1;
    cx_log(c, CX_ERROR, "unit '%s': %s returned status %d", u->name, function, status);
    return CX_ERROR;
}

int cx_unit_instantiate(cx_container *c, cx_unit *u) {
    if (u->fmi == 2) {
        fmi2CallbackFunctions *cb = (fmi2CallbackFunctions *)calloc(1, sizeof *cb);
        cb->logger = logger2;
        cb->allocateMemory = calloc;
        cb->freeMemory = free;
        cb->componentEnvironment = u;
        u->callbacks = cb;
        u->inst = ((fmi2InstantiateTYPE *)u->instantiate)(u->name, fmi2CoSimulation, u->token, u->resource_location,
                                                            cb, fmi2False, c->logging_on ? fmi2True : fmi2False);
    } else {
        u->inst = ((fmi3InstantiateCoSimulationTYPE *)u->instantiate)(
            u->name, u->token, u->resource_location, fmi3False, c->logging_on ? fmi3True : fmi3False, fmi3False,
            fmi3False, NULL, 0, u, logger3, NULL);
    }
    if (!u->inst) {
        u->failed = 1;
        cx_log(c, CX_ERROR, "unit '%s': %s returned NULL", u->name,
               u->fmi == 3 ? "fmi3InstantiateCoSimulation" : "fmi2Instantiate");
        return CX_ERROR;
    }
    return CX_OK;
}

int cx_unit_setup(cx_container *c, cx_unit *u, double start, double stop) {
    if (u->fmi == 3) return CX_OK;   /* FMI 3.0: start, stop and tolerance go to fmi3EnterInitializationMode */
    return check(c, u, "fmi2SetupExperiment",
                 ((fmi2SetupExperimentTYPE *)u->setup)(u->inst, u->has_tolerance, u->tolerance, start, fmi2True, stop));
}

int cx_unit_enter(cx_container *c, cx_unit *u, double start, double stop) {
    int st = u->fmi == 3
        ? ((fmi3EnterInitializationModeTYPE *)u->enter)(u->inst, u->has_tolerance, u->tolerance, start, fmi3True, stop)
        : ((fmi2EnterInitializationModeTYPE *)u->enter)(u->inst);
    u->entered = 1;
    return check(c, u, u->fmi == 3 ? "fmi3EnterInitializationMode" : "fmi2EnterInitializationMode", st);
}

int cx_unit_exit(cx_container *c, cx_unit *u) {
    int st = u->fmi == 3 ? ((fmi3ExitInitializationModeTYPE *)u->exit_init)(u->inst)
                         : ((fmi2ExitInitializationModeTYPE *)u->exit_init)(u->inst);
    u->initialized = 1;
    return check(c, u, u->fmi == 3 ? "fmi3ExitInitializationMode" : "fmi2ExitInitializationMode", st);
}

void cx_unit_terminate(cx_container *c, cx_unit *u) {
    int st;
    if (!u->inst || !u->entered || u->failed) return;
    st = u->fmi == 3 ? ((fmi3TerminateTYPE *)u->terminate)(u->inst) : ((fmi2TerminateTYPE *)u->terminate)(u->inst);
    check(c, u, u->fmi == 3 ? "fmi3Terminate" : "fmi2Terminate", st);
}

void cx_unit_free(cx_container *c, cx_unit *u) {
    (void)c;
    if (u->inst && !u->fatal) {
        if (u->fmi == 3) ((fmi3FreeInstanceTYPE *)u->free_instance)(u->inst);
        else ((fmi2FreeInstanceTYPE *)u->free_instance)(u->inst);
    }
    u->inst = NULL;
    if (u->lib && !u->fatal) lib_close(u->lib);
    u->lib = NULL;
    free(u->callbacks);
    u->callbacks = NULL;
    free(u->resource_location);
    u->resource_location = NULL;
}

static const char *const KIND_NAME[] = {"Real", "Integer", "Boolean", "String"};

int cx_unit_set(cx_container *c, cx_unit *u, int kind, uint32_t vr, double r, int32_t i, const char *s) {
    int st;
    if (u->fmi == 2) {
        fmi2Boolean b = i != 0;
        const void *value = kind == CX_REAL ? (const void *)&r : kind == CX_STRING ? (const void *)&s
                          : kind == CX_BOOL ? (const void *)&b : (const void *)&i;
        st = ((core_fmi2_get_set)u->set[kind])(u->inst, &vr, 1, (void *)value);
    } else {
        bool b = i != 0;
        const void *value = kind == CX_REAL ? (const void *)&r : kind == CX_STRING ? (const void *)&s
                          : kind == CX_BOOL ? (const void *)&b : (const void *)&i;
        st = ((core_fmi3_get_set)u->set[kind])(u->inst, &vr, 1, (void *)value, 1);
    }
    if (st > CX_WARNING) {
        cx_log(c, CX_ERROR, "unit '%s': setting %s value reference %u returned status %d", u->name, KIND_NAME[kind],
               (unsigned)vr, st);
        return CX_ERROR;
    }
    return CX_OK;
}

int cx_unit_get(cx_container *c, cx_unit *u, int kind, uint32_t vr, double *r, int32_t *i, const char **s) {
    int st;
    if (u->fmi == 2) {
        fmi2Boolean b = 0;
        void *value = kind == CX_REAL ? (void *)r : kind == CX_STRING ? (void *)s : kind == CX_BOOL ? (void *)&b
                    : (void *)i;
        st = ((core_fmi2_get_set)u->get[kind])(u->inst, &vr, 1, value);
        if (kind == CX_BOOL) *i = b != 0;
    } else {
        bool b = false;
        void *value = kind == CX_REAL ? (void *)r : kind == CX_STRING ? (void *)s : kind == CX_BOOL ? (void *)&b
                    : (void *)i;
        st = ((core_fmi3_get_set)u->get[kind])(u->inst, &vr, 1, value, 1);
        if (kind == CX_BOOL) *i = b ? 1 : 0;
    }
    if (st > CX_WARNING) {
        cx_log(c, CX_ERROR, "unit '%s': getting %s value reference %u returned status %d", u->name, KIND_NAME[kind],
               (unsigned)vr, st);
        return CX_ERROR;
    }
    return CX_OK;
}
