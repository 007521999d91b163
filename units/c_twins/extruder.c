/* Microextrusion instrument in C, the same physics as units/extruder.py (paper Sec. II-B,
 * Table III), all three resistance models:
 *
 *   Q_in -> [C_r: P_r] -R_11-> [C_1: P_1] -R_12-> (P_2) -R_2-> outlet
 *
 *   dP_r/dt = beta / (V_0r - V_in) (Q_in - Q'),  dP_1/dt = beta / V_1 (Q' - Q_out),
 *   dV_in/dt = Q_in,  V_1 = pi R_1^2 (L_11 + L_12)
 *
 * R_11 = R_12, R_2 [Pa s/m^3] are the tangent resistances of the Herschel-Bulkley pipe
 * flow, Eq. (1), at the steady nominal flow Q_nominal: the pressure drop of each pipe for
 * Q_nominal by Brent's method (bracket as units.extruder.hb_pressure_drop, converged to
 * the same 1e-12 Pa + 4 eps relative), then the inverse of dQ/d(dP) there.
 *
 * "linear" (the paper's): Q' = (P_r - P_1) / R_11, Q_out = P_1 / (R_12 + R_2),
 * P_2 = Q_out R_2. "affine": each pipe's drop is e + R_t Q with the zero-flow intercept
 * e = dP_0 - R_t Q_nominal (dP_0 its Eq. (1) drop for Q_nominal), so in the pressures
 * shifted by the intercepts the circuit is the linear one. Both are stepped by the exact
 * matrix-exponential (Putzer) solution of the 2x2 linear system for the held Q_in, in
 * substeps with the reservoir volume frozen at the mid-substep value, exactly as
 * Extruder._step_linear (same operations in the same order: bit-identical).
 *
 * "nonlinear": Q' = Q_HB(P_r - P_1) over the first half of nozzle 1, Q_out through the
 * series R_12 + R_2 with the junction pressure P_2 from the same safeguarded Newton
 * iteration as units.extruder.junction_pressure. The stiff pressure ODE (eigenvalues down
 * to ~ -3 1/s at rest and far more negative once the material yields) is integrated by
 * the 2-stage L-stable SDIRK method of Alexander (gamma = 1 - 1/sqrt(2), stiffly
 * accurate, order 2), each stage solved by Newton's method with the analytic Jacobian
 * (the Python unit's). Error control by step doubling: a step H is taken once and as two
 * steps H/2; the half-step result is kept and its local error estimated as their
 * difference / 3 (order 2), in scipy's RMS norm with the Python unit's tolerances
 * (EXTRUDER_NONLINEAR_RTOL 1e-7, EXTRUDER_NONLINEAR_ATOL 1e-3 Pa); accepted when the
 * norm is <= 1, the next H = H min(4, max(0.2, 0.9 norm^(-1/3))); the internal step
 * carries over to the next communication step. scipy's Radau (order 5) in the Python unit
 * follows the same tolerances with another method: the two agree to the tolerance, not to
 * rounding (tests: 1e-5 relative over the test runs; steady pressures to 1e-6).
 *
 * Model exchange (same binary): the states P_r, P_1, V_in, their derivatives from the
 * right-hand side rhs() the nonlinear step integrates (the circuit's flows of flows(), for
 * every resistance model); for the nonlinear model two event indicators at the yield
 * drops, where the flows start (cfmu_me_event_indicators).
 *
 * Units: SI (Pa, m, m^3, m^3/s, s).
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "cfmu.h"
#include "extruder_params.h"

enum { EXTRUDER_LINEAR, EXTRUDER_AFFINE, EXTRUDER_NONLINEAR };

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

/* pressure drop [Pa] that drives the flow q [m^3/s] (inverse of Eq. 1, odd in q, 0 for
 * q = 0); *ok = 0 (logged) on failure */
static double hb_pressure_drop(ModelInstance *m, double q, Pipe p, Rheology f, int *ok) {
    double target = fabs(q), lo = 2.0 * p.length * f.tau0 / p.radius, hi, dp;
    *ok = 1;
    if (q == 0.0) return 0.0;
    hi = lo > 0.0 ? 2.0 * lo : 1.0;
    while (hb_flow_rate(hi, p, f) < target) {
        lo = hi;
        hi = 2.0 * hi;
        if (hi > 1e15) {
            cfmu_log(m, fmi2Error, "logStatusError", "flow %g m3/s needs a pressure drop above 1e15 Pa", q);
            *ok = 0;
            return 0.0;
        }
    }
    dp = brent_root(lo, hi, target, p, f, 1e-12, 4.0 * DBL_EPSILON, 200, ok);
    if (!*ok) cfmu_log(m, fmi2Error, "logStatusError", "pressure drop for %g m3/s did not converge", q);
    return copysign(dp, q);
}

