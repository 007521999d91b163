/* The plain C loop of benchmarks/bench_master_ring.py: dlopen one FMI 2.0 co-simulation
 * binary, instantiate N units, connect unit i's y1, y2 to unit i+1's u1, u2 (a ring), and
 * make the Jacobi calls of a master per step: every unit fmi2SetReal (2 values) and
 * fmi2DoStep, then every unit fmi2GetReal (2 values); no check but the statuses.
 *
 *   plain_loop BINARY GUID RESOURCE_URI N STEPS H  ->  prints the stepping loop's seconds */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env; (void)name; (void)status; (void)category; (void)message;
}

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { fprintf(stderr, "no %s\n", #f); return 2; }

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: plain_loop BINARY GUID RESOURCE_URI N STEPS H\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    int n = atoi(argv[4]);
    long steps = atol(argv[5]);
    double h = atof(argv[6]);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component *c = calloc((size_t)n, sizeof *c);
    double *y = calloc((size_t)(2 * n), sizeof *y), *u = calloc((size_t)(2 * n), sizeof *u);
    const fmi2ValueReference in[2] = {0, 1}, out[2] = {2, 3};
    char name[32];
    int i, bad = 0;
    for (i = 0; i < n; i++) {
        snprintf(name, sizeof name, "n%d", i);
        c[i] = fmi2Instantiate(name, fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2False);
        if (!c[i]) { fprintf(stderr, "fmi2Instantiate failed\n"); return 2; }
        bad |= fmi2SetupExperiment(c[i], fmi2False, 0.0, 0.0, fmi2False, 0.0);
        bad |= fmi2EnterInitializationMode(c[i]);
        bad |= fmi2ExitInitializationMode(c[i]);
        bad |= fmi2GetReal(c[i], out, 2, y + 2 * i);
    }
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < steps && !bad; k++) {
        double t = (double)k * h;
        for (i = 0; i < n; i++) {
            int from = (i + n - 1) % n;
            u[2 * i] = y[2 * from];
            u[2 * i + 1] = y[2 * from + 1];
        }
        for (i = 0; i < n; i++) {
            bad |= fmi2SetReal(c[i], in, 2, u + 2 * i);
            bad |= fmi2DoStep(c[i], t, h, fmi2True);
        }
        for (i = 0; i < n; i++)
            bad |= fmi2GetReal(c[i], out, 2, y + 2 * i);
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    for (i = 0; i < n; i++) {
        fmi2Terminate(c[i]);
        fmi2FreeInstance(c[i]);
    }
    if (bad) { fprintf(stderr, "an FMI call failed\n"); return 3; }
    printf("%.9f\n", (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec));
    return 0;
}
