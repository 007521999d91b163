/* Flow controller in C, the same law as units/flow_controller.py (paper Sec. III):
 *
 *   Q_in = f Q_ref + k_p (Q_ref - Q_out_hat),   clipped at 0 unless allow_retraction
 *
 * k_p [1] gain, f [1] feedforward gain, flows in m^3/s.
 *
 * Mode 'flow': Q_out_hat is the input Q_out; algebraic with direct feedthrough, Q_in
 * follows the inputs as soon as they are set (cfmu_inputs_set), as the Python adapter's
 * set_real does.
 *
 * Mode 'observer': Q_out_hat = P_1_hat / (R_12 + R_2) from the Luenberger observer of the
 * linear Table III extruder (units.flow_controller.FlowObserver; its resistances and
 * volumes in flow_controller_params.h, from the Python modules):
 *
 *   x_hat' = F x_hat + B Q_in + L y,   F = A - L C,   L by Ackermann's formula (poles -omega,
 *   -2 omega), the reservoir capacitance from the observer's own displaced volume
 *
 * Over a step with Q_in and y held the ODE is solved exactly, as the Python unit does, but
 * where it takes the 4x4 matrix exponential of [[F, [B, L]], [0, 0]] (scipy's Pade
 * expm) this twin uses the closed form of its blocks: with F's real eigenvalues l1 (slow),
 * l2 (fast), Putzer's e^{F h} = e^{l1 h} I + r (F - l1 I), r = e^{l1 h} expm1((l2 - l1) h)
 * / (l2 - l1), and int_0^h e^{F s} ds = E1 I + (E2 - E1)/(l2 - l1) (F - l1 I),
 * E_i = expm1(l_i h) / l_i. The two agree to rounding of the matrix entries (~1e-15
 * relative, more where E2 - E1 cancels for omega h << 1: 1e-13 at omega h = 0.01); the
 * tests bound Q_in and the estimates at 1e-11 relative. Re-discretised, as in Python,
 * when h changes or the displaced volume has moved by OBSERVER_VOLUME_TOLERANCE of the
 * free volume. No direct feedthrough in this mode: at fmi2DoStep Q_in is computed from the
 * estimate at the step start and held over the step while the observer advances.
 *
 * Model exchange (same binary): mode 'flow' algebraic (its three states unused); mode
 * 'observer' integrates the observer's ODE itself, x_hat and its displaced volume as the
 * states P_r_est, P_1_est, V_in_est, F, B, L at the current volume (observer_system,
 * which the co-simulation step discretises). One event indicator: the unclipped Q_in.
 */
#include <math.h>
#include <string.h>

#include "cfmu.h"
#include "flow_controller_params.h"

static double control(ModelInstance *m, double q_out_hat) {
    double q_in = R(feedforward) * R(Q_ref) + R(gain) * (R(Q_ref) - q_out_hat);
    /* Python's max(q_in, 0.0): keeps q_in unless 0.0 > q_in (so NaN and -0.0 pass) */
    return (B(allow_retraction) || !(0.0 > q_in)) ? q_in : 0.0;
}

static void publish_estimate(ModelInstance *m) {
    const TwinState *s = &m->s.v.x;
    R(Q_out_hat) = s->x[1] / OBSERVER_R_OUT;
    R(P_2_hat) = s->x[1] * OBSERVER_R_2 / OBSERVER_R_OUT;
}

static void update(ModelInstance *m) {
    if (m->s.v.x.observer) {
        publish_estimate(m);
    } else {
        R(Q_out_hat) = R(Q_out);   /* mode 'flow': the fed-back flow is the input */
        R(P_2_hat) = 0.0;
    }
    R(Q_in) = control(m, R(Q_out_hat));
}

/* ---- the observer --------------------------------------------------------------------- */
/* A (row-major) and B[0] of the linear extruder with v_in displaced (B[1] = 0) */
static void model_matrices(double v_in, double a[4], double *b0) {
    double cr = (OBSERVER_V0R - v_in) / OBSERVER_BETA, c1 = OBSERVER_V1 / OBSERVER_BETA;
    a[0] = -1.0 / (cr * OBSERVER_R_11);
    a[1] = 1.0 / (cr * OBSERVER_R_11);
    a[2] = 1.0 / (c1 * OBSERVER_R_11);
    a[3] = -(1.0 / OBSERVER_R_11 + 1.0 / OBSERVER_R_OUT) / c1;
    *b0 = 1.0 / cr;
}

