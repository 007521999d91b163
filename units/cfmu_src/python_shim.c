/* python_shim.c: makes a pythonfmu FMU load in a host process that is not Python.
 *
 * pythonfmu's Linux binary (libpythonfmu-export.so) has undefined references to the
 * Python C API but no DT_NEEDED on libpython: it only loads where libpython is already
 * in the process (a Python host). This shim becomes the FMU's binaries/linux64/<id>.so
 * and, on the first fmi2 call:
 *   1. if the host process already has the Python C API (a Python host), uses it;
 *      otherwise dlopens libpython with RTLD_GLOBAL from $ENDO_AM_LIBPYTHON, default
 *      ENDO_AM_DEFAULT_LIBPYTHON (the build machine's, set by units/native.py);
 *   2. if no interpreter is running, starts one as if $ENDO_AM_PYTHON (default
 *      ENDO_AM_DEFAULT_PYTHON, the build's sys.executable) had been started, so a venv's
 *      site-packages (numpy, scipy) are on sys.path; PYTHONHOME/PYTHONPATH still apply.
 *      If that path is not an executable file the shim refuses to start (Python would
 *      silently run from its compiled-in prefix instead);
 *      The GIL is then released so pythonfmu can take it from any thread;
 *   3. dlopens the real pythonfmu library <id>.pythonfmu.so beside this file and
 *      forwards every fmi2 function to it.
 * The interpreter is never finalised (pythonfmu does not either when it did not start it).
 */
#define _GNU_SOURCE
#include <Python.h>
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fmi2Functions.h"

#ifndef ENDO_AM_DEFAULT_LIBPYTHON
#error "ENDO_AM_DEFAULT_LIBPYTHON must be defined (units/native.py does)"
#endif
#ifndef ENDO_AM_DEFAULT_PYTHON
#error "ENDO_AM_DEFAULT_PYTHON must be defined (units/native.py does)"
#endif

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static char load_error[2048];   /* empty when loading succeeded */
static void *real_library;

#define FMI2_FUNCTIONS(X)                                                                     \
    X(fmi2GetTypesPlatform) X(fmi2GetVersion) X(fmi2SetDebugLogging) X(fmi2Instantiate)       \
    X(fmi2FreeInstance) X(fmi2SetupExperiment) X(fmi2EnterInitializationMode)                \
    X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) X(fmi2GetReal)                \
    X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) X(fmi2SetInteger)     \
    X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate)                  \
    X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate)               \
    X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative)                                \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep)              \
    X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus)           \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

#define DECLARE_POINTER(name) static name##TYPE *real_##name;
FMI2_FUNCTIONS(DECLARE_POINTER)

static const char *env_or(const char *name, const char *fallback) {
    const char *value = getenv(name);
    return value && *value ? value : fallback;
}

/* start the interpreter as $ENDO_AM_PYTHON would be started (venv detection via pyvenv.cfg) */
static int start_python(void *libpython) {
    void (*init_config)(PyConfig *) = (void (*)(PyConfig *))dlsym(libpython, "PyConfig_InitPythonConfig");
    PyStatus (*set_string)(PyConfig *, wchar_t **, const wchar_t *) =
        (PyStatus (*)(PyConfig *, wchar_t **, const wchar_t *))dlsym(libpython, "PyConfig_SetString");
    PyStatus (*init_from_config)(const PyConfig *) = (PyStatus (*)(const PyConfig *))dlsym(libpython, "Py_InitializeFromConfig");
    void (*clear_config)(PyConfig *) = (void (*)(PyConfig *))dlsym(libpython, "PyConfig_Clear");
    int (*is_exception)(PyStatus) = (int (*)(PyStatus))dlsym(libpython, "PyStatus_Exception");
    PyThreadState *(*save_thread)(void) = (PyThreadState * (*)(void)) dlsym(libpython, "PyEval_SaveThread");
    const char *python = env_or("ENDO_AM_PYTHON", ENDO_AM_DEFAULT_PYTHON);
    wchar_t wide[1024];
    PyConfig config;
    PyStatus status;
    struct stat info;

    /* Python itself would quietly fall back to its compiled-in prefix: refuse instead */
    if (stat(python, &info) != 0 || !S_ISREG(info.st_mode) || access(python, X_OK) != 0) {
        snprintf(load_error, sizeof load_error, "the Python executable %s (%s) is not an executable file: "
                 "refusing to run another interpreter in its place (set ENDO_AM_PYTHON)", python,
                 getenv("ENDO_AM_PYTHON") && *getenv("ENDO_AM_PYTHON") ? "from ENDO_AM_PYTHON" : "the build's default");
        return 0;
    }
    if (!init_config || !set_string || !init_from_config || !clear_config || !is_exception || !save_thread) {
        snprintf(load_error, sizeof load_error, "libpython lacks the PyConfig API (Python >= 3.8 needed)");
        return 0;
    }
    if (mbstowcs(wide, python, sizeof wide / sizeof wide[0]) == (size_t)-1) {
        snprintf(load_error, sizeof load_error, "ENDO_AM_PYTHON=%s is not a valid path", python);
        return 0;
    }
    wide[sizeof wide / sizeof wide[0] - 1] = L'\0';
    init_config(&config);
    config.install_signal_handlers = 0;  /* the host owns SIGINT */
    status = set_string(&config, &config.program_name, wide);
    if (!is_exception(status)) status = init_from_config(&config);
    clear_config(&config);
    if (is_exception(status)) {
        snprintf(load_error, sizeof load_error, "Python failed to start as %s: %s", python,
                 status.err_msg ? status.err_msg : "unknown error");
        return 0;
    }
    save_thread();  /* release the GIL: pythonfmu takes it with PyGILState_Ensure */
    return 1;
}