static double tangent_resistance(ModelInstance *m, double q, Pipe p, Rheology f) {
    int ok;
    double dp = hb_pressure_drop(m, q, p, f, &ok);
    return ok ? 1.0 / hb_flow_derivative(dp, p, f) : -1.0;
}

/* the circuit's pipes and fluid from the parameters */
static Rheology rheology(ModelInstance *m) { Rheology f; f.tau0 = R(tau0); f.m = R(m); f.n = R(n); return f; }
static Pipe pipe11(ModelInstance *m) { Pipe p; p.radius = R(radius1); p.length = 0.5 * R(length1); return p; }
static Pipe pipe2(ModelInstance *m) { Pipe p; p.radius = R(radius2); p.length = R(length2); return p; }
#define pipe12 pipe11   /* the second half of nozzle 1 */

static double yield_drop(Pipe p, double tau0) { return 2.0 * p.length * tau0 / p.radius; }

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

/* ---- the nonlinear outlet: P_2 between nozzle 1's second half and nozzle 2 ------------- */
/* units.extruder.junction_pressure: Newton safeguarded by bisection in [yield_b, p1 - yield_a] */
static int junction_pressure(double p1, Pipe a, Pipe b, Rheology f, const double *guess, double *out) {
    double lo = yield_drop(a, f.tau0), hi, x, tol = 1e-13 * p1;
    int it;
    hi = p1 - lo;
    lo = yield_drop(b, f.tau0);
    if (!(hi > lo)) return 0;
    x = guess && lo < *guess && *guess < hi ? *guess : 0.5 * (lo + hi);
    for (it = 0; it < 200; it++) {
        double qa = hb_flow_rate(p1 - x, a, f), ga = qa == 0.0 ? 0.0 : hb_flow_derivative(p1 - x, a, f);
        double qb = hb_flow_rate(x, b, f), gb = qb == 0.0 ? 0.0 : hb_flow_derivative(x, b, f);
        double excess = qa - qb, slope, x_new;
        if (excess > 0.0) lo = x; else hi = x;
        slope = ga + gb;
        x_new = slope > 0.0 ? x + excess / slope : 0.5 * (lo + hi);
        if (fabs(x_new - x) <= tol) { *out = fmin(fmax(x_new, lo), hi); return 1; }
        if (!(lo < x_new && x_new < hi)) x_new = 0.5 * (lo + hi);
        if (hi - lo <= tol) { *out = x_new; return 1; }
        x = x_new;
    }
    return 0;
}

/* Q_out [m^3/s] and P_2 [Pa] of the nonlinear outlet for P_1 [Pa] (Extruder._nonlinear_outlet) */
static int nonlinear_outlet(ModelInstance *m, double p_1, double *q_out, double *p_2) {
    TwinState *s = &m->s.v.x;
    const Rheology f = rheology(m);
    const Pipe a = pipe12(m), b = pipe2(m);
    double y12, y2, mag = fabs(p_1), p2;
    if (p_1 == 0.0) { *q_out = 0.0; *p_2 = 0.0; return 1; }
    y12 = yield_drop(a, f.tau0);
    y2 = yield_drop(b, f.tau0);
    if (mag <= y12 + y2) {
        /* material at rest: P_1 split in proportion to the yield drops (continuous at onset) */
        p2 = y12 + y2 > 0.0 ? mag * y2 / (y12 + y2) : mag * R(R_2) / (R(R_12) + R(R_2));
        *q_out = 0.0;
        *p_2 = copysign(p2, p_1);
        return 1;
    }
    if (!junction_pressure(mag, a, b, f, s->has_guess ? &s->p2_guess : NULL, &p2)) {
        cfmu_log(m, fmi2Error, "logStatusError", "junction pressure did not converge for p1 = %.17g Pa", mag);
        return 0;
    }
    s->p2_guess = p2;
    s->has_guess = 1;
    *q_out = copysign(hb_flow_rate(p2, b, f), p_1);
    *p_2 = copysign(p2, p_1);
    return 1;
}