/* the observer x_hat' = F x_hat + B Q_in + L y with v_in displaced: F (row-major), L and
 * B[0] (B[1] = 0) */
static void observer_system(ModelInstance *m, double v_in, double f[4], double l[2], double *b0) {
    const TwinState *s = &m->s.v.x;
    const double p1 = -R(observer_omega), p2 = -2.0 * R(observer_omega), *c = s->c;
    double a[4], aa[4], phi_a[4], o[4], det, v[2];
    int i;
    model_matrices(v_in, a, b0);
    /* Ackermann: L = phi(A) O^-1 [0, 1]^T, phi(s) = (s - p1)(s - p2), O = [C; C A] */
    aa[0] = a[0] * a[0] + a[1] * a[2]; aa[1] = a[0] * a[1] + a[1] * a[3];
    aa[2] = a[2] * a[0] + a[3] * a[2]; aa[3] = a[2] * a[1] + a[3] * a[3];
    for (i = 0; i < 4; i++) phi_a[i] = aa[i] - (p1 + p2) * a[i] + ((i == 0 || i == 3) ? p1 * p2 : 0.0);
    o[0] = c[0]; o[1] = c[1];
    o[2] = c[0] * a[0] + c[1] * a[2]; o[3] = c[0] * a[1] + c[1] * a[3];
    det = o[0] * o[3] - o[1] * o[2];
    v[0] = -o[1] / det; v[1] = o[0] / det;
    l[0] = phi_a[0] * v[0] + phi_a[1] * v[1];
    l[1] = phi_a[2] * v[0] + phi_a[3] * v[1];
    /* F = A - L C */
    f[0] = a[0] - l[0] * c[0]; f[1] = a[1] - l[0] * c[1];
    f[2] = a[2] - l[1] * c[0]; f[3] = a[3] - l[1] * c[1];
}

static void discretise(ModelInstance *m, double h) {
    TwinState *s = &m->s.v.x;
    double b0, l[2], f[4], tr, dt, disc, l_fast, l_slow, d;
    double e1, e2, rho, r, es, sint[4];
    int i;
    observer_system(m, s->v_in, f, l, &b0);
    /* F's real eigenvalues */
    tr = f[0] + f[3];
    dt = f[0] * f[3] - f[1] * f[2];
    disc = 0.25 * tr * tr - dt;
    l_fast = 0.5 * tr - sqrt(disc > 0.0 ? disc : 0.0);
    l_slow = dt / l_fast;
    d = l_fast - l_slow;
    es = exp(l_slow * h);
    r = d != 0.0 ? es * expm1(d * h) / d : es * h;
    e1 = expm1(l_slow * h) / l_slow;
    e2 = expm1(l_fast * h) / l_fast;
    rho = d != 0.0 ? (e2 - e1) / d : 0.5 * h * h * es;
    for (i = 0; i < 4; i++) {
        double fm = f[i] - ((i == 0 || i == 3) ? l_slow : 0.0);   /* F - l1 I */
        s->phi[i] = ((i == 0 || i == 3) ? es : 0.0) + r * fm;
        sint[i] = ((i == 0 || i == 3) ? e1 : 0.0) + rho * fm;
    }
    /* Gamma = int e^{F s} ds [B, L]: columns Q_in (B = [b0, 0]) and y (L) */
    s->gamma[0] = sint[0] * b0;
    s->gamma[1] = sint[0] * l[0] + sint[1] * l[1];
    s->gamma[2] = sint[2] * b0;
    s->gamma[3] = sint[2] * l[0] + sint[3] * l[1];
    s->h = h;
    s->v_model = s->v_in;
}

static void observer_start(ModelInstance *m) {
    TwinState *s = &m->s.v.x;
    const int reservoir = strcmp(S(measured), "P_r") == 0;
    const double y0 = R(P_meas);
    double q;
    s->c[0] = reservoir ? 1.0 : 0.0;
    s->c[1] = reservoir ? 0.0 : OBSERVER_R_2 / OBSERVER_R_OUT;
    q = reservoir ? y0 / (OBSERVER_R_11 + OBSERVER_R_OUT) : y0 / OBSERVER_R_2;
    s->x[0] = q * (OBSERVER_R_11 + OBSERVER_R_OUT);   /* the steady state explaining y0 */
    s->x[1] = q * OBSERVER_R_OUT;
    s->v_in = 0.0;
    s->h = 0.0;
}

