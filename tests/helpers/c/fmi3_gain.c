/* FMI 3.0 test FMU: direct feedthrough y = k u, per exchanged type: Float64 y = k u,
 * Float32 yf = k uf, Int8 in / Int32 out yi = 2 ui, Boolean yb = not ub. */
#include <math.h>

#include "fmi3_model.h"

enum { TIME, U, K, Y, UF, YF, UI, YI, UB, YB, NVARS };
const int model_nvars = NVARS;
const char model_types[] = "ddddffbiBB";
const double model_start[] = {0, 0, 2, 0, 0, 0, 0, 0, 0, 1};
const char model_token[] = "{0f3a1c52-7d64-4a83-9c1e-d5b0f3a10002}";

void model_outputs(Model *m) {
    double *v = m->s.v;
    v[TIME] = m->s.time;
    v[Y] = v[K] * v[U];
    v[YF] = (float)(v[K] * (float)v[UF]);
    v[YI] = 2 * v[UI];
    v[YB] = v[UB] == 0.0;
}

/* |k| above 1e6 is refused at fmi3ExitInitializationMode (a bad parameter) */
fmi3Status model_init(Model *m) {
    if (!(fabs(m->s.v[K]) <= 1e6)) {
        model_log(m, fmi3Error, "gain k must be within [-1e6, 1e6]");
        return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status model_step(Model *m, double t, double h, int *terminate, double *last_time) {
    (void)m; (void)t; (void)h; (void)terminate; (void)last_time;
    return fmi3OK;
}
