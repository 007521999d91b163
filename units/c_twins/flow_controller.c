/* Flow controller in C, the same law as units/flow_controller.py (paper Sec. III):
 *
 *   Q_in = f Q_ref + k_p (Q_ref - Q_out),   clipped at 0 unless allow_retraction
 *
 * k_p [1] gain, f [1] feedforward gain, flows in m^3/s. Algebraic with direct
 * feedthrough: Q_in follows the inputs as soon as they are set (cfmu_inputs_set), as the
 * Python adapter's set_real does. Mode 'flow' only: the Python unit's mode 'observer'
 * (Q_out estimated from a measured pressure) is refused at initialisation, not run as 'flow'.
 */
#include <math.h>
#include <string.h>

#include "cfmu.h"

static void update(ModelInstance *m) {
    double q_in = R(feedforward) * R(Q_ref) + R(gain) * (R(Q_ref) - R(Q_out));
    /* Python's max(q_in, 0.0): keeps q_in unless 0.0 > q_in (so NaN and -0.0 pass) */
    R(Q_in) = (B(allow_retraction) || !(0.0 > q_in)) ? q_in : 0.0;
    R(Q_out_hat) = R(Q_out);   /* mode 'flow': the fed-back flow is the input */
    R(P_2_hat) = 0.0;
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    const char *names[] = {"gain", "feedforward"};
    const double values[] = {R(gain), R(feedforward)};
    int k;
    if (strcmp(S(mode), "flow") != 0) {
        cfmu_log(m, fmi2Error, "logStatusError",
                 strcmp(S(mode), "observer") == 0
                     ? "flow controller C twin: mode 'flow' only (the observer of mode 'observer' is in the "
                       "Python unit; use fmus/flow_controller.fmu)"
                     : "flow controller parameter mode must be one of ('flow', 'observer'), got '%s'", S(mode));
        return fmi2Error;
    }
    if (strcmp(S(measured), "P_2") != 0 && strcmp(S(measured), "P_r") != 0) {
        cfmu_log(m, fmi2Error, "logStatusError",
                 "flow controller parameter measured must be one of ('P_2', 'P_r'), got '%s'", S(measured));
        return fmi2Error;
    }
    if (!(isfinite(R(observer_omega)) && R(observer_omega) > 0.0)) {
        cfmu_log(m, fmi2Error, "logStatusError",
                 "flow controller parameter observer_omega must be a finite number > 0 [1/s], got %g",
                 R(observer_omega));
        return fmi2Error;
    }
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

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t; (void)h;
    update(m);
    return fmi2OK;
}

fmi2Status cfmu_inputs_set(ModelInstance *m) {
    update(m);
    return fmi2OK;
}
