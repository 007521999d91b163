/* Microextrusion instrument in C, the same physics as units/extruder.py (paper Sec. II-B,
 * Table III), resistance model "linear" (the paper's):
 *
 *   Q_in -> [C_r: P_r] -R_11-> [C_1: P_1] -R_12-> (P_2) -R_2-> outlet
 *
 *   dP_r/dt = beta / (V_0r - V_in) (Q_in - Q'),  dP_1/dt = beta / V_1 (Q' - Q_out),
 *   dV_in/dt = Q_in,  V_1 = pi R_1^2 (L_11 + L_12),
 *   Q' = (P_r - P_1) / R_11,  Q_out = P_1 / (R_12 + R_2),  P_2 = Q_out R_2
 *
 * R_11 = R_12, R_2 [Pa s/m^3] are the tangent resistances of the Herschel-Bulkley pipe
 * flow, Eq. (1), at the steady nominal flow Q_nominal: the pressure drop of each pipe for
 * Q_nominal by Brent's method (bracket as units.extruder.hb_pressure_drop, converged to
 * the same 1e-12 Pa + 4 eps relative), then the inverse of dQ/d(dP) there. Each step is
 * the exact matrix-exponential (Putzer) solution of the 2x2 linear system for the held
 * Q_in, in substeps with the reservoir volume frozen at the mid-substep value, exactly as
 * Extruder._step_linear (same operations in the same order).
 *
 * The resistance model "nonlinear" of the Python unit integrates with scipy's adaptive
 * Radau method, which this twin does not reproduce: it refuses that model at
 * initialisation with an error (use the Python FMU for it).
 *
 * Units: SI (Pa, m, m^3, m^3/s, s).
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "cfmu.h"
#include "extruder_params.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct { double radius, length; } Pipe;
typedef struct { double tau0, m, n; } Rheology;

/* wall shear stress R dP / (2 L) [Pa] */
static double wall_shear_stress(double dp, Pipe p) { return p.radius * dp / (2.0 * p.length); }

/* Herschel-Bulkley flow Q [m^3/s] for the pressure drop dp [Pa], Eq. (1); odd in dp */
static double hb_flow_rate(double dp, Pipe p, Rheology f) {
    double tau_w = wall_shear_stress(fabs(dp), p), phi, one, bracket, q;
    if (tau_w <= f.tau0) return 0.0;
    phi = f.tau0 / tau_w;
    one = 1.0 - phi;
    bracket = one * one / (3.0 * f.n + 1.0) + 2.0 * phi * one / (2.0 * f.n + 1.0) + phi * phi / (f.n + 1.0);
    q = M_PI * pow(p.radius, 3.0) * f.n * pow(tau_w / f.m, 1.0 / f.n) * pow(one, (f.n + 1.0) / f.n) * bracket;
    return copysign(q, dp);
}

/* dQ/d(dP) [m^3/(s Pa)] of Eq. (1) (Rabinowitsch-Mooney), 0 below the yield drop */
static double hb_flow_derivative(double dp, Pipe p, Rheology f) {
    double q = hb_flow_rate(dp, p, f), tau_w, gamma_w;
    if (q == 0.0) return 0.0;
    tau_w = wall_shear_stress(fabs(dp), p);
    gamma_w = pow((tau_w - f.tau0) / f.m, 1.0 / f.n);
    return p.radius / (2.0 * p.length) * (M_PI * pow(p.radius, 3.0) * gamma_w - 3.0 * fabs(q)) / tau_w;
}

/* root of g(x) = hb_flow_rate(x) - target in [a, b] (g(a) < 0 <= g(b)): Brent's method
 * (inverse quadratic / secant steps kept inside the bracket, else bisection), stopped
 * when the bracket is below xtol + rtol |x| */
