/* Benchmark FMU: two Reals in, two out, y_i = u_i after each step (the Reference FMU
 * Feedthrough's values without its direct feedthrough, so that every master makes the same
 * calls per step: set, doStep, get; no propagation sweep). */
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(y1) = R(u1);
    R(y2) = R(u2);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t;
    (void)h;
    R(y1) = R(u1);
    R(y2) = R(u2);
    return fmi2OK;
}