/* ---- states and outputs ----------------------------------------------------------------- */
/* the circuit at the pressures P_r, P_1 [Pa]: Q' [m^3/s] through nozzle 1's first half, the
 * outlet flow Q_out [m^3/s] and the junction pressure P_2 [Pa], in the resistance model in use;
 * 0 if the nonlinear outlet did not converge (logged) */
static int flows(ModelInstance *m, double p_r, double p_1, double *q_prime, double *q_out, double *p_2) {
    const TwinState *s = &m->s.v.x;
    if (s->model == EXTRUDER_NONLINEAR) {
        *q_prime = hb_flow_rate(p_r - p_1, pipe11(m), rheology(m));
        return nonlinear_outlet(m, p_1, q_out, p_2);
    }
    *q_prime = (p_r - p_1 - s->e11) / R(R_11);
    *q_out = (p_1 - s->e12 - s->e2) / (R(R_12) + R(R_2));
    *p_2 = s->e2 + *q_out * R(R_2);
    return 1;
}

/* states (P_r, P_1 [Pa], V_in [m^3]) and the outputs that follow from them */
static fmi2Status set_state(ModelInstance *m, double p_r, double p_1, double v_in) {
    double q_prime, q, p2;
    if (!isfinite(p_r) || !isfinite(p_1) || !isfinite(v_in)) {
        cfmu_log(m, fmi2Error, "logStatusError", "extruder state must be finite: P_r = %g, P_1 = %g, V_in = %g",
                 p_r, p_1, v_in);
        return fmi2Error;
    }
    if (check_volume(m, v_in) != fmi2OK) return fmi2Error;
    R(P_r) = p_r; R(P_1) = p_1; R(V_in) = v_in;
    if (!flows(m, p_r, p_1, &q_prime, &q, &p2)) return fmi2Error;
    R(Q_prime) = q_prime;
    R(Q_out) = q;
    R(P_2) = p2;
    return fmi2OK;
}

static int model_of(const char *name) {
    if (strcmp(name, "linear") == 0) return EXTRUDER_LINEAR;
    if (strcmp(name, "affine") == 0) return EXTRUDER_AFFINE;
    if (strcmp(name, "nonlinear") == 0) return EXTRUDER_NONLINEAR;
    return -1;
}

static fmi2Status check_parameters(ModelInstance *m) {
    static const char *const positive[] = {"length1", "length2", "radius1", "radius2", "V0r", "beta", "m", "n",
                                           "Q_nominal"};
    static const char *const units[] = {"m", "m", "m", "m", "m3", "Pa", "Pa", "1", "m3/s"};
    const double values[] = {R(length1), R(length2), R(radius1), R(radius2), R(V0r), R(beta), R(m), R(n),
                             R(Q_nominal)};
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
    if (model_of(S(resistance_model)) < 0) {
        cfmu_log(m, fmi2Error, "logStatusError",
                 "extruder parameter resistance_model must be one of ('linear', 'nonlinear', 'affine'), got '%s'",
                 S(resistance_model));
        return fmi2Error;
    }
    return fmi2OK;
}

/* steady P_r, P_1 [Pa] of the model for the flow q [m^3/s] (Extruder.steady_state) */
static int steady_state(ModelInstance *m, double q, double *p_r, double *p_1) {
    const TwinState *s = &m->s.v.x;
    double dp11, dp12, dp2;
    int ok11 = 1, ok12 = 1, ok2 = 1;
    if (s->model == EXTRUDER_NONLINEAR) {
        dp11 = hb_pressure_drop(m, q, pipe11(m), rheology(m), &ok11);
        dp12 = hb_pressure_drop(m, q, pipe12(m), rheology(m), &ok12);
        dp2 = hb_pressure_drop(m, q, pipe2(m), rheology(m), &ok2);
    } else {
        dp11 = s->e11 + q * R(R_11);
        dp12 = s->e12 + q * R(R_12);
        dp2 = s->e2 + q * R(R_2);
    }
    *p_r = dp11 + dp12 + dp2;
    *p_1 = dp12 + dp2;
    return ok11 && ok12 && ok2;
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    TwinState *s = &m->s.v.x;
    const Rheology f = rheology(m);
    double p_r, p_1;
    if (check_parameters(m) != fmi2OK) return fmi2Error;
    memset(s, 0, sizeof *s);
    s->model = model_of(S(resistance_model));
    R(R_11) = tangent_resistance(m, R(Q_nominal), pipe11(m), f);
    R(R_12) = tangent_resistance(m, R(Q_nominal), pipe12(m), f);
    R(R_2) = tangent_resistance(m, R(Q_nominal), pipe2(m), f);
    if (R(R_11) < 0.0 || R(R_12) < 0.0 || R(R_2) < 0.0) return fmi2Error;
    if (s->model == EXTRUDER_AFFINE) {   /* units.extruder.affine_intercepts */
        int ok11, ok12, ok2;
        s->e11 = hb_pressure_drop(m, R(Q_nominal), pipe11(m), f, &ok11) - R(R_11) * R(Q_nominal);
        s->e12 = hb_pressure_drop(m, R(Q_nominal), pipe12(m), f, &ok12) - R(R_12) * R(Q_nominal);
        s->e2 = hb_pressure_drop(m, R(Q_nominal), pipe2(m), f, &ok2) - R(R_2) * R(Q_nominal);
        if (!(ok11 && ok12 && ok2)) return fmi2Error;
    }
    if (set_state(m, 0.0, 0.0, R(V_in_start)) != fmi2OK) return fmi2Error;
    if (B(start_steady)) {
        if (!steady_state(m, R(Q_in), &p_r, &p_1)) return fmi2Error;
        return set_state(m, p_r, p_1, R(V_in_start));
    }
    return set_state(m, R(P_r_start), R(P_1_start), R(V_in_start));
}

