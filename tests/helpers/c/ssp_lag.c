/* Test FMU for the SSP tests: first-order lag T x' = u - x, exact for u held over a step:
   x(t + h) = u + (x(t) - u) exp(-h / T). */
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(x) = R(x0);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t;
    R(x) = R(u) + (R(x) - R(u)) * exp(-h / R(T));
    return fmi2OK;
}
