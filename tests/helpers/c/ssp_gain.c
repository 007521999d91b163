/* Test FMU for the SSP tests: y = k u (direct feedthrough, no state). */
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(y) = R(k) * R(u);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t; (void)h;
    R(y) = R(k) * R(u);
    return fmi2OK;
}