/* ---- linear and affine: the exact step ------------------------------------------------ */
static void step_linear(ModelInstance *m, double q_in, double h, double *p_r, double *p_1) {
    const TwinState *s = &m->s.v.x;
    const double beta = R(beta), v1 = volume_v1(m);
    double free_volume, dv, ratio, hs, r11, rout, p1_ss, pr_ss, x, y, b, c, shift_1, shift_r;
    long nsub, k;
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
    shift_1 = s->e12 + s->e2;   /* the affine intercepts (0 for linear) */
    shift_r = s->e11 + shift_1;
    x = (R(P_r) - shift_r) - pr_ss;
    y = (R(P_1) - shift_1) - p1_ss;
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
    *p_r = (x + pr_ss) + shift_r;
    *p_1 = (y + p1_ss) + shift_1;
}

/* ---- nonlinear: SDIRK2 with step doubling (see the file's head) ------------------------ */
typedef struct { double q_in, v_in0, kr0, k1; } Ode;   /* kr(t) = beta / (V0r - V_in0 - Q_in t) */

static double kr_at(ModelInstance *m, const Ode *o, double t) { return R(beta) / (R(V0r) - o->v_in0 - o->q_in * t); }

/* f(t, y) of the pressures y = (P_r, P_1) for the held Q_in, the reservoir volume moving
 * with it (any resistance model: the right-hand side of model exchange too), and for the
 * nonlinear model its Jacobian J (row-major) when jac is not NULL */
static int rhs(ModelInstance *m, const Ode *o, double t, const double y[2], double f[2], double jac[4]) {
    const Rheology fl = rheology(m);
    const Pipe p11 = pipe11(m);
    double q1, q_out, p_2, kr = kr_at(m, o, t);
    if (!flows(m, y[0], y[1], &q1, &q_out, &p_2)) return 0;
    f[0] = kr * (o->q_in - q1);
    f[1] = o->k1 * (q1 - q_out);
    if (jac) {
        double g1 = q1 == 0.0 ? 0.0 : hb_flow_derivative(y[0] - y[1], p11, fl);
        double g12 = hb_flow_rate(y[1] - p_2, pipe12(m), fl) == 0.0 ? 0.0 : hb_flow_derivative(y[1] - p_2, pipe12(m), fl);
        double g2 = hb_flow_rate(p_2, pipe2(m), fl) == 0.0 ? 0.0 : hb_flow_derivative(p_2, pipe2(m), fl);
        double go = g12 == 0.0 || g2 == 0.0 ? 0.0 : g12 * g2 / (g12 + g2);
        jac[0] = -kr * g1; jac[1] = kr * g1;
        jac[2] = o->k1 * g1; jac[3] = -o->k1 * (g1 + go);
    }
    return 1;
}

static double scaled(double v, double y) { return v / (EXTRUDER_NONLINEAR_ATOL + EXTRUDER_NONLINEAR_RTOL * fabs(y)); }

