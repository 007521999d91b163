/* Coupling unit in C (paper Sec. II-C), the same physics as units/coupling.py:
 *
 *   tau_dis = 4 R^2 L P ((cos(theta) - 1)/theta + sin(theta)/2)
 *
 * R [m] channel radius, L [m] bent channel length, P [Pa] channel gauge pressure,
 * theta [rad] joint angle; the torque opposes the bend. The bracket is evaluated exactly
 * as units.coupling.bend_bracket does (bend_bracket.h: same series threshold, coefficients
 * and order of operations) so the two FMUs agree to rounding.
 *
 * Model exchange (same binary): no states, the torques from the inputs whenever read
 * (direct feedthrough from theta and p, declared for both interfaces).
 */
#include <math.h>

#include "cfmu.h"
#include "coupling_params.h"  /* COUPLING_SERIES_THRESHOLD, from units/coupling.py */
#include "bend_bracket.h"

static double disturbance_torque(double theta, double pressure, double radius, double length) {
    return 4.0 * radius * radius * length * pressure * bend_bracket(theta);
}

static void update(ModelInstance *m) {
    R(tau_dis8) = disturbance_torque(R(theta8), R(p8), R(R8), R(L8));
    R(tau_dis9) = disturbance_torque(R(theta9), R(p9), R(R9), R(L9));
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    const char *names[] = {"R8", "L8", "R9", "L9"};
    const double values[] = {R(R8), R(L8), R(R9), R(L9)};
    int k;
    for (k = 0; k < 4; k++) {
        if (!(values[k] > 0.0) || !isfinite(values[k])) {
            cfmu_log(m, fmi2Error, "logStatusError", "parameter %s = %g m must be finite and > 0", names[k], values[k]);
            return fmi2Error;
        }
    }
    update(m);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t; (void)h;
    update(m);  /* algebraic: the torque at the end of the step from the inputs held over it */
    return fmi2OK;
}

#ifdef CFMU_MODEL_EXCHANGE
fmi2Status cfmu_me_start(ModelInstance *m) { (void)m; return fmi2OK; }
fmi2Status cfmu_me_evaluate(ModelInstance *m) { update(m); return fmi2OK; }
void cfmu_me_event_indicators(ModelInstance *m, fmi2Real z[]) { (void)m; (void)z; }
fmi2Status cfmu_me_event(ModelInstance *m, double *next_event_time) { (void)m; *next_event_time = -1.0; return fmi2OK; }
void cfmu_me_nominals(ModelInstance *m, fmi2Real nominal[]) { (void)m; (void)nominal; }
#endif
