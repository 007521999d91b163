/* Test FMU: y = t (its own clock), an fmi2DoStep taking `seconds` of wall time (a unit
 * that computes for long) when it starts at or after `slow_from`. The wait is resumed after a signal, as a computation would be:
 * a signal to the host does not end the step early. The step that starts at `signal_at`
 * (never, when negative) first sends its own process SIGINT: a Ctrl-C arriving while a
 * unit computes. */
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
    double end = now() + (t >= R(slow_from) - 1e-12 ? R(seconds) : 0.0);
    if (R(signal_at) >= 0.0 && fabs(t - R(signal_at)) < 0.5 * h) raise(SIGINT);
    while (now() < end) {
        struct timespec pause = {0, 10000000L};  /* 10 ms, resumed after EINTR */
        while (nanosleep(&pause, &pause) != 0 && errno == EINTR) {}
    }
    R(y) = t + h;
    return fmi2OK;
}