/* the stage Y = base + hg f(t, Y) by Newton's method from Y = start; 0 if it does not converge */
static int stage(ModelInstance *m, const Ode *o, double t, double hg, const double base[2], const double start[2],
                 double y[2]) {
    int it;
    y[0] = start[0]; y[1] = start[1];
    for (it = 0; it < EXTRUDER_NEWTON_MAX_ITER; it++) {
        double f[2], jac[4], g0, g1, a, b, c, d, det, dy0, dy1;
        if (!rhs(m, o, t, y, f, jac)) return 0;
        g0 = y[0] - base[0] - hg * f[0];
        g1 = y[1] - base[1] - hg * f[1];
        a = 1.0 - hg * jac[0]; b = -hg * jac[1]; c = -hg * jac[2]; d = 1.0 - hg * jac[3];
        det = a * d - b * c;
        dy0 = -(d * g0 - b * g1) / det;
        dy1 = -(a * g1 - c * g0) / det;
        y[0] += dy0;
        y[1] += dy1;
        if (!(isfinite(y[0]) && isfinite(y[1]))) return 0;
        if (fabs(scaled(dy0, y[0])) <= EXTRUDER_NEWTON_TOL && fabs(scaled(dy1, y[1])) <= EXTRUDER_NEWTON_TOL) return 1;
    }
    return 0;
}

/* one SDIRK2 step of size h from (t, y) into out; 0 if a stage fails */
static int sdirk2(ModelInstance *m, const Ode *o, double t, double h, const double y[2], double out[2]) {
    const double g = 1.0 - sqrt(0.5);
    double y1[2], base[2];
    if (!stage(m, o, t + g * h, g * h, y, y, y1)) return 0;
    /* k1 = (Y1 - y) / (g h): base of stage 2 is y + (1 - g) h k1 */
    base[0] = y[0] + (1.0 - g) / g * (y1[0] - y[0]);
    base[1] = y[1] + (1.0 - g) / g * (y1[1] - y[1]);
    return stage(m, o, t + h, g * h, base, y1, out);
}

static fmi2Status step_nonlinear(ModelInstance *m, double q_in, double h, double *p_r, double *p_1) {
    TwinState *s = &m->s.v.x;
    Ode o;
    double t = 0.0, y[2], H;
    o.q_in = q_in; o.v_in0 = R(V_in); o.k1 = R(beta) / volume_v1(m); o.kr0 = 0.0;
    y[0] = R(P_r); y[1] = R(P_1);
    H = s->h_next > 0.0 ? fmin(s->h_next, h) : EXTRUDER_NONLINEAR_FIRST_STEP * h;
    while (t < h) {
        double big[2], mid[2], half[2], err0, err1, norm, factor, hh;
        int last = t + H >= h * (1.0 - 1e-12);
        hh = last ? h - t : H;
        if (!(sdirk2(m, &o, t, hh, y, big) && sdirk2(m, &o, t, 0.5 * hh, y, mid)
              && sdirk2(m, &o, t + 0.5 * hh, 0.5 * hh, mid, half))) {
            H = 0.25 * hh;   /* a stage did not converge: retry smaller */
            if (H < EXTRUDER_NONLINEAR_MIN_STEP * h) {
                cfmu_log(m, fmi2Error, "logStatusError", "extruder nonlinear integration failed: step %g s too small", H);
                return fmi2Error;
            }
            continue;
        }
        err0 = scaled((half[0] - big[0]) / 3.0, fmax(fabs(y[0]), fabs(half[0])));
        err1 = scaled((half[1] - big[1]) / 3.0, fmax(fabs(y[1]), fabs(half[1])));
        norm = sqrt(0.5 * (err0 * err0 + err1 * err1));
        factor = norm > 0.0 ? fmin(4.0, fmax(0.2, 0.9 * pow(norm, -1.0 / 3.0))) : 4.0;
        if (norm <= 1.0) {
            t = last ? h : t + hh;
            y[0] = half[0]; y[1] = half[1];
            s->internal_steps += 1;
            if (!last || hh >= H) H = hh * factor;   /* a truncated last step keeps the proposal */
        } else {
            H = hh * factor;
        }
    }
    s->h_next = H;
    *p_r = y[0];
    *p_1 = y[1];
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    const double q_in = R(Q_in);
    double v_end, p_r, p_1;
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
    if (m->s.v.x.model == EXTRUDER_NONLINEAR) {
        if (step_nonlinear(m, q_in, h, &p_r, &p_1) != fmi2OK) return fmi2Error;
    } else {
        step_linear(m, q_in, h, &p_r, &p_1);
    }
    return set_state(m, p_r, p_1, v_end);
}

#include "extruder_me.h"  /* model exchange: the same functions, another interface */
