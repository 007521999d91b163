"""Extruder physics against independent mathematics (Herschel-Bulkley, circuit, ODE)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from units import extruder as ex
from units.extruder import EXTRUDER, Extruder, ReservoirEmptyError

TAU0, M, N = EXTRUDER.tau0, EXTRUDER.m, EXTRUDER.n
NOZZLE1 = (EXTRUDER.radius1, EXTRUDER.length1)          # whole nozzle 1
HALF1 = (EXTRUDER.radius1, 0.5 * EXTRUDER.length1)      # R_11, R_12
NOZZLE2 = (EXTRUDER.radius2, EXTRUDER.length2)          # R_2
Q_NOM = 2e-9


# -- independent reference implementations --------------------------------------------
def profile_flow(dp, radius, length, tau0, m, n):
    """Q [m^3/s] by integrating the Herschel-Bulkley velocity profile over the section.

    tau(r) = tau_w r / R; shear rate ((tau - tau0)/m)^(1/n) outside the plug r_p = R tau0/tau_w;
    u(r) = int_r^R gamma_dot (no slip), Q = int_0^R 2 pi r u(r) dr.
    """
    tau_w = radius * dp / (2 * length)
    if tau_w <= tau0:
        return 0.0
    r_p = radius * tau0 / tau_w

    def shear_rate(s):
        return ((tau_w * s / radius - tau0) / m) ** (1 / n) if s > r_p else 0.0

    def velocity(r):
        return quad(shear_rate, max(r, r_p), radius, epsabs=0, epsrel=1e-12, limit=200)[0]

    return quad(lambda r: 2 * math.pi * r * velocity(r), 0, radius, points=[r_p],
                epsabs=0, epsrel=1e-10, limit=200)[0]


def drop_for(q, radius, length):
    """Pressure drop [Pa] for the flow q through a Table III pipe (root of Eq. (1))."""
    lo = 2 * length * TAU0 / radius
    return brentq(lambda p: ex.hb_flow_rate(p, radius, length, TAU0, M, N) - q, lo, 1e3 * lo,
                  xtol=1e-10, rtol=1e-15)


def tangent_by_difference(q, radius, length):
    """(dQ/d(dP))^-1 [Pa s/m^3] by a central difference of Eq. (1) at the drop for q."""
    p = drop_for(q, radius, length)
    d = 1e-4 * p
    f = lambda x: ex.hb_flow_rate(x, radius, length, TAU0, M, N)  # noqa: E731
    return 2 * d / (f(p + d) - f(p - d))


# -- Eq. (1) ----------------------------------------------------------------------------
@pytest.mark.parametrize("radius,length,tau0,m,n,dp", [
    (*HALF1, TAU0, M, N, 1.3e5),
    (*HALF1, TAU0, M, N, 6.5e4),        # just above the 62.8 kPa yield drop: phi near 1
    (*NOZZLE2, TAU0, M, N, 3.5e5),
    (*NOZZLE2, TAU0, M, N, 2e6),
    (1e-3, 0.1, 50.0, 2.0, 0.4, 2e4),
    (1e-3, 0.1, 10.0, 1.0, 1.5, 5e4),   # shear thickening
])
def test_eq1_matches_integrated_velocity_profile(radius, length, tau0, m, n, dp):
    expected = profile_flow(dp, radius, length, tau0, m, n)
    assert expected > 0
    assert ex.hb_flow_rate(dp, radius, length, tau0, m, n) == pytest.approx(expected, rel=1e-8)


@pytest.mark.parametrize("dp", [1.0, 3e3, 2e5])
def test_newtonian_limit_is_hagen_poiseuille(dp):
    mu, radius, length = 0.8, 1.15e-3, 0.5
    expected = math.pi * radius ** 4 * dp / (8 * mu * length)
    assert ex.hb_flow_rate(dp, radius, length, 0.0, mu, 1.0) == pytest.approx(expected, rel=1e-13)
    assert ex.hb_pressure_drop(expected, radius, length, 0.0, mu, 1.0) == pytest.approx(dp, rel=1e-11)


def test_no_flow_below_yield_and_odd():
    radius, length = NOZZLE2
    yield_dp = 2 * length * TAU0 / radius
    assert ex.yield_pressure_drop(radius, length, TAU0) == pytest.approx(yield_dp, rel=1e-15)
    for dp in (0.0, 0.5 * yield_dp, yield_dp * (1 - 1e-12)):
        assert ex.hb_flow_rate(dp, radius, length, TAU0, M, N) == 0.0
        assert ex.hb_flow_derivative(dp, radius, length, TAU0, M, N) == 0.0
    q = ex.hb_flow_rate(1.2 * yield_dp, radius, length, TAU0, M, N)
    assert q > 0
    assert ex.hb_flow_rate(-1.2 * yield_dp, radius, length, TAU0, M, N) == -q


@pytest.mark.parametrize("q", [1e-12, 2e-9, 5e-8])
def test_inverse_of_eq1(q):
    for pipe in (HALF1, NOZZLE2):
        dp = ex.hb_pressure_drop(q, *pipe, TAU0, M, N)
        assert dp > ex.yield_pressure_drop(*pipe, TAU0)
        assert ex.hb_flow_rate(dp, *pipe, TAU0, M, N) == pytest.approx(q, rel=1e-12)
        assert ex.hb_pressure_drop(-q, *pipe, TAU0, M, N) == -dp


def test_tangent_resistance_against_finite_difference_and_power_law():
    for pipe in (HALF1, NOZZLE2):
        assert ex.tangent_resistance(Q_NOM, *pipe, TAU0, M, N) == pytest.approx(
            tangent_by_difference(Q_NOM, *pipe), rel=1e-6)
    # power law (tau0 = 0): Q ~ dP^(1/n), so the tangent resistance is n dP / Q
    dp = ex.hb_pressure_drop(Q_NOM, *NOZZLE2, 0.0, M, N)
    assert ex.tangent_resistance(Q_NOM, *NOZZLE2, 0.0, M, N) == pytest.approx(N * dp / Q_NOM, rel=1e-10)


def test_resistances_are_computed_from_eq1_at_nominal_flow():
    r = ex.linearised_resistances(EXTRUDER)
    assert r["R_11"] == r["R_12"]
    assert r["R_11"] == pytest.approx(tangent_by_difference(Q_NOM, *HALF1), rel=1e-6)
    assert r["R_2"] == pytest.approx(tangent_by_difference(Q_NOM, *NOZZLE2), rel=1e-6)
    # shear thinning: a higher operating flow linearises to a lower resistance
    r_high = ex.linearised_resistances(replace(EXTRUDER, Q_nominal=4e-9))
    assert r_high["R_2"] < r["R_2"]
    assert Extruder(EXTRUDER).R_2 == r["R_2"]


# -- the circuit ------------------------------------------------------------------------
def run(ext, q_in, duration, h):
    for _ in range(int(round(duration / h))):
        ext.step(q_in, h)
    return ext


def test_linear_steady_state_closed_form():
    R11 = tangent_by_difference(Q_NOM, *HALF1)
    R2 = tangent_by_difference(Q_NOM, *NOZZLE2)
    ext = run(Extruder(EXTRUDER), Q_NOM, 400.0, 1.0)  # slowest time constant ~10 s
    assert ext.Q_out == pytest.approx(Q_NOM, rel=1e-6)
    assert ext.Q_prime == pytest.approx(Q_NOM, rel=1e-6)
    assert ext.P_2 == pytest.approx(Q_NOM * R2, rel=1e-6)
    assert ext.P_1 == pytest.approx(Q_NOM * (R11 + R2), rel=1e-6)
    assert ext.P_r == pytest.approx(Q_NOM * (2 * R11 + R2), rel=1e-6)
    assert ext.V_in == pytest.approx(400.0 * Q_NOM, rel=1e-12)


def test_nonlinear_steady_state_closed_form():
    d11, d2 = drop_for(Q_NOM, *HALF1), drop_for(Q_NOM, *NOZZLE2)
    params = replace(EXTRUDER, resistance_model="nonlinear")
    ext = run(Extruder(params), Q_NOM, 300.0, 5.0)
    assert ext.Q_out == pytest.approx(Q_NOM, rel=1e-5)
    assert ext.P_2 == pytest.approx(d2, rel=1e-5)
    assert ext.P_1 == pytest.approx(d11 + d2, rel=1e-5)
    assert ext.P_r == pytest.approx(2 * d11 + d2, rel=1e-5)
    # MODEL-NOTES sanity figure: a few hundred kPa at the junction
    assert 1e5 < ext.P_2 < 1e6


def test_nonlinear_no_flow_below_yield():
    params = replace(EXTRUDER, resistance_model="nonlinear")
    y12 = 2 * HALF1[1] * TAU0 / HALF1[0]
    y2 = 2 * NOZZLE2[1] * TAU0 / NOZZLE2[0]
    ext = Extruder(params, P_r=0.99 * (y12 + y2) + 0.99 * y12, P_1=0.99 * (y12 + y2))
    assert ext.Q_out == 0.0 and ext.Q_prime == 0.0
    p_r, p_1 = ext.P_r, ext.P_1
    run(ext, 0.0, 5.0, 0.5)  # material at rest holds its pressure
    assert (ext.P_r, ext.P_1, ext.Q_out) == (p_r, p_1, 0.0)
    ext.set_state(0.0, 1.01 * (y12 + y2), 0.0)
    assert ext.Q_out > 0.0


def two_capacitor_q_out(t, q, v_in=0.0):
    """Q_out(t) [m^3/s] of the linear circuit from rest after Q_in steps to q at t = 0.

    C_r = (V_0r - V_in)/beta, C_1 = V_1/beta. With a = 1/(C_r R11), b = 1/(C_1 R11),
    c = 1/(C_1 (R12 + R2)) the pressures obey x' = [[-a, a], [b, -b-c]] x + forcing, the
    eigenvalues l solve l^2 + (a+b+c) l + a c = 0, and P_1(0) = P_1'(0) = 0 give
    Q_out/q = 1 + (l2 e^{l1 t} - l1 e^{l2 t}) / (l1 - l2).
    """
    R11 = tangent_by_difference(Q_NOM, *HALF1)
    R2 = tangent_by_difference(Q_NOM, *NOZZLE2)
    V1 = math.pi * EXTRUDER.radius1 ** 2 * EXTRUDER.length1
    Cr, C1 = (EXTRUDER.V0r - v_in) / EXTRUDER.beta, V1 / EXTRUDER.beta
    a, b, c = 1 / (Cr * R11), 1 / (C1 * R11), 1 / (C1 * (R11 + R2))
    l1, l2 = np.roots([1.0, a + b + c, a * c])
    t = np.asarray(t)
    return q * (1 + (l2 * np.exp(l1 * t) - l1 * np.exp(l2 * t)) / (l1 - l2))


@pytest.mark.parametrize("h", [1e-4, 1e-3, 2e-2])
def test_open_loop_step_matches_two_capacitor_solution(h):
    q = 1e-12  # small step: V_in stays < 1e-4 V_0r, so C_r is constant as in the closed form
    ext = Extruder(EXTRUDER)
    duration = 2.0 if h < 1e-3 else 60.0
    n = int(round(duration / h))
    stride = max(1, n // 200)
    times, flows = [], []
    for k in range(1, n + 1):
        ext.step(q, h)
        if k % stride == 0:
            times.append(k * h)
            flows.append(ext.Q_out)
    expected = two_capacitor_q_out(times, q)
    np.testing.assert_allclose(flows, expected, rtol=2e-4, atol=1e-7 * q)


def test_step_response_rise_time_matches_closed_form():
    res = ex.step_response(EXTRUDER, 1e-12, duration=150.0, h=0.05)
    t = np.linspace(0, 150, 300001)
    q = two_capacitor_q_out(t, 1e-12)
    rise = t[np.argmax(q >= 0.9e-12)] - t[np.argmax(q >= 0.1e-12)]
    assert res["rise_time"] == pytest.approx(rise, abs=2e-3)
    assert res["fall_time"] == pytest.approx(rise, abs=2e-3)  # linear, C_r unchanged
    assert 10.0 < rise < 60.0  # "tens of seconds" (MODEL-NOTES)


def test_linear_step_size_independence():
    """Held-input exact solution: one 20 ms step equals 200 steps of 0.1 ms."""
    a = Extruder(EXTRUDER, P_r=3e5, P_1=1e5, V_in=1e-7)
    b = Extruder(EXTRUDER, P_r=3e5, P_1=1e5, V_in=1e-7)
    a.step(4e-9, 0.02)
    run(b, 4e-9, 0.02, 1e-4)
    for name in ("P_r", "P_1", "P_2", "Q_out", "Q_prime", "V_in"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-8), name


def test_nonlinear_step_size_independence():
    params = replace(EXTRUDER, resistance_model="nonlinear")
    a = Extruder(params, P_r=6e5, P_1=3e5)
    b = Extruder(params, P_r=6e5, P_1=3e5)
    a.step(4e-9, 0.02)
    run(b, 4e-9, 0.02, 1e-3)
    assert a.P_r == pytest.approx(b.P_r, rel=1e-6)
    assert a.P_1 == pytest.approx(b.P_1, rel=1e-6)


def test_reservoir_empty_is_a_clear_error():
    params = replace(EXTRUDER, V0r=1e-8)
    ext = Extruder(params)
    run(ext, 1e-9, 9.0, 1.0)
    state = (ext.P_r, ext.P_1, ext.V_in)
    with pytest.raises(ReservoirEmptyError, match=r"reservoir empty.*V0r = 1e-08 m3"):
        ext.step(1e-9, 1.0)  # V_in would reach V_0r at the end of this step
    assert (ext.P_r, ext.P_1, ext.V_in) == state
    with pytest.raises(ReservoirEmptyError):
        Extruder(params, V_in=1e-8)
    # a step ending a hair before empty completes (bounded substeps), with finite pressures
    ext.step(1e-9 * (1 - 1e-12), 1.0)
    assert 0 < params.V0r - ext.V_in < 1e-19
    assert math.isfinite(ext.P_r) and ext.P_r > 0


@pytest.mark.parametrize("field,value,text", [
    ("radius1", -1e-3, r"radius1 .*\[m\]"),
    ("beta", 0.0, r"beta .*\[Pa\]"),
    ("tau0", -1.0, r"tau0 .*\[Pa\]"),
    ("Q_nominal", float("nan"), r"Q_nominal .*\[m3/s\]"),
    ("resistance_model", "cubic", r"resistance_model"),
])
def test_bad_parameters_are_named(field, value, text):
    with pytest.raises(ValueError, match=text):
        replace(EXTRUDER, **{field: value})


def test_fmu_step_matches_two_capacitor_solution(fmu_dir):
    import fmpy
    q = 1e-12
    res = fmpy.simulate_fmu(str(fmu_dir / "extruder.fmu"), stop_time=5.0, step_size=1e-2,
                            output_interval=0.5, start_values={"Q_in": q})
    np.testing.assert_allclose(res["Q_out"][1:], two_capacitor_q_out(res["time"][1:], q), rtol=2e-4)
    np.testing.assert_allclose(res["V_in"], q * res["time"], rtol=1e-12, atol=1e-30)


def test_fmu_reservoir_empty_reports_error(fmu_dir):
    import fmpy
    from fmpy.fmi1 import FMICallException
    messages = []
    with pytest.raises(FMICallException):
        fmpy.simulate_fmu(str(fmu_dir / "extruder.fmu"), stop_time=1.0, output_interval=0.01,
                          start_values={"V0r": 1e-10}, debug_logging=True,
                          logger=lambda *args: messages.append(args[-1]))
    assert any(b"reservoir empty" in m for m in messages if isinstance(m, bytes))


def test_nonlinear_equals_linear_for_newtonian_fluid():
    """tau0 = 0, n = 1: Eq. (1) is linear, so both models (and integrators) must agree."""
    newtonian = replace(EXTRUDER, tau0=0.0, n=1.0, m=76.17)
    lin = Extruder(newtonian, P_r=2e5, P_1=1e5)
    non = Extruder(replace(newtonian, resistance_model="nonlinear"), P_r=2e5, P_1=1e5)
    R2 = 8 * 76.17 * EXTRUDER.length2 / (math.pi * EXTRUDER.radius2 ** 4)  # Hagen-Poiseuille
    assert lin.R_2 == pytest.approx(R2, rel=1e-9)
    for q_in in (3e-9, 0.0, 1e-9):
        run(lin, q_in, 2.0, 0.02)
        run(non, q_in, 2.0, 0.02)
        for name in ("P_r", "P_1", "P_2", "Q_out"):
            assert getattr(non, name) == pytest.approx(getattr(lin, name), rel=1e-5), name


def test_fmu_nonlinear_steady_start(fmu_dir):
    import fmpy
    res = fmpy.simulate_fmu(str(fmu_dir / "extruder.fmu"), stop_time=0.2, output_interval=0.1,
                            start_values={"resistance_model": "nonlinear", "start_steady": True})
    d11, d2 = drop_for(Q_NOM, *HALF1), drop_for(Q_NOM, *NOZZLE2)
    for row in res:
        assert row["P_2"] == pytest.approx(d2, rel=1e-6)
        assert row["P_r"] == pytest.approx(2 * d11 + d2, rel=1e-6)
        assert row["Q_out"] == pytest.approx(Q_NOM, rel=1e-6)


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_fmu_state_rollback_repeats_the_step(fmu_dir, open_fmu, model):
    """fmi2Get/SetFMUstate (and its serialisation) restore the physics state exactly."""
    opened = open_fmu(fmu_dir / "extruder.fmu", "ext")
    fmu, vr = opened.slave, opened.vr
    fmu.setString([vr["resistance_model"]], [model])
    fmu.exitInitializationMode()
    outs = opened.refs("P_r", "P_1", "P_2", "Q_out", "V_in")
    for k in range(20):
        fmu.doStep(k * 0.05, 0.05)
    t = 20 * 0.05
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    fmu.setReal([vr["Q_in"]], [5e-9])
    fmu.doStep(t, 0.05)
    first = fmu.getReal(outs)
    fmu.setFMUstate(fmu.deSerializeFMUstate(blob))
    assert fmu.getReal([vr["Q_in"]]) == [2e-9]  # the FMU state includes the inputs
    fmu.setReal([vr["Q_in"]], [5e-9])
    fmu.doStep(t, 0.05)
    assert fmu.getReal(outs) == first
    fmu.freeFMUstate(state)
    fmu.terminate()