static double brent_root(double a, double b, double target, Pipe p, Rheology f, double xtol, double rtol,
                         int max_iter, int *ok) {
    double fa = hb_flow_rate(a, p, f) - target, fb = hb_flow_rate(b, p, f) - target;
    double c = a, fc = fa, d = b - a, e = d;
    int it;
    *ok = 1;
    if (fa == 0.0) return a;
    if (fb == 0.0) return b;
    if ((fa > 0.0) == (fb > 0.0)) { *ok = 0; return b; }
    for (it = 0; it < max_iter; it++) {
        double tol, half, s;
        if ((fb > 0.0) == (fc > 0.0)) { c = a; fc = fa; d = e = b - a; }
        if (fabs(fc) < fabs(fb)) { a = b; b = c; c = a; fa = fb; fb = fc; fc = fa; }
        tol = 0.5 * (xtol + rtol * fabs(b));
        half = 0.5 * (c - b);
        if (fb == 0.0 || fabs(half) < tol) return b;
        if (fabs(e) >= tol && fabs(fa) > fabs(fb)) {
            double pp, qq, r, sa = fb / fa;
            if (a == c) {                       /* secant */
                pp = 2.0 * half * sa;
                qq = 1.0 - sa;
            } else {                            /* inverse quadratic interpolation */
                double q0 = fa / fc;
                r = fb / fc;
                pp = sa * (2.0 * half * q0 * (q0 - r) - (b - a) * (r - 1.0));
                qq = (q0 - 1.0) * (r - 1.0) * (sa - 1.0);
            }
            if (pp > 0.0) qq = -qq; else pp = -pp;
            if (2.0 * pp < fmin(3.0 * half * qq - fabs(tol * qq), fabs(e * qq))) {
                e = d; d = pp / qq;
            } else {
                d = half; e = d;
            }
        } else {
            d = half; e = d;
        }
        a = b; fa = fb;
        s = fabs(d) > tol ? d : (half > 0.0 ? tol : -tol);
        b += s;
        fb = hb_flow_rate(b, p, f) - target;
    }
    *ok = 0;
    return b;
}

/* pressure drop [Pa] that drives the flow q > 0 [m^3/s] (inverse of Eq. 1); -1 on failure */
static double hb_pressure_drop(ModelInstance *m, double q, Pipe p, Rheology f) {
    double lo = 2.0 * p.length * f.tau0 / p.radius, hi, dp;
    int ok;
    hi = lo > 0.0 ? 2.0 * lo : 1.0;
    while (hb_flow_rate(hi, p, f) < q) {
        lo = hi;
        hi = 2.0 * hi;
        if (hi > 1e15) {
            cfmu_log(m, fmi2Error, "logStatusError", "flow %g m3/s needs a pressure drop above 1e15 Pa", q);
            return -1.0;
        }
    }
    dp = brent_root(lo, hi, q, p, f, 1e-12, 4.0 * DBL_EPSILON, 200, &ok);
    if (!ok) {
        cfmu_log(m, fmi2Error, "logStatusError", "pressure drop for %g m3/s did not converge", q);
        return -1.0;
    }
    return dp;
}

static double tangent_resistance(ModelInstance *m, double q, Pipe p, Rheology f) {
    double dp = hb_pressure_drop(m, q, p, f);
    return dp < 0.0 ? -1.0 : 1.0 / hb_flow_derivative(dp, p, f);
}

static double volume_v1(ModelInstance *m) { return M_PI * pow(R(radius1), 2.0) * R(length1); }

static fmi2Status check_volume(ModelInstance *m, double v_in) {
    if (v_in >= R(V0r)) {
        cfmu_log(m, fmi2Error, "logStatusError",
                 "extruder reservoir empty: displaced volume V_in = %.6g m3 reached the reservoir volume V0r = %.6g m3",
                 v_in, R(V0r));
        return fmi2Error;
    }
    return fmi2OK;
}

