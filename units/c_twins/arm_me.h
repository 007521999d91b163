/* arm_me.h: the model-exchange hooks of the arm twin (cfmu.h's cfmu_me_*), included at the end
 * of arm.c: they compute with its functions, the ones its co-simulation step uses. */
#ifndef ARM_ME_H
#define ARM_ME_H

/* ---- model exchange ---------------------------------------------------------------------
 * States theta1..d6 (the outputs), their rates qd1..qd6 and the dynamic wrist's wrist7..9
 * and their rates (unused, derivatives 0, with the quasi-static wrist). The rigid joints'
 * accelerations are closed_loop_acceleration, the right-hand side the co-simulation RK4
 * integrates; the quasi-static wrist is K (theta - theta_cmd) = tau_dis at the current
 * time (tau_dis an input: theta7..9 and the tip pose feed through from it and from
 * theta7..9_cmd); the dynamic wrist J theta'' + b theta' + K (theta - theta_cmd) = tau_dis.
 * Six event indicators, 1 - |tau_i| / tau_max_i of the unclipped computed torque: the
 * saturation's onset and end are state events (the right-hand side bends there; the
 * outputs saturated and saturated_joints change at them). */
#ifdef CFMU_MODEL_EXCHANGE
static const int ME_RATE[N] = {V_qd1, V_qd2, V_qd3, V_qd4, V_qd5, V_qd6};
static const int ME_RATE_DER[N] = {V_der_qd1, V_der_qd2, V_der_qd3, V_der_qd4, V_der_qd5, V_der_qd6};
static const int ME_JOINT[N] = {V_theta1, V_theta2, V_theta3, V_theta4, V_theta5, V_d6};
static const int ME_JOINT_DER[N] = {V_der_theta1, V_der_theta2, V_der_theta3, V_der_theta4, V_der_theta5, V_der_d6};
static const int ME_WRIST[3] = {V_wrist7, V_wrist8, V_wrist9};
static const int ME_WRIST_RATE[3] = {V_wrist7_rate, V_wrist8_rate, V_wrist9_rate};
static const int ME_WRIST_DER[3] = {V_der_wrist7, V_der_wrist8, V_der_wrist9};
static const int ME_WRIST_RATE_DER[3] = {V_der_wrist7_rate, V_der_wrist8_rate, V_der_wrist9_rate};

fmi2Status cfmu_me_start(ModelInstance *m) {
    const TwinState *s = &m->s.v.x;
    int i;
    for (i = 0; i < N; i++) m->s.v.r[ME_RATE[i]] = s->x[N + i];
    for (i = 0; i < 3; i++) {
        m->s.v.r[ME_WRIST[i]] = s->wrist[i];
        m->s.v.r[ME_WRIST_RATE[i]] = s->wrist_rate[i];
    }
    return fmi2OK;
}

/* the reference (position, rate, acceleration) of the rigid joints now, and a_ref */
static void me_reference(ModelInstance *m, const TwinState *s, double cmd[3 * N], double a_ref[N]) {
    int i;
    rigid_cmd(m, cmd);
    for (i = 0; i < N; i++)
        a_ref[i] = cmd[2 * N + i] + s->kd * (cmd[N + i] - s->x[N + i]) + s->kp * (cmd[i] - s->x[i]);
}

fmi2Status cfmu_me_evaluate(ModelInstance *m) {
    TwinState *s = &m->s.v.x;
    const double cmds[3] = {R(theta7_cmd), R(theta8_cmd), R(theta9_cmd)};
    const double taus[3] = {0.0, R(tau_dis8), R(tau_dis9)};
    double cmd[3 * N], qdd[N];
    int i;
    for (i = 0; i < N; i++) {
        s->x[i] = m->s.v.r[ME_JOINT[i]];
        s->x[N + i] = m->s.v.r[ME_RATE[i]];
    }
    rigid_cmd(m, cmd);
    closed_loop_acceleration(s, s->x, s->x + N, cmd, cmd + N, cmd + 2 * N, qdd);
    for (i = 0; i < N; i++) {
        m->s.v.r[ME_JOINT_DER[i]] = s->x[N + i];
        m->s.v.r[ME_RATE_DER[i]] = qdd[i];
    }
    for (i = 0; i < 3; i++) {
        const double k = s->stiffness[i];
        if (s->dynamic_wrist) {
            double th = m->s.v.r[ME_WRIST[i]], om = m->s.v.r[ME_WRIST_RATE[i]];
            s->wrist[i] = th;
            s->wrist_rate[i] = om;
            m->s.v.r[ME_WRIST_DER[i]] = om;
            m->s.v.r[ME_WRIST_RATE_DER[i]] = (taus[i] - R(wrist_damping) * om - k * (th - cmds[i])) / R(wrist_inertia);
        } else {
            s->wrist[i] = cmds[i] + taus[i] / k;
            m->s.v.r[ME_WRIST_DER[i]] = m->s.v.r[ME_WRIST_RATE_DER[i]] = 0.0;
        }
    }
    publish(m);
    return fmi2OK;
}

void cfmu_me_event_indicators(ModelInstance *m, fmi2Real z[]) {
    const TwinState *s = &m->s.v.x;
    double cmd[3 * N], a_ref[N], tau[N], f[N];
    int i;
    me_reference(m, s, cmd, a_ref);
    unclipped_torque(s->x, s->x + N, a_ref, tau, f);
    for (i = 0; i < N; i++) z[i] = 1.0 - fabs(tau[i]) * ARM_INV_TAU_MAX[i];
}

fmi2Status cfmu_me_event(ModelInstance *m, double *next_event_time) {
    const TwinState *s = &m->s.v.x;
    double cmd[3 * N], a_ref[N];
    me_reference(m, s, cmd, a_ref);
    I(saturated_joints) = saturation_mask(s->x, s->x + N, a_ref);
    I(saturated) = I(saturated_joints) != 0;
    *next_event_time = -1.0;
    return fmi2OK;
}

void cfmu_me_nominals(ModelInstance *m, fmi2Real nominal[]) {
    int i;
    (void)m;
    for (i = 0; i < CFMU_N_STATES; i++) nominal[i] = 1.0;
}
#endif

#endif
