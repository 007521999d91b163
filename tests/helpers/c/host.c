/* A minimal FMI 2.0 co-simulation host in C: proves an FMU runs outside Python.
 *
 *   host BINARY GUID RESOURCE_URI STEP NSTEPS [VR=VALUE ...] -- VR [VR ...]
 *
 * dlopens (LoadLibrary on Windows) the FMU binary (already extracted), resolves the fmi2 functions with dlsym,
 * instantiates with the resources URI, sets the Real values VR=VALUE (before
 * initialisation), runs setup/enter/exit initialisation, takes NSTEPS steps of STEP
 * seconds and prints "VR VALUE" (%.17g) for each requested output, then "status ok".
 * Any failure prints the failing call and exits non-zero.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
/* the same host for win64 binaries (built with x86_64-w64-mingw32-gcc, run under Wine) */
#include <windows.h>
#define RTLD_NOW 0
#define RTLD_LOCAL 0
#define dlopen(path, flags) ((void *)LoadLibraryA(path))
#define dlsym(lib, name) ((void *)GetProcAddress((HMODULE)(lib), (name)))
static const char *dlerror(void) {
    static char text[32];
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}
#else
#include <dlfcn.h>
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s] %s status=%d: %s\n", category ? category : "", name ? name : "", (int)status,
            message ? message : "");
}

static void *resolve(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "missing %s: %s\n", name, dlerror()); exit(3); }
    return f;
}

#define CHECK(call)                                                                     \
    do {                                                                                \
        fmi2Status s_ = (call);                                                         \
        if (s_ > fmi2Warning) { fprintf(stderr, "%s failed: status %d\n", #call, (int)s_); return 4; } \
    } while (0)

int main(int argc, char **argv) {
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    void *lib;
    fmi2Component c;
    double h, t = 0.0;
    long steps, k;
    int a, sep = -1;

    if (argc < 7) {
        fprintf(stderr, "usage: %s BINARY GUID RESOURCE_URI STEP NSTEPS [VR=VALUE ...] -- VR [VR ...]\n", argv[0]);
        return 2;
    }
    for (a = 6; a < argc; a++) if (strcmp(argv[a], "--") == 0) { sep = a; break; }
    if (sep < 0 || sep == argc - 1) { fprintf(stderr, "no output value references after --\n"); return 2; }
    h = atof(argv[4]);
    steps = atol(argv[5]);

    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 3; }
    {
        fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)resolve(lib, "fmi2Instantiate");
        fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)resolve(lib, "fmi2FreeInstance");
        fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)resolve(lib, "fmi2SetupExperiment");
        fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)resolve(lib, "fmi2EnterInitializationMode");
        fmi2ExitInitializationModeTYPE *exit_init = (fmi2ExitInitializationModeTYPE *)resolve(lib, "fmi2ExitInitializationMode");
        fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)resolve(lib, "fmi2SetReal");
        fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)resolve(lib, "fmi2GetReal");
        fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)resolve(lib, "fmi2DoStep");
        fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)resolve(lib, "fmi2Terminate");

        c = instantiate("host", fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False, fmi2False);
        if (!c) { fprintf(stderr, "fmi2Instantiate returned NULL\n"); return 4; }
        for (a = 6; a < sep; a++) {
            fmi2ValueReference vr;
            fmi2Real value;
            char *eq = strchr(argv[a], '=');
            if (!eq) { fprintf(stderr, "bad VR=VALUE: %s\n", argv[a]); return 2; }
            vr = (fmi2ValueReference)strtoul(argv[a], NULL, 10);
            value = strtod(eq + 1, NULL);
            CHECK(set_real(c, &vr, 1, &value));
        }
        CHECK(setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(enter(c));
        CHECK(exit_init(c));
        for (k = 0; k < steps; k++, t += h) CHECK(do_step(c, t, h, fmi2True));
        for (a = sep + 1; a < argc; a++) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[a], NULL, 10);
            fmi2Real value;
            CHECK(get_real(c, &vr, 1, &value));
            printf("%u %.17g\n", (unsigned)vr, value);
        }
        CHECK(terminate(c));
        free_instance(c);
    }
    printf("status ok\n");
    fflush(stdout);
    return 0;
}
