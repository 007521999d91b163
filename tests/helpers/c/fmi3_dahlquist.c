/* FMI 3.0 test FMU: Dahlquist's test equation x' = lambda x, integrated by explicit Euler
 * with n equal substeps per communication step h, n = ceil(h / tolerance) when the importer
 * gives a tolerance (one substep otherwise). So x(t_k) = x0 (1 + lambda h / n)^(n k),
 * exactly computable for every tolerance. Outputs of every exchanged type: x (Float64),
 * x32 (Float32), n_steps and n_sub (Int32), substeps (Int64), decayed (Boolean). */
#include <math.h>
#include "fmi3_model.h"

enum { TIME, X, LAMBDA, X0, X32, N_STEPS, N_SUB, TOL_USED, SUBSTEPS, DECAYED, NVARS };
const int model_nvars = NVARS;
const char model_types[] = "ddddfiidlB";
const double model_start[] = {0, 1, -1, 1, 1, 0, 0, -1, 0, 0};
const char model_token[] = "{0f3a1c52-7d64-4a83-9c1e-d5b0f3a10001}";

void model_outputs(Model *m) {
    double *v = m->s.v;
    v[TIME] = m->s.time;
    v[X32] = (float)v[X];
    v[DECAYED] = fabs(v[X]) < 0.5 * fabs(v[X0]);
}

fmi3Status model_init(Model *m) {
    m->s.v[X] = m->s.v[X0];
    m->s.v[TOL_USED] = m->tolerance_defined ? m->tolerance : -1.0;
    return fmi3OK;
}

fmi3Status model_step(Model *m, double t, double h, int *terminate, double *last_time) {
    (void)t; (void)terminate; (void)last_time;
    double *v = m->s.v;
    int n = 1;
    if (m->tolerance_defined) {
        if (!(m->tolerance > 0.0)) {
            model_log(m, fmi3Error, "tolerance must be > 0");
            return fmi3Error;
        }
        n = (int)ceil(h / m->tolerance - 1e-9);
        if (n < 1) n = 1;
    }
    double dt = h / n;
    for (int i = 0; i < n; i++) v[X] += dt * v[LAMBDA] * v[X];
    v[N_STEPS] += 1;
    v[N_SUB] = n;
    v[SUBSTEPS] += n;
    return fmi3OK;
}