static void observer_step(ModelInstance *m, double q_in, double y, double h) {
    TwinState *s = &m->s.v.x;
    double free_volume = OBSERVER_V0R - s->v_in, x0, x1;
    if (h != s->h || fabs(s->v_in - s->v_model) > OBSERVER_VOLUME_TOLERANCE * free_volume) discretise(m, h);
    x0 = s->phi[0] * s->x[0] + s->phi[1] * s->x[1] + (s->gamma[0] * q_in + s->gamma[1] * y);
    x1 = s->phi[2] * s->x[0] + s->phi[3] * s->x[1] + (s->gamma[2] * q_in + s->gamma[3] * y);
    s->x[0] = x0;
    s->x[1] = x1;
    s->v_in += q_in * h;
}

/* ---- hooks ------------------------------------------------------------------------------ */
fmi2Status cfmu_initialize(ModelInstance *m) {
    const char *names[] = {"gain", "feedforward"};
    const double values[] = {R(gain), R(feedforward)};
    int k;
    if (strcmp(S(mode), "flow") != 0 && strcmp(S(mode), "observer") != 0) {
        cfmu_log(m, fmi2Error, "logStatusError",
                 "flow controller parameter mode must be one of ('flow', 'observer'), got '%s'", S(mode));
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
    m->s.v.x.observer = strcmp(S(mode), "observer") == 0;
    if (m->s.v.x.observer) observer_start(m);
    update(m);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    (void)t;
    update(m);   /* mode 'observer': Q_in from the estimate at the step start ... */
    if (m->s.v.x.observer) {
        observer_step(m, R(Q_in), R(P_meas), h);
        publish_estimate(m);   /* ... held over the step; the estimate is the step end's */
    }
    return fmi2OK;
}

fmi2Status cfmu_inputs_set(ModelInstance *m) {
    if (!m->s.v.x.observer) update(m);   /* mode 'flow' only: direct feedthrough */
    return fmi2OK;
}

/* ---- model exchange: the observer's estimate and displaced volume as states -------------- */
#ifdef CFMU_MODEL_EXCHANGE
fmi2Status cfmu_me_start(ModelInstance *m) {
    const TwinState *s = &m->s.v.x;
    R(P_r_est) = s->observer ? s->x[0] : 0.0;
    R(P_1_est) = s->observer ? s->x[1] : 0.0;
    R(V_in_est) = s->observer ? s->v_in : 0.0;
    return fmi2OK;
}

/* mode 'flow': Q_in from the inputs, the states unused (derivatives 0); mode 'observer':
 * the estimate from the states, Q_in from it, x_hat' = F x_hat + B Q_in + L y (F, B, L
 * those the co-simulation step discretises, at the current displaced volume) */
fmi2Status cfmu_me_evaluate(ModelInstance *m) {
    TwinState *s = &m->s.v.x;
    double f[4], l[2], b0, y = R(P_meas);
    if (!s->observer) {
        update(m);
        R(der_P_r_est) = R(der_P_1_est) = R(der_V_in_est) = 0.0;
        return fmi2OK;
    }
    s->x[0] = R(P_r_est);
    s->x[1] = R(P_1_est);
    s->v_in = R(V_in_est);
    update(m);
    observer_system(m, s->v_in, f, l, &b0);
    R(der_P_r_est) = f[0] * s->x[0] + f[1] * s->x[1] + b0 * R(Q_in) + l[0] * y;
    R(der_P_1_est) = f[2] * s->x[0] + f[3] * s->x[1] + l[1] * y;
    R(der_V_in_est) = R(Q_in);
    return fmi2OK;
}

/* the unclipped Q_in [m^3/s]: where it crosses 0 the clip (no retraction) bends the law */
void cfmu_me_event_indicators(ModelInstance *m, fmi2Real z[]) {
    z[0] = B(allow_retraction) ? 1.0 : R(feedforward) * R(Q_ref) + R(gain) * (R(Q_ref) - R(Q_out_hat));
}

fmi2Status cfmu_me_event(ModelInstance *m, double *next_event_time) { (void)m; *next_event_time = -1.0; return fmi2OK; }

/* pressures in Pa with the reservoir's pressure for a flow of 1e-9 m^3/s as scale; the volume: the
 * observer's reservoir */
void cfmu_me_nominals(ModelInstance *m, fmi2Real nominal[]) {
    double p = 1e-9 * (OBSERVER_R_11 + OBSERVER_R_OUT);
    (void)m;
    nominal[0] = nominal[1] = p > 1.0 ? p : 1.0;
    nominal[2] = OBSERVER_V0R;
}
#endif
