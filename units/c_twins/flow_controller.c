/* Flow controller in C, the same law as units/flow_controller.py (paper Sec. III):
 *
 *   Q_in = f Q_ref + k_p (Q_ref - Q_out),   clipped at 0 unless allow_retraction
 *
 * k_p [1] gain, f [1] feedforward gain, flows in m^3/s. Algebraic with direct
 * feedthrough: Q_in follows the inputs as soon as they are set (cfmu_inputs_set), as the
 * Python adapter's set_real does.
 */
#include <math.h>

#include "cfmu.h"

static void update(ModelInstance *m) {
    double q_in = R(feedforward) * R(Q_ref) + R(gain) * (R(Q_ref) - R(Q_out));
    /* Python's max(q_in, 0.0): keeps q_in unless 0.0 > q_in (so NaN and -0.0 pass) */
    R(Q_in) = (B(allow_retraction) || !(0.0 > q_in)) ? q_in : 0.0;
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    const char *names[] = {"gain", "feedforward"};
    const double values[] = {R(gain), R(feedforward)};
    int k;
    for (k = 0; k < 2; k++) {
        if (!(isfinite(values[k]) && values[k] >= 0.0)) {
            cfmu_log(m, fmi2Error, "logStatusError",
                     "flow controller parameter %s must be a finite number >= 0 [1], got %g", names[k], values[k]);
            return fmi2Error;
        }
    }
    update(m);
    return fmi2OK;
}

fmi2Status cfmu_do_step(ModelInstance *m, double t, double h) {
    (void)t; (void)h;
    update(m);
    return fmi2OK;
}

fmi2Status cfmu_inputs_set(ModelInstance *m) {
    update(m);
    return fmi2OK;
}
