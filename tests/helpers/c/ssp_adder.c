/* Test FMU for the SSP tests: y = u[1] + u[2] (Modelica array-element names, direct feedthrough). */
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(y) = R(u_1_) + R(u_2_);
    return fmi2OK;
}

fmi2Status cfmu_do_step(ModelInstance *m, double t, double h) {
    (void)t; (void)h;
    R(y) = R(u_1_) + R(u_2_);
    return fmi2OK;
}
