/* Test FMU (FMI 2.0): x' = lambda x by explicit Euler with n = ceil(h / tolerance) equal
 * substeps per communication step when fmi2SetupExperiment gives a tolerance (one substep
 * otherwise), so x(t_k) = x0 (1 + lambda h / n)^(n k) for every tolerance. */
#include <math.h>
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(x) = R(x0);
    R(tol_used) = m->tolerance_defined ? m->tolerance : -1.0;
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t;
    int n = 1;
    if (m->tolerance_defined) {
        if (!(m->tolerance > 0.0)) return fmi2Error;
        n = (int)ceil(h / m->tolerance - 1e-9);
        if (n < 1) n = 1;
    }
    for (int i = 0; i < n; i++) R(x) += (h / n) * R(lambda) * R(x);
    I(n_sub) = n;
    return fmi2OK;
}
