/* Test FMU for the SSP tests, with Modelica array-element names:
   y[1] = u[1] + u[2], y[2] = u[1] - u[2] (direct feedthrough). */
#include "cfmu.h"

static void outputs(ModelInstance *m) {
    R(y_1_) = R(u_1_) + R(u_2_);
    R(y_2_) = R(u_1_) - R(u_2_);
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    outputs(m);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t; (void)h;
    outputs(m);
    return fmi2OK;
}
