/* Test FMU: y = t (its own clock); the step that starts at `at` sends its own process
 * SIGINT (a Ctrl-C arriving while a unit computes) and then computes `seconds` more of
 * wall time before it completes, as a unit would whose step the signal does not cut short. */
#define _POSIX_C_SOURCE 199309L
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <time.h>
#include "cfmu.h"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(y) = m->s.time;
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    if (fabs(t - R(at)) < 0.5 * h) {
        double end = now() + R(seconds);
        raise(SIGINT);
        while (now() < end) {
            struct timespec pause = {0, 1000000L};  /* 1 ms, resumed after EINTR */
            while (nanosleep(&pause, &pause) != 0 && errno == EINTR) {}
        }
    }
    R(y) = t + h;
    return fmi2OK;
}
