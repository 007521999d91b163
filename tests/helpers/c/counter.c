/* Test FMU: count = steps done, odd = count % 2, echo = ni + 0.5 bi (inputs held over the step). */
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    I(count) = 0;
    B(odd) = fmi2False;
    R(echo) = I(ni) + (B(bi) ? 0.5 : 0.0);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t; (void)h;
    I(count) += 1;
    B(odd) = (I(count) % 2) ? fmi2True : fmi2False;
    R(echo) = I(ni) + (B(bi) ? 0.5 : 0.0);
    return fmi2OK;
}
