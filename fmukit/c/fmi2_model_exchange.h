/* fmi2_model_exchange.h: the FMI 2.0 model-exchange functions of the generic slave, included
 * by fmi2_slave.c when cfmu_vars.h defines CFMU_MODEL_EXCHANGE (the model description has
 * <ModelExchange>): event and continuous-time modes, time and states, derivatives, event
 * indicators, discrete-state updates, on the model's cfmu_me_* hooks (cfmu.h). Uses the
 * slave's allowed(), fail(), ME_REFRESH (fmi2_slave.c, cfmu_slave.h). */
#ifndef FMI2_MODEL_EXCHANGE_H
#define FMI2_MODEL_EXCHANGE_H

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2EnterEventMode", M_EVENT | M_CONT)) return fmi2Error;
    m->s.mode = CFMU_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    ModelInstance *m = (ModelInstance *)c;
    fmi2Status status;
    double next = -1.0;
    if (!allowed(m, "fmi2NewDiscreteStates", M_EVENT)) return fmi2Error;
    if (ME_REFRESH(m)) return fmi2Error;
    status = cfmu_me_event(m, &next);
    if (status > fmi2Warning) { m->s.mode = CFMU_ERROR; return status; }
    m->me_stale = 1;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = m->s.terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = next >= 0.0 && next > m->s.time ? fmi2True : fmi2False;
    info->nextEventTime = info->nextEventTimeDefined ? next : 0.0;
    return status;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2EnterContinuousTimeMode", M_EVENT)) return fmi2Error;
    m->s.mode = CFMU_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    ModelInstance *m = (ModelInstance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(m, "fmi2CompletedIntegratorStep", M_CONT)) return fmi2Error;
    *enterEventMode = fmi2False;   /* no step events: every discontinuity is a time or state event */
    *terminateSimulation = m->s.terminate ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2SetTime", M_EVENT | M_CONT)) return fmi2Error;
    if (time != m->s.time) m->me_stale = 1;
    m->s.time = time;
    return fmi2OK;
}

static int states_count_ok(ModelInstance *m, const char *function, size_t n, size_t expected) {
    char text[96];
    if (n == expected) return 1;
    snprintf(text, sizeof text, "%s: %zu values, the model has %zu", function, n, expected);
    fail(m, "%s", text);
    return 0;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    size_t k;
    if (!allowed(m, "fmi2SetContinuousStates", M_CONT)) return fmi2Error;
    if (!states_count_ok(m, "fmi2SetContinuousStates", nx, CFMU_N_STATES)) return fmi2Error;
    for (k = 0; k < nx; k++) {
        if (m->s.v.r[CFMU_STATE_SLOT[k]] != x[k]) m->me_stale = 1;
        m->s.v.r[CFMU_STATE_SLOT[k]] = x[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    size_t k;
    if (!allowed(m, "fmi2GetContinuousStates", M_ANY)) return fmi2Error;
    if (!states_count_ok(m, "fmi2GetContinuousStates", nx, CFMU_N_STATES)) return fmi2Error;
    for (k = 0; k < nx; k++) x[k] = m->s.v.r[CFMU_STATE_SLOT[k]];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    size_t k;
    if (!allowed(m, "fmi2GetDerivatives", M_EVENT | M_CONT | M_TERM | M_ERR)) return fmi2Error;
    if (!states_count_ok(m, "fmi2GetDerivatives", nx, CFMU_N_STATES)) return fmi2Error;
    if (ME_REFRESH(m)) return fmi2Error;
    for (k = 0; k < nx; k++) dx[k] = m->s.v.r[CFMU_DERIVATIVE_SLOT[k]];
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2GetEventIndicators", M_EVENT | M_CONT | M_TERM | M_ERR)) return fmi2Error;
    if (!states_count_ok(m, "fmi2GetEventIndicators", nz, CFMU_N_EVENT_INDICATORS)) return fmi2Error;
    if (ME_REFRESH(m)) return fmi2Error;
    if (nz > 0) cfmu_me_event_indicators(m, z);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2GetNominalsOfContinuousStates", M_ANY)) return fmi2Error;
    if (!states_count_ok(m, "fmi2GetNominalsOfContinuousStates", nx, CFMU_N_STATES)) return fmi2Error;
    if (nx > 0) cfmu_me_nominals(m, x_nominal);
    return fmi2OK;
}

#endif
