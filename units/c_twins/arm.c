/* Arm unit in C, the same dynamics as units/arm_fmu.py with units/arm_dynamics.py
 * (paper Sec. II-A):
 *
 * theta1..theta5, d6 rigid and geared, Euler-Lagrange
 *     (D(q) + G^2 I_rot) q'' + c(q, q') + g(q) + F_c tanh(q'/v_s) + F_v q' = tau,
 * under the saturated computed-torque controller
 *     a_ref = qdd_cmd + K_d (qd_cmd - q') + K_p (q_cmd - q),  tau = clip(RNEA(a_ref) + f, +-tau_max);
 * theta7..theta9 cable springs, K (theta - theta_cmd) = tau_dis (or the optional dynamic
 * wrist J theta'' + b theta' + K (theta - theta_cmd) = tau_dis, exact over a step).
 *
 * Rigid-body terms: the Python unit uses pinocchio; here recursive Newton-Euler (Craig's
 * outward/inward recursions on the modified D-H chain, armature G^2 I_rot on the
 * diagonal as pinocchio's model.armature), the joint-space inertia matrix as the RNEA
 * of unit accelerations (no velocity, no gravity), and the forward dynamics as its
 * Cholesky solve (pinocchio's ABA computes the same M^-1 (tau - c - g - f)). Joint
 * placements, link inertials, drive data and the tool frame are generated from the
 * Python parameter modules (arm_params.h).
 *
 * Integration over a step, as step_closed_loop: while the torque stays inside its
 * limits at both ends of the step the tracking error is advanced exactly by the 2x2
 * matrix exponential of e'' + K_d e' + K_p e = 0 (here in closed form; scipy's expm in
 * Python) relative to the command extrapolated with its rate, acceleration and (with
 * derivative_estimate) the jerk estimated from the last two qdd_cmd; otherwise the step
 * is redone by RK4 on the saturated dynamics, with auto_substeps' number of substeps.
 *
 * Saturation report, as the Python unit: the outputs saturated and saturated_joints (bit
 * mask, theta1 = 1 ... d6 = 32) come from the limit checks that pick the method (the
 * start check, and for a redone step the start and the end of the RK4 step; the rk4
 * integrator checks both ends of every step) and, at initialisation, from the check of
 * the commanded pose at rest; each onset is logged as an fmi2Warning.
 *
 * Units: SI (rad, m, s, N m, N, kg).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cfmu.h"
#include "arm_params.h"

#define N ARM_N_RIGID

/* ---- small linear algebra -------------------------------------------------------------- */
static void cross(const double a[3], const double b[3], double c[3]) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}
static void mat_vec(const double r[9], const double v[3], double out[3]) {
    int i;
    for (i = 0; i < 3; i++) out[i] = r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2];
}
static void mat_t_vec(const double r[9], const double v[3], double out[3]) {
    int i;
    for (i = 0; i < 3; i++) out[i] = r[i] * v[0] + r[3 + i] * v[1] + r[6 + i] * v[2];
}
static void mat_mat(const double a[9], const double b[9], double c[9]) {
    int i, j;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

/* frame of row i relative to its parent: placement, then Rz(q) or Tz(q) */
static void joint_frame(int i, double q, double r[9], double p[3]) {
    const double *rp = ARM_PLACEMENT_R + 9 * i, *pp = ARM_PLACEMENT_P + 3 * i;
    int k;
    if (ARM_JOINT_IS_PRISMATIC[i] != 0.0) {
        memcpy(r, rp, 9 * sizeof(double));
        for (k = 0; k < 3; k++) p[k] = pp[k] + rp[3 * k + 2] * q;
    } else {
        double c = cos(q), s = sin(q);
        for (k = 0; k < 3; k++) {
            r[3 * k] = rp[3 * k] * c + rp[3 * k + 1] * s;
            r[3 * k + 1] = rp[3 * k + 1] * c - rp[3 * k] * s;
            r[3 * k + 2] = rp[3 * k + 2];
        }
        memcpy(p, pp, 3 * sizeof(double));
    }
}

/* ---- rigid-body dynamics of theta1..d6 -------------------------------------------------- */
/* tau = (D + G^2 I_rot) qdd + c(q, qd) + [gravity] g(q) */
static void rnea(const double q[N], const double qd[N], const double qdd[N], int with_gravity, double tau[N]) {
    double r[N][9], p[N][3], w[3] = {0, 0, 0}, dw[3] = {0, 0, 0}, a[3], force[N][3], torque[N][3];
    double f[3] = {0, 0, 0}, n[3] = {0, 0, 0};
    int i, k;
    for (k = 0; k < 3; k++) a[k] = with_gravity ? -ARM_GRAVITY_VECTOR[k] : 0.0;
    for (i = 0; i < N; i++) {
        double wp[3], dwp[3], t1[3], t2[3], t3[3], ap[3], zq[3] = {0.0, 0.0, qd[i]}, ac[3], iw[3], idw[3];
        const double *c = ARM_LINK_COM + 3 * i, *inertia = ARM_LINK_INERTIA + 9 * i;
        joint_frame(i, q[i], r[i], p[i]);
        mat_t_vec(r[i], w, wp);
        mat_t_vec(r[i], dw, dwp);
        cross(dw, p[i], t1);
        cross(w, p[i], t2);
        cross(w, t2, t3);
        for (k = 0; k < 3; k++) t1[k] = a[k] + t1[k] + t3[k];
        mat_t_vec(r[i], t1, ap);
        if (ARM_JOINT_IS_PRISMATIC[i] != 0.0) {
            double cz[3];
            for (k = 0; k < 3; k++) { w[k] = wp[k]; dw[k] = dwp[k]; }
            cross(w, zq, cz);
            for (k = 0; k < 3; k++) a[k] = ap[k] + 2.0 * cz[k];
            a[2] += qdd[i];
        } else {
            double cz[3];
            cross(wp, zq, cz);
            for (k = 0; k < 3; k++) { w[k] = wp[k]; dw[k] = dwp[k] + cz[k]; a[k] = ap[k]; }
            w[2] += qd[i];
            dw[2] += qdd[i];
        }
        cross(dw, c, t1);
        cross(w, c, t2);
        cross(w, t2, t3);
        for (k = 0; k < 3; k++) ac[k] = a[k] + t1[k] + t3[k];
        for (k = 0; k < 3; k++) force[i][k] = ARM_LINK_MASS[i] * ac[k];
        mat_vec(inertia, w, iw);
        mat_vec(inertia, dw, idw);
        cross(w, iw, t1);
        for (k = 0; k < 3; k++) torque[i][k] = idw[k] + t1[k];
    }
    for (i = N - 1; i >= 0; i--) {
        double fc[3], nc[3], t1[3], t2[3];
        const double *c = ARM_LINK_COM + 3 * i;
        if (i + 1 < N) {
            mat_vec(r[i + 1], f, fc);
            mat_vec(r[i + 1], n, nc);
            cross(p[i + 1], fc, t2);
        } else {
            for (k = 0; k < 3; k++) fc[k] = nc[k] = t2[k] = 0.0;
        }
        cross(c, force[i], t1);
        for (k = 0; k < 3; k++) {
            f[k] = force[i][k] + fc[k];
            n[k] = torque[i][k] + nc[k] + t1[k] + t2[k];
        }
        tau[i] = (ARM_JOINT_IS_PRISMATIC[i] != 0.0 ? f[2] : n[2]) + ARM_ARMATURE[i] * qdd[i];
    }
}

/* (D + G^2 I_rot)(q), row-major */
static void mass_matrix(const double q[N], double m[N * N]) {
    const double zero[N] = {0};
    int i, j;
    for (j = 0; j < N; j++) {
        double e[N] = {0}, col[N];
        e[j] = 1.0;
        rnea(q, zero, e, 0, col);
        for (i = 0; i < N; i++) m[N * i + j] = col[i];
    }
}

/* qdd = (D + G^2 I_rot)^-1 (tau - c - g): Cholesky of the inertia matrix */
static void forward_dynamics(const double q[N], const double qd[N], const double tau[N], double qdd[N]) {
    const double zero[N] = {0};
    double m[N * N], l[N * N] = {0}, bias[N], y[N];
    int i, j, k;
    mass_matrix(q, m);
    rnea(q, qd, zero, 1, bias);
    for (j = 0; j < N; j++) {
        double s = m[N * j + j];
        for (k = 0; k < j; k++) s -= l[N * j + k] * l[N * j + k];
        l[N * j + j] = sqrt(s);
        for (i = j + 1; i < N; i++) {
            double t = m[N * i + j];
            for (k = 0; k < j; k++) t -= l[N * i + k] * l[N * j + k];
            l[N * i + j] = t / l[N * j + j];
        }
    }
    for (i = 0; i < N; i++) {
        double s = tau[i] - bias[i];
        for (k = 0; k < i; k++) s -= l[N * i + k] * y[k];
        y[i] = s / l[N * i + i];
    }
    for (i = N - 1; i >= 0; i--) {
        double s = y[i];
        for (k = i + 1; k < N; k++) s -= l[N * k + i] * qdd[k];
        qdd[i] = s / l[N * i + i];
    }
}

static void friction(const double qd[N], double f[N]) {
    int i;
    for (i = 0; i < N; i++) f[i] = ARM_COULOMB[i] * tanh(qd[i] * ARM_INV_V_SCALE[i]) + ARM_VISCOUS[i] * qd[i];
}

/* unclipped computed torque for a_ref and the friction in it */
static void unclipped_torque(const double q[N], const double qd[N], const double a_ref[N], double tau[N], double f[N]) {
    int i;
    rnea(q, qd, a_ref, 1, tau);
    friction(qd, f);
    for (i = 0; i < N; i++) tau[i] = tau[i] + f[i];
}

/* joints whose computed torque for a_ref exceeds its limit, bit i (2^i) for joint i + 1 in
 * chain order (theta1 = 1, ..., d6 = 32); 0 = none (saturation_mask in Python) */
static int saturation_mask(const double q[N], const double qd[N], const double a_ref[N]) {
    double tau[N], f[N];
    int i, mask = 0;
    unclipped_torque(q, qd, a_ref, tau, f);
    for (i = 0; i < N; i++) {
        double ratio = tau[i] * ARM_INV_TAU_MAX[i];
        if (ratio > 1.0 || ratio < -1.0) mask |= 1 << i;
    }
    return mask;
}

static void closed_loop_acceleration(const TwinState *s, const double q[N], const double qd[N], const double qr[N],
                                     const double vr[N], const double ar[N], double out[N]) {
    double a_ref[N], tau[N], f[N];
    int i, saturated = 0;
    for (i = 0; i < N; i++) a_ref[i] = ar[i] + s->kd * (vr[i] - qd[i]) + s->kp * (qr[i] - q[i]);
    unclipped_torque(q, qd, a_ref, tau, f);
    for (i = 0; i < N; i++) if (fabs(tau[i]) > ARM_TAU_MAX[i]) saturated = 1;
    if (!saturated) { memcpy(out, a_ref, sizeof a_ref); return; }
    for (i = 0; i < N; i++) {
        double clipped = tau[i] < -ARM_TAU_MAX[i] ? -ARM_TAU_MAX[i] : (tau[i] > ARM_TAU_MAX[i] ? ARM_TAU_MAX[i] : tau[i]);
        tau[i] = clipped - f[i];
    }
    forward_dynamics(q, qd, tau, out);
}

/* RK4 on the saturated closed loop over h with the extrapolated reference */
static void rk4_step(const TwinState *s, double x[2 * N], const double cmd[3 * N], double h, int substeps,
                     const double jerk[N]) {
    const double dt = h / substeps, half = 0.5 * dt;
    const double *qc = cmd, *vc = cmd + N, *ac = cmd + 2 * N;
    double q[N], qd[N];
    int k, i;
    memcpy(q, x, sizeof q);
    memcpy(qd, x + N, sizeof qd);
    for (k = 0; k < substeps; k++) {
        double st = k * dt, times[3], r[3][N], v[3][N], a[3][N], a1[N], a2[N], a3[N], a4[N];
        double v2[N], v3[N], v4[N], tmp[N];
        int m;
        times[0] = st; times[1] = st + half; times[2] = st + dt;
        for (m = 0; m < 3; m++) {
            double u = times[m];
            for (i = 0; i < N; i++) {
                r[m][i] = qc[i] + (vc[i] + (0.5 * ac[i] + jerk[i] * (u / 6.0)) * u) * u;
                v[m][i] = vc[i] + (ac[i] + 0.5 * u * jerk[i]) * u;
                a[m][i] = ac[i] + u * jerk[i];
            }
        }
        closed_loop_acceleration(s, q, qd, r[0], v[0], a[0], a1);
        for (i = 0; i < N; i++) v2[i] = qd[i] + half * a1[i];
        for (i = 0; i < N; i++) tmp[i] = q[i] + half * qd[i];
        closed_loop_acceleration(s, tmp, v2, r[1], v[1], a[1], a2);
        for (i = 0; i < N; i++) v3[i] = qd[i] + half * a2[i];
        for (i = 0; i < N; i++) tmp[i] = q[i] + half * v2[i];
        closed_loop_acceleration(s, tmp, v3, r[1], v[1], a[1], a3);
        for (i = 0; i < N; i++) v4[i] = qd[i] + dt * a3[i];
        for (i = 0; i < N; i++) tmp[i] = q[i] + dt * v3[i];
        closed_loop_acceleration(s, tmp, v4, r[2], v[2], a[2], a4);
        for (i = 0; i < N; i++) {
            q[i] = q[i] + (dt / 6.0) * (qd[i] + 2.0 * (v2[i] + v3[i]) + v4[i]);
            qd[i] = qd[i] + (dt / 6.0) * (a1[i] + 2.0 * (a2[i] + a3[i]) + a4[i]);
        }
    }
    memcpy(x, q, sizeof q);
    memcpy(x + N, qd, sizeof qd);
}

/* saturation_mask at the start of a step: state x, command cmd */
static int start_saturation_mask(const TwinState *s, const double x[2 * N], const double cmd[3 * N]) {
    double a_ref[N];
    int i;
    for (i = 0; i < N; i++) a_ref[i] = cmd[2 * N + i] - (s->kp * (x[i] - cmd[i]) + s->kd * (x[N + i] - cmd[N + i]));
    return saturation_mask(x, x + N, a_ref);
}

/* saturation_mask at the end of a step: state x1, the step start's command cmd
 * extrapolated over h (with the jerk if has_jerk) */
static int end_saturation_mask(const TwinState *s, const double x1[2 * N], const double cmd[3 * N], double h,
                               const double jerk[N], int has_jerk) {
    const double *qdd = cmd + 2 * N;
    double a_ref[N];
    int i;
    for (i = 0; i < N; i++) {
        double r = cmd[i] + h * cmd[N + i] + 0.5 * h * h * qdd[i], v = cmd[N + i] + h * qdd[i], a = qdd[i];
        if (has_jerk) {
            r += (h * h * h / 6.0) * jerk[i];
            v += (0.5 * h * h) * jerk[i];
            a = qdd[i] + h * jerk[i];
        }
        a_ref[i] = a - (s->kp * (x1[i] - r) + s->kd * (x1[N + i] - v));
    }
    return saturation_mask(x1, x1 + N, a_ref);
}

/* step_closed_loop: exact while unsaturated at both ends, else RK4 from the start.
 * Returns the saturation mask of the start check or, for a redone step, of the start
 * and the end of the RK4 step (0 while the exact step runs). */
static int step_closed_loop(TwinState *s, const double cmd[3 * N], double h, const double jerk[N], int has_jerk) {
    const double *qdd = cmd + 2 * N;
    double err[2 * N], a_ref[N], x1[2 * N], qdd_end[N];
    int i, mask;
    for (i = 0; i < 2 * N; i++) err[i] = s->x[i] - cmd[i];
    for (i = 0; i < N; i++) a_ref[i] = qdd[i] - (s->kp * err[i] + s->kd * err[N + i]);
    mask = saturation_mask(s->x, s->x + N, a_ref);
    if (!mask) {
        for (i = 0; i < N; i++) {
            double e = err[i], ed = err[N + i];
            err[i] = s->phi[0] * e + s->phi[1] * ed;
            err[N + i] = s->phi[2] * e + s->phi[3] * ed;
        }
        for (i = 0; i < N; i++) {
            x1[i] = (cmd[i] + h * cmd[N + i] + 0.5 * h * h * qdd[i]) + err[i];
            x1[N + i] = (cmd[N + i] + h * qdd[i]) + err[N + i];
            qdd_end[i] = qdd[i];
        }
        if (has_jerk) {
            for (i = 0; i < N; i++) {
                x1[i] += (h * h * h / 6.0) * jerk[i];
                x1[N + i] += (0.5 * h * h) * jerk[i];
                qdd_end[i] = qdd[i] + h * jerk[i];
            }
        }
        for (i = 0; i < N; i++) a_ref[i] = qdd_end[i] - (s->kp * err[i] + s->kd * err[N + i]);
        if (!saturation_mask(x1, x1 + N, a_ref)) {
            memcpy(s->x, x1, sizeof x1);
            return 0;
        }
    }
    rk4_step(s, s->x, cmd, h, s->n_sub, jerk);
    return mask | end_saturation_mask(s, s->x, cmd, h, jerk, has_jerk);
}

/* expm([[a, b], [c, d]]) in closed form (row-major out) */
static void expm2(double a, double b, double c, double d, double out[4]) {
    double sh = 0.5 * (a + d), na = a - sh, nd = d - sh, delta = na * na + b * c, ch, sinhc, e = exp(sh);
    if (fabs(delta) < 1e-8) {
        ch = 1.0 + delta / 2.0 + delta * delta / 24.0;
        sinhc = 1.0 + delta / 6.0 + delta * delta / 120.0;
    } else if (delta > 0.0) {
        double r = sqrt(delta);
        ch = cosh(r);
        sinhc = sinh(r) / r;
    } else {
        double r = sqrt(-delta);
        ch = cos(r);
        sinhc = sin(r) / r;
    }
    out[0] = e * (ch + sinhc * na);
    out[1] = e * (sinhc * b);
    out[2] = e * (sinhc * c);
    out[3] = e * (ch + sinhc * nd);
}

static double fastest_pole(double omega, double zeta) {
    return zeta > 1.0 ? omega * (zeta + sqrt(zeta * zeta - 1.0)) : omega;
}

static void prepare(ModelInstance *m, TwinState *s, double h) {
    int i;
    s->h = h;
    expm2(0.0 * h, 1.0 * h, -s->kp * h, -s->kd * h, s->phi);
    if (I(substeps) > 0) {
        s->n_sub = I(substeps);
    } else {
        double mm[N * N], lam = fastest_pole(R(ctrl_omega), R(ctrl_zeta)), n;
        mass_matrix(s->x, mm);
        for (i = 0; i < N; i++) {
            double slope = (ARM_VISCOUS[i] + ARM_COULOMB[i] / ARM_V_SCALE[i]) / mm[N * i + i];
            if (slope > lam) lam = slope;
        }
        n = ceil(h * lam / 1.0);
        s->n_sub = n < 1.0 ? 1 : (int)n;
    }
    if (s->dynamic_wrist) {
        for (i = 0; i < 3; i++)
            expm2(0.0 * h, 1.0 * h, -s->stiffness[i] / R(wrist_inertia) * h, -R(wrist_damping) / R(wrist_inertia) * h,
                  s->wrist_phi[i]);
    }
}

/* ---- outputs ---------------------------------------------------------------------------- */
static void publish(ModelInstance *m) {
    static const int joints[9] = {V_theta1, V_theta2, V_theta3, V_theta4, V_theta5, V_d6, V_theta7, V_theta8, V_theta9};
    static const int rot[9] = {V_R11, V_R12, V_R13, V_R21, V_R22, V_R23, V_R31, V_R32, V_R33};
    const TwinState *s = &m->s.v.x;
    double q[9], r[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, p[3] = {0, 0, 0}, tip_r[9], tip_p[3], t[3];
    int i, k;
    for (i = 0; i < N; i++) q[i] = s->x[i];
    for (i = 0; i < 3; i++) q[N + i] = s->wrist[i];
    for (i = 0; i < ARM_N_JOINTS; i++) {
        double rj[9], pj[3], rn[9];
        joint_frame(i, q[i], rj, pj);
        mat_vec(r, pj, t);
        for (k = 0; k < 3; k++) p[k] = p[k] + t[k];
        mat_mat(r, rj, rn);
        memcpy(r, rn, sizeof rn);
    }
    mat_vec(r, ARM_TOOL_P, t);
    for (k = 0; k < 3; k++) tip_p[k] = p[k] + t[k];
    mat_mat(r, ARM_TOOL_R, tip_r);
    for (i = 0; i < 9; i++) { m->s.v.r[joints[i]] = q[i]; m->s.v.r[rot[i]] = tip_r[i]; }
    R(x_tip) = tip_p[0]; R(y_tip) = tip_p[1]; R(z_tip) = tip_p[2];
}

static void rigid_cmd(ModelInstance *m, double cmd[3 * N]) {
    const double values[3 * N] = {
        R(theta1_cmd), R(theta2_cmd), R(theta3_cmd), R(theta4_cmd), R(theta5_cmd), R(d6_cmd),
        R(theta1_dot_cmd), R(theta2_dot_cmd), R(theta3_dot_cmd), R(theta4_dot_cmd), R(theta5_dot_cmd), R(d6_dot_cmd),
        R(theta1_ddot_cmd), R(theta2_ddot_cmd), R(theta3_ddot_cmd), R(theta4_ddot_cmd), R(theta5_ddot_cmd),
        R(d6_ddot_cmd)};
    memcpy(cmd, values, sizeof values);
}

/* ---- saturation report ----------------------------------------------------------------- */
/* The step from t to t + h ends with mask (0 = unsaturated): set the outputs saturated,
 * saturated_joints and log each onset (0 -> 1) as a warning naming the joints, their
 * torque demand at the step start (state x0, command cmd) and the time, up to
 * ARM_MAX_SATURATION_WARNINGS per instance (as units/arm_fmu.py). */
static void report_saturation(ModelInstance *m, TwinState *s, double t, double h, int mask, const double x0[2 * N],
                              const double cmd[3 * N]) {
    static const char *names[N] = {"theta1", "theta2", "theta3", "theta4", "theta5", "d6"};
    if (mask && !s->was_saturated && ++s->saturation_onsets <= ARM_MAX_SATURATION_WARNINGS) {
        double a_ref[N], demand[N], f[N];
        char joints[700];
        size_t used = 0;
        int i;
        for (i = 0; i < N; i++)
            a_ref[i] = cmd[2 * N + i] + s->kd * (cmd[N + i] - x0[N + i]) + s->kp * (cmd[i] - x0[i]);
        unclipped_torque(x0, x0 + N, a_ref, demand, f);
        joints[0] = '\0';
        for (i = 0; i < N; i++) {
            if (!(mask >> i & 1)) continue;
            used += (size_t)snprintf(joints + used, sizeof joints - used,
                                     "%s%s (demand %.4g %s at the step start, limit %.4g)", used ? ", " : "",
                                     names[i], demand[i], i == ARM_PRISMATIC ? "N" : "N.m", ARM_TAU_MAX[i]);
            if (used >= sizeof joints) break;
        }
        cfmu_log(m, fmi2Warning, "logStatusWarning",
                 "arm: torque saturation from t = %.6g s (step to %.6g s) on %s: the controller cannot follow the "
                 "command within the effort limits, the arm moves under the limited torque (pose it cannot hold "
                 "against gravity, or too fast a command).%s", t, t + h, joints,
                 s->saturation_onsets == ARM_MAX_SATURATION_WARNINGS
                     ? " Further onsets are not logged (see the output saturated)." : "");
    }
    s->was_saturated = mask != 0;
    I(saturated) = mask != 0;
    I(saturated_joints) = mask;
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    TwinState *s = &m->s.v.x;
    const char *positive[] = {"K", "ctrl_omega", "ctrl_zeta"};
    const double pv[] = {R(K), R(ctrl_omega), R(ctrl_zeta)};
    const char *nonneg[] = {"K7", "K8", "K9", "wrist_inertia", "wrist_damping"};
    const double nv[] = {R(K7), R(K8), R(K9), R(wrist_inertia), R(wrist_damping)};
    const double ks[3] = {R(K7), R(K8), R(K9)}, cmds[3] = {R(theta7_cmd), R(theta8_cmd), R(theta9_cmd)};
    const double taus[3] = {0.0, R(tau_dis8), R(tau_dis9)};
    double cmd[3 * N], a_ref[N];
    int i;
    for (i = 0; i < 3; i++) {
        if (!(pv[i] > 0.0)) {
            cfmu_log(m, fmi2Error, "logStatusError", "arm parameter %s = %g must be > 0", positive[i], pv[i]);
            return fmi2Error;
        }
    }
    for (i = 0; i < 5; i++) {
        if (nv[i] < 0.0) {
            cfmu_log(m, fmi2Error, "logStatusError", "arm parameter %s = %g must be >= 0", nonneg[i], nv[i]);
            return fmi2Error;
        }
    }
    if (strcmp(S(integrator), "exact") != 0 && strcmp(S(integrator), "rk4") != 0) {
        cfmu_log(m, fmi2Error, "logStatusError", "arm parameter integrator = '%s' must be 'exact' or 'rk4'",
                 S(integrator));
        return fmi2Error;
    }
    if (I(derivative_estimate) != 0 && I(derivative_estimate) != 1) {
        cfmu_log(m, fmi2Error, "logStatusError", "arm parameter derivative_estimate = %d must be 0 or 1",
                 (int)I(derivative_estimate));
        return fmi2Error;
    }
    if (I(substeps) < 0) {
        cfmu_log(m, fmi2Error, "logStatusError", "arm parameter substeps = %d must be >= 0 (0 = automatic)",
                 (int)I(substeps));
        return fmi2Error;
    }
    memset(s, 0, sizeof *s);
    s->kp = R(ctrl_omega) * R(ctrl_omega);
    s->kd = 2.0 * R(ctrl_zeta) * R(ctrl_omega);
    s->rk4_only = strcmp(S(integrator), "rk4") == 0;
    s->dynamic_wrist = R(wrist_inertia) > 0.0;
    for (i = 0; i < 3; i++) s->stiffness[i] = ks[i] != 0.0 ? ks[i] : R(K);
    rigid_cmd(m, cmd);
    for (i = 0; i < N; i++) { s->x[i] = cmd[i]; s->x[N + i] = 0.0; }
    /* at rest at the commanded pose: can the controller hold it (and start its motion)?
     * The first step logs a saturation present from the start. */
    for (i = 0; i < N; i++) a_ref[i] = cmd[2 * N + i] + s->kd * cmd[N + i];
    I(saturated_joints) = saturation_mask(s->x, s->x + N, a_ref);
    I(saturated) = I(saturated_joints) != 0;
    for (i = 0; i < 3; i++) {
        if (!(s->stiffness[i] > 0.0)) {
            cfmu_log(m, fmi2Error, "logStatusError", "wrist spring constant K %g N m/rad must be > 0", s->stiffness[i]);
            return fmi2Error;
        }
        s->wrist[i] = cmds[i] + taus[i] / s->stiffness[i];
        s->wrist_rate[i] = 0.0;
    }
    publish(m);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    TwinState *s = &m->s.v.x;
    const double cmds[3] = {R(theta7_cmd), R(theta8_cmd), R(theta9_cmd)};
    const double rates[3] = {R(theta7_dot_cmd), R(theta8_dot_cmd), R(theta9_dot_cmd)};
    const double taus[3] = {0.0, R(tau_dis8), R(tau_dis9)};
    double cmd[3 * N], jerk[N] = {0}, wrist_acc[3] = {0.0, 0.0, 0.0}, x0[2 * N];
    int i, has_jerk = 0, mask;
    if (h != s->h) prepare(m, s, h);
    rigid_cmd(m, cmd);
    if (I(derivative_estimate)) {
        const double *qdd = cmd + 2 * N;
        if (s->has_last && t > s->last_t) {
            double dt = t - s->last_t;
            for (i = 0; i < N; i++) jerk[i] = (qdd[i] - s->last_qdd[i]) / dt;
            for (i = 0; i < 3; i++) wrist_acc[i] = (rates[i] - s->last_rates[i]) / dt;
            has_jerk = 1;
        }
        s->has_last = 1;
        s->last_t = t;
        memcpy(s->last_qdd, qdd, sizeof s->last_qdd);
        memcpy(s->last_rates, rates, sizeof s->last_rates);
    }
    memcpy(x0, s->x, sizeof x0);
    if (s->rk4_only) {
        mask = start_saturation_mask(s, s->x, cmd);
        rk4_step(s, s->x, cmd, h, s->n_sub, jerk);
        mask |= end_saturation_mask(s, s->x, cmd, h, jerk, has_jerk);
    } else {
        mask = step_closed_loop(s, cmd, h, jerk, has_jerk);
    }
    report_saturation(m, s, t, h, mask, x0, cmd);
    for (i = 0; i < 3; i++) {
        const double k = s->stiffness[i];
        if (!s->dynamic_wrist) {
            s->wrist[i] = cmds[i] + (rates[i] + 0.5 * wrist_acc[i] * h) * h + taus[i] / k;
        } else {
            const double *phi = s->wrist_phi[i];
            double lag = R(wrist_damping) / k * rates[i], start = cmds[i] + taus[i] / k - lag;
            double x = s->wrist[i] - start, v = s->wrist_rate[i] - rates[i];
            s->wrist[i] = start + rates[i] * h + phi[0] * x + phi[1] * v;
            s->wrist_rate[i] = rates[i] + phi[2] * x + phi[3] * v;
        }
    }
    publish(m);
    return fmi2OK;
}

#include "arm_me.h"  /* model exchange: the same functions, another interface */
