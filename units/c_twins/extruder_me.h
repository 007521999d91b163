/* extruder_me.h: the model-exchange hooks of the extruder twin (cfmu.h's cfmu_me_*), included at the end
 * of extruder.c: they compute with its functions, the ones its co-simulation step uses. */
#ifndef EXTRUDER_ME_H
#define EXTRUDER_ME_H

/* ---- model exchange: the states P_r, P_1, V_in, their derivatives by rhs() -------------- */
#ifdef CFMU_MODEL_EXCHANGE
fmi2Status cfmu_me_start(ModelInstance *m) { (void)m; return fmi2OK; }   /* the states are outputs, set */

fmi2Status cfmu_me_evaluate(ModelInstance *m) {
    Ode o;
    double y[2], f[2];
    if (!isfinite(R(Q_in))) {
        cfmu_log(m, fmi2Error, "logStatusError", "extruder input Q_in must be finite [m3/s], got %g", R(Q_in));
        return fmi2Error;
    }
    if (set_state(m, R(P_r), R(P_1), R(V_in)) != fmi2OK) return fmi2Error;
    o.q_in = R(Q_in); o.v_in0 = R(V_in); o.k1 = R(beta) / volume_v1(m); o.kr0 = 0.0;
    y[0] = R(P_r); y[1] = R(P_1);
    if (!rhs(m, &o, 0.0, y, f, NULL)) return fmi2Error;
    R(der_P_r) = f[0];
    R(der_P_1) = f[1];
    R(der_V_in) = R(Q_in);
    return fmi2OK;
}

/* nonlinear: the yield of nozzle 1's first half (|P_r - P_1| at its yield drop) and of the
 * outlet (|P_1| at the yield drops of nozzle 1's second half and nozzle 2): the flows
 * leave 0 there, a kink of the right-hand side the integrator should not step across.
 * The linear and affine models have none (1). */
void cfmu_me_event_indicators(ModelInstance *m, fmi2Real z[]) {
    const Rheology f = rheology(m);
    if (m->s.v.x.model != EXTRUDER_NONLINEAR) { z[0] = z[1] = 1.0; return; }
    z[0] = fabs(R(P_r) - R(P_1)) - yield_drop(pipe11(m), f.tau0);
    z[1] = fabs(R(P_1)) - (yield_drop(pipe12(m), f.tau0) + yield_drop(pipe2(m), f.tau0));
}

fmi2Status cfmu_me_event(ModelInstance *m, double *next_event_time) { (void)m; *next_event_time = -1.0; return fmi2OK; }

/* the pressures' scale: the steady P_r at the nominal flow; the volume's: the reservoir */
void cfmu_me_nominals(ModelInstance *m, fmi2Real nominal[]) {
    double p_r = 0.0, p_1 = 0.0;
    if (!steady_state(m, R(Q_nominal), &p_r, &p_1) || !(p_r > 1.0)) p_r = 1.0;
    nominal[0] = nominal[1] = p_r;
    nominal[2] = R(V0r);
}
#endif

#endif
