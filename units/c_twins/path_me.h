/* path_me.h: the model-exchange hooks of the path twin (cfmu.h's cfmu_me_*), included at the end
 * of path.c: they compute with its functions, the ones its co-simulation step uses. */
#ifndef PATH_ME_H
#define PATH_ME_H

/* ---- model exchange: outputs from time; Q_ref's jumps and the end of the motion are time
 * events (their values change in event mode only, so an integrator sees each piece whole) */
#ifdef CFMU_MODEL_EXCHANGE
static const Plan *plan_of(ModelInstance *m) {
    PathKey key = key_of(m);
    const Plan *p = find_plan(&key);
    if (!p) cfmu_log(m, fmi2Error, "logStatusError", "path: no plan for the parameters (not initialised)");
    return p;
}

fmi2Status cfmu_me_start(ModelInstance *m) {
    m->s.v.x.flow_index = 0;
    m->s.v.x.done = 0;
    return fmi2OK;
}

fmi2Status cfmu_me_evaluate(ModelInstance *m) {
    const Plan *p = plan_of(m);
    if (!p) return fmi2Error;
    trajectory_outputs(m, p, m->s.time, m->s.v.x.done);
    flow_outputs(m, p, m->s.v.x.flow_index, m->s.v.x.done);
    return fmi2OK;
}

void cfmu_me_event_indicators(ModelInstance *m, fmi2Real z[]) { (void)m; (void)z; }

fmi2Status cfmu_me_event(ModelInstance *m, double *next_event_time) {
    const Plan *p = plan_of(m);
    const double t = m->s.time;
    long index;
    if (!p) return fmi2Error;
    index = flow_index(p, t);
    m->s.v.x.flow_index = index;
    m->s.v.x.done = t >= p->duration;
    *next_event_time = index < p->njumps ? p->jump_times[index] : -1.0;
    if (!m->s.v.x.done && (*next_event_time < 0.0 || p->duration < *next_event_time)) *next_event_time = p->duration;
    return fmi2OK;
}

void cfmu_me_nominals(ModelInstance *m, fmi2Real nominal[]) { (void)m; (void)nominal; }
#endif

#endif