/* pythonfmu 0.7.0 releases its global PyState twice at exit (a static shared_ptr
 * destructor, then the library's fini function finalizePythonInterpreter on the freed
 * control block), which corrupts the heap of a non-Python host. Registered after the
 * library is loaded, this runs before both (exit handlers run in reverse order) and
 * empties the shared_ptr, so both later releases are no-ops. */
static void release_pythonfmu_state(void) {
    void (*release)(void) = (void (*)(void))dlsym(real_library, "finalizePythonInterpreter");
    if (release) release();
}

static void load(void) {
    Dl_info self;
    char path[4096];
    const char *libpython_path = env_or("ENDO_AM_LIBPYTHON", ENDO_AM_DEFAULT_LIBPYTHON);
    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    void *libpython = RTLD_DEFAULT;
    size_t len;

    if (!is_initialized) {  /* not a Python host: bring libpython in, global for pythonfmu */
        libpython = dlopen(libpython_path, RTLD_NOW | RTLD_GLOBAL);
        if (!libpython) {
            snprintf(load_error, sizeof load_error,
                     "cannot load the Python library (set ENDO_AM_LIBPYTHON): %s", dlerror());
            return;
        }
        is_initialized = (int (*)(void))dlsym(libpython, "Py_IsInitialized");
    }
    if (libpython != RTLD_DEFAULT) {  /* we start it: the shim was compiled against this Python's headers */
        const char *(*get_version)(void) = (const char *(*)(void))dlsym(libpython, "Py_GetVersion");
        char expected[16];
        snprintf(expected, sizeof expected, "%d.%d.", PY_MAJOR_VERSION, PY_MINOR_VERSION);
        if (!is_initialized || !get_version || strncmp(get_version(), expected, strlen(expected)) != 0) {
            snprintf(load_error, sizeof load_error, "the Python library %s is not Python %d.%d, which this FMU "
                     "was built with (set ENDO_AM_LIBPYTHON)", libpython_path, PY_MAJOR_VERSION, PY_MINOR_VERSION);
            return;
        }
    }
    if (!is_initialized()) {
        if (!start_python(libpython)) return;
    }

    if (!dladdr((void *)&load, &self) || !self.dli_fname) {
        snprintf(load_error, sizeof load_error, "cannot locate the FMU binary: %s", dlerror());
        return;
    }
    len = strlen(self.dli_fname);
    if (len < 3 || len + 16 > sizeof path || strcmp(self.dli_fname + len - 3, ".so") != 0) {
        snprintf(load_error, sizeof load_error, "unexpected FMU binary name %s", self.dli_fname);
        return;
    }
    memcpy(path, self.dli_fname, len - 3);
    strcpy(path + len - 3, ".pythonfmu.so");
    real_library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!real_library) {
        snprintf(load_error, sizeof load_error, "cannot load the pythonfmu library: %s", dlerror());
        return;
    }
#define RESOLVE(name) real_##name = (name##TYPE *)dlsym(real_library, #name);
    FMI2_FUNCTIONS(RESOLVE)
    atexit(release_pythonfmu_state);
}

static void load_and_report(void) {
    load();
    if (load_error[0]) fprintf(stderr, "endo-am FMU: %s\n", load_error);
}

static int loaded(void) {
    pthread_once(&load_once, load_and_report);
    return load_error[0] == '\0';
}

/* ---- forwarders ------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!loaded() || !real_fmi2Instantiate) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              load_error[0] ? load_error : "fmi2Instantiate missing in the pythonfmu library");
        return NULL;
    }
    return real_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
}

void fmi2FreeInstance(fmi2Component c) {
    if (loaded() && real_fmi2FreeInstance) real_fmi2FreeInstance(c);
}

#define FORWARD(name, params, args)                                                          \
    fmi2Status name params {                                                                 \
        if (!loaded() || !real_##name) return fmi2Error;                                     \
        return real_##name args;                                                             \
    }

FORWARD(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]), (c, on, n, cat))
FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1),
        (c, td, tol, t0, sd, t1))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2Terminate, (fmi2Component c), (c))
FORWARD(fmi2Reset, (fmi2Component c), (c))
FORWARD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (c, vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (c, vr, n, v))
FORWARD(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (c, vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]), (c, vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]), (c, vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]), (c, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size), (c, s, b, size))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s), (c, b, size, s))
FORWARD(fmi2GetDirectionalDerivative,
        (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference k[], size_t nk,
         const fmi2Real dk[], fmi2Real du[]), (c, u, nu, k, nk, dk, du))
FORWARD(fmi2SetRealInputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]),
        (c, vr, n, o, v))
FORWARD(fmi2GetRealOutputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]),
        (c, vr, n, o, v))
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior), (c, t, h, no_prior))
FORWARD(fmi2CancelStep, (fmi2Component c), (c))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *v), (c, s, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *v), (c, s, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *v), (c, s, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v), (c, s, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *v), (c, s, v))
