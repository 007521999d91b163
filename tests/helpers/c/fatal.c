/* Test FMU: y = -u after each step (input held); the first step that would pass t_fatal
 * returns fmi2Fatal (FMI 2.0 sec. 2.1.3: then no further call to any instance of the FMU
 * is allowed). Built with call_log.c, which records every call the master makes. */
#include "cfmu.h"

fmi2Status cfmu_initialize(ModelInstance *m) {
    R(y) = -R(u);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    if (t + h > R(t_fatal) + 1e-12) return fmi2Fatal;
    R(y) = -R(u);
    return fmi2OK;
}
