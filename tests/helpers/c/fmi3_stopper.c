/* FMI 3.0 test FMU: y = t (its own clock); it asks to terminate at t_end. A step that ends
 * at t_end is completed (fmi3OK, terminateSimulation, lastSuccessfulTime = t_end); a step
 * that would pass t_end stops there (fmi3Discard, terminateSimulation, lastSuccessfulTime =
 * t_end). A step longer than max_step (when > 0) is discarded without asking to terminate:
 * a smaller one would succeed. A step longer than quit_step (when > 0) is completed asking to
 * terminate (a unit that gives up after a step it finds too long). */
#include <math.h>
#include "fmi3_model.h"

enum { TIME, Y, T_END, MAX_STEP, QUIT_STEP, NVARS };
const int model_nvars = NVARS;
const char model_types[] = "ddddd";
const double model_start[] = {0, 0, 1e300, 0, 0};
const char model_token[] = "{0f3a1c52-7d64-4a83-9c1e-d5b0f3a10003}";

void model_outputs(Model *m) { m->s.v[TIME] = m->s.time; }

fmi3Status model_init(Model *m) { m->s.v[Y] = m->s.time; return fmi3OK; }

fmi3Status model_step(Model *m, double t, double h, int *terminate, double *last_time) {
    double *v = m->s.v, end = v[T_END];
    if (v[MAX_STEP] > 0.0 && h > v[MAX_STEP] * (1.0 + 1e-12)) {
        *last_time = t;
        return fmi3Discard;
    }
    if (v[QUIT_STEP] > 0.0 && h > v[QUIT_STEP] * (1.0 + 1e-12)) {
        v[Y] = t + h;
        *terminate = 1;
        *last_time = t + h;
        return fmi3OK;
    }
    if (t + h >= end - 1e-12 * (1.0 + fabs(end))) {
        int exact = fabs(t + h - end) <= 1e-12 * (1.0 + fabs(end));
        v[Y] = end;
        *terminate = 1;
        *last_time = end;
        return exact ? fmi3OK : fmi3Discard;
    }
    v[Y] = t + h;
    return fmi3OK;
}
