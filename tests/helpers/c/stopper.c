/* Test FMU: y = t (its own clock). With discard = 0 it reaches its end at t_end inside a
 * step and asks to terminate (fmi2Discard, fmi2Terminated true, last successful time
 * t_end); with discard = 1 it returns fmi2Discard from the step that would pass t_end
 * without asking to terminate (a step it could not take). A step longer than max_step
 * (when > 0) is discarded too: a smaller one would succeed. */
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(y) = m->s.time;
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    if (R(max_step) > 0.0 && h > R(max_step) * (1.0 + 1e-12)) return fmi2Discard;
    if (t + h > R(t_end) + 1e-12) {
        if (B(discard)) return fmi2Discard;
        R(y) = R(t_end);
        return CFMU_TERMINATE_AT(R(t_end));
    }
    R(y) = t + h;
    return fmi2OK;
}