/* states (P_r, P_1 [Pa], V_in [m^3]) and the outputs that follow from them */
static fmi2Status set_state(ModelInstance *m, double p_r, double p_1, double v_in) {
    double q;
    if (!isfinite(p_r) || !isfinite(p_1) || !isfinite(v_in)) {
        cfmu_log(m, fmi2Error, "logStatusError", "extruder state must be finite: P_r = %g, P_1 = %g, V_in = %g",
                 p_r, p_1, v_in);
        return fmi2Error;
    }
    if (check_volume(m, v_in) != fmi2OK) return fmi2Error;
    R(P_r) = p_r; R(P_1) = p_1; R(V_in) = v_in;
    R(Q_prime) = (p_r - p_1) / R(R_11);
    q = p_1 / (R(R_12) + R(R_2));
    R(Q_out) = q;
    R(P_2) = q * R(R_2);
    return fmi2OK;
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    static const char *const positive[] = {"length1", "length2", "radius1", "radius2", "V0r", "beta", "m", "n",
                                           "Q_nominal"};
    static const char *const units[] = {"m", "m", "m", "m", "m3", "Pa", "Pa", "1", "m3/s"};
    const double values[] = {R(length1), R(length2), R(radius1), R(radius2), R(V0r), R(beta), R(m), R(n),
                             R(Q_nominal)};
    Rheology f;
    Pipe p11, p2;
    size_t k;
    for (k = 0; k < sizeof values / sizeof values[0]; k++) {
        if (!(isfinite(values[k]) && values[k] > 0.0)) {
            cfmu_log(m, fmi2Error, "logStatusError", "extruder parameter %s must be a finite number > 0 [%s], got %g",
                     positive[k], units[k], values[k]);
            return fmi2Error;
        }
    }
    if (!(isfinite(R(tau0)) && R(tau0) >= 0.0)) {
        cfmu_log(m, fmi2Error, "logStatusError", "extruder parameter tau0 must be a finite number >= 0 [Pa], got %g",
                 R(tau0));
        return fmi2Error;
    }
    if (strcmp(S(resistance_model), "linear") != 0) {
        cfmu_log(m, fmi2Error, "logStatusError",
                 strcmp(S(resistance_model), "nonlinear") == 0
                     ? "extruder parameter resistance_model = '%s': the C twin has the 'linear' model only "
                       "(the nonlinear one integrates with scipy's Radau; use the Python FMU)"
                     : "extruder parameter resistance_model must be one of ('linear', 'nonlinear'), got '%s'",
                 S(resistance_model));
        return fmi2Error;
    }
    f.tau0 = R(tau0); f.m = R(m); f.n = R(n);
    p11.radius = R(radius1); p11.length = 0.5 * R(length1);   /* R_12 is the same pipe */
    p2.radius = R(radius2); p2.length = R(length2);
    if (!(R(Q_nominal) > 0.0)) return fmi2Error;
    R(R_11) = tangent_resistance(m, R(Q_nominal), p11, f);
    R(R_12) = tangent_resistance(m, R(Q_nominal), p11, f);
    R(R_2) = tangent_resistance(m, R(Q_nominal), p2, f);
    if (R(R_11) < 0.0 || R(R_12) < 0.0 || R(R_2) < 0.0) return fmi2Error;
    if (set_state(m, 0.0, 0.0, R(V_in_start)) != fmi2OK) return fmi2Error;
    if (B(start_steady)) {
        double q = R(Q_in), dp11 = q * R(R_11), dp12 = q * R(R_12), dp2 = q * R(R_2);
        return set_state(m, dp11 + dp12 + dp2, dp12 + dp2, R(V_in_start));
    }
    return set_state(m, R(P_r_start), R(P_1_start), R(V_in_start));
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    const double q_in = R(Q_in), beta = R(beta), v1 = volume_v1(m);
    double v_end, free_volume, dv, ratio, hs, r11, rout, p1_ss, pr_ss, x, y, b, c;
    long nsub, k;
    (void)t;
    if (!(h > 0.0 && isfinite(h))) {
        cfmu_log(m, fmi2Error, "logStatusError", "extruder step size must be finite and > 0 s, got %g", h);
        return fmi2Error;
    }
    if (!isfinite(q_in)) {
        cfmu_log(m, fmi2Error, "logStatusError", "extruder input Q_in must be finite [m3/s], got %g", q_in);
        return fmi2Error;
    }
    v_end = R(V_in) + q_in * h;
    if (check_volume(m, v_end) != fmi2OK) return fmi2Error;

    free_volume = R(V0r) - R(V_in);
    dv = q_in * h;
    /* substeps: the frozen reservoir volume changes by < MAX_VOLUME_CHANGE in each */
    ratio = ceil(fabs(dv) / (EXTRUDER_MAX_VOLUME_CHANGE * fmin(free_volume, free_volume - dv)));
    nsub = ratio > EXTRUDER_MAX_SUBSTEPS ? EXTRUDER_MAX_SUBSTEPS : (ratio < 1.0 ? 1 : (long)ratio);
    hs = h / (double)nsub;
    r11 = R(R_11);
    rout = R(R_12) + R(R_2);
    /* held-input fixed point: Q' = Q_out = Q_in */
    p1_ss = q_in * rout;
    pr_ss = p1_ss + q_in * r11;
    x = R(P_r) - pr_ss;
    y = R(P_1) - p1_ss;
    b = beta / (v1 * r11);
    c = beta / (v1 * rout);
    for (k = 0; k < nsub; k++) {
        double a = beta / ((free_volume - ((double)k + 0.5) * dv / (double)nsub) * r11);
        /* A = [[-a, a], [b, -b - c]]: real eigenvalues l_fast < l_slow < 0 */
        double half_tr = -0.5 * (a + b + c);
        double l_fast = half_tr - sqrt(half_tr * half_tr - a * c);
        double l_slow = a * c / l_fast;
        /* Putzer: e^{A t} = e^{l_slow t} I + r (A - l_slow I) */
        double e_slow = exp(l_slow * hs), d = l_fast - l_slow;
        double r = d != 0.0 ? e_slow * expm1(d * hs) / d : e_slow * hs;
        double xn = e_slow * x + r * ((-a - l_slow) * x + a * y);
        double yn = e_slow * y + r * (b * x + (-b - c - l_slow) * y);
        x = xn;
        y = yn;
    }
    return set_state(m, x + pr_ss, y + p1_ss, v_end);
}
