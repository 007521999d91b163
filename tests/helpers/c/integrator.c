/* Test FMU: x' = k u, integrated exactly over a step for u held: x(t+h) = x(t) + k h u. */
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(x) = R(x0);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t;
    R(x) += R(k) * h * R(u);
    return fmi2OK;
}
