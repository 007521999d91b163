"""The flow controller's observer mode: Q_out estimated from a measured pressure.

Design (units.flow_controller): the estimate error e = x - x_hat of the linear extruder
obeys e' = (A - L C) e whatever Q_in does, with the eigenvalues of A - L C placed at -omega
and -2 omega. So after a step in Q_in, once the fast mode has gone (its share falls as
exp(-omega t)), the error of the Q_out estimate shrinks by exp(-omega dt) over any dt.
The plant here is the extruder's own linear model (units.extruder.Extruder, exact matrix
exponential per step); the observer holds the measurement over each step, which adds a
forced error of O(h) while the plant moves (checked apart from the homogeneous part).
"""
from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import unit_fmus
from units.extruder import EXTRUDER, Extruder
from units.flow_controller import FlowControllerParameters, FlowObserver, observer_gain


@pytest.mark.parametrize("measured", ["P_2", "P_r"])
@pytest.mark.parametrize("omega", [7.0, 12.5])
def test_observer_uses_the_poles_minus_omega_and_minus_two_omega(measured, omega):
    """The gain the observer computes for itself (after a step, with its own omega): the
    error dynamics A - L C have the eigenvalues -omega and -2 omega, i.e. trace -3 omega and
    determinant 2 omega^2, and over a step h the error is multiplied by a matrix with the
    eigenvalues exp(-omega h) and exp(-2 omega h)."""
    h = 1e-3
    obs = FlowObserver(measured, omega, 2.0e5)
    obs.step(1.0e-9, 2.0e5, h)
    a, _ = obs.matrices(0.0)   # the model the step was discretised on (V_in = 0 at its start)
    closed = a - np.outer(obs.gain, obs.c)
    assert np.trace(closed) == pytest.approx(-3.0 * omega, rel=1e-9)
    assert np.linalg.det(closed) == pytest.approx(2.0 * omega ** 2, rel=1e-9)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(closed).real), [-2.0 * omega, -omega], rtol=1e-9)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(obs._phi).real), np.exp([-2.0 * omega * h, -omega * h]),
                               rtol=1e-9)


@pytest.mark.parametrize("poles", [(-3.0, -40.0), (-15.0, -15.5)])
def test_ackermann_gain_places_given_poles(poles):
    obs = FlowObserver("P_2", 10.0, 0.0)
    a, _ = obs.matrices(0.0)
    closed = a - np.outer(observer_gain(a, obs.c, poles), obs.c)
    assert np.trace(closed) == pytest.approx(sum(poles), rel=1e-9)
    assert np.linalg.det(closed) == pytest.approx(poles[0] * poles[1], rel=1e-9)


@pytest.mark.parametrize("measured", ["P_2", "P_r"])
@pytest.mark.parametrize("omega", [5.0, 10.0])
def test_estimate_converges_on_a_step_at_the_design_rate(measured, omega):
    """Running steadily at 1 mm^3/s, Q_in steps to 2 mm^3/s; one observer starts 50 % off,
    another at the true state. By linearity the difference of the two is the homogeneous
    error, which decays at the design rate; the second one's error against the plant is the
    forced part from holding the measurement over each step, O(h)."""
    h = 1e-4
    plant = Extruder(EXTRUDER)
    ss = plant.steady_state(1.0e-9)
    plant.set_state(ss["P_r"], ss["P_1"], 0.0)
    y = lambda: plant.P_2 if measured == "P_2" else plant.P_r  # noqa: E731
    off, exact = FlowObserver(measured, omega, 1.5 * y()), FlowObserver(measured, omega, y())
    assert exact.q_out == pytest.approx(plant.Q_out, rel=1e-12)   # it starts on the true state
    q_in, times, homogeneous, forced = 2.0e-9, [], [], []
    for k in range(int(round(8.0 / omega / h))):
        meas = y()
        plant.step(q_in, h)
        off.step(q_in, meas, h)
        exact.step(q_in, meas, h)
        times.append((k + 1) * h)
        homogeneous.append(off.q_out - exact.q_out)
        forced.append(abs(exact.q_out - plant.Q_out))
    times, homogeneous = np.array(times), np.array(homogeneous)
    # the homogeneous error is a exp(-omega t) + b exp(-2 omega t): fitted with these two
    # modes it leaves nothing (a pole off by 1 % would leave 1e-3 of the error)
    basis = np.column_stack((np.exp(-omega * times), np.exp(-2.0 * omega * times)))
    coef = np.linalg.lstsq(basis, homogeneous, rcond=None)[0]
    assert np.max(np.abs(basis @ coef - homogeneous)) < 1e-5 * np.max(np.abs(homogeneous))
    assert abs(coef[0]) > 1e-3 * abs(coef[1])   # the slow mode is there, and sets the rate
    # the forced part: the step in Q_in moves the plant, the held measurement lags it by h/2
    assert max(forced) < 2e-3 * (q_in - 1.0e-9)


def test_steady_estimate_is_the_steady_flow():
    obs = FlowObserver("P_r", 10.0, 0.0)
    plant = Extruder(EXTRUDER)
    for _ in range(20000):                            # 200 s (20 slow time constants) at 2 mm^3/s, h = 10 ms
        meas = plant.P_r
        plant.step(2e-9, 0.01)
        obs.step(2e-9, meas, 0.01)
    assert obs.q_out == pytest.approx(plant.Q_out, rel=1e-6)
    assert obs.p_2 == pytest.approx(plant.P_2, rel=1e-6)


def test_bad_mode_is_named():
    with pytest.raises(ValueError, match="mode"):
        FlowControllerParameters(mode="pressure")
    with pytest.raises(ValueError, match="measured"):
        FlowControllerParameters(measured="P_1")


def test_fmu_feedthrough_in_both_modes(fmu_dir, open_fmu):
    """Mode 'flow': Q_in follows Q_ref and Q_out as soon as they are set (declared). Mode
    'observer': no output changes on fmi2SetReal (a subset of the declaration)."""
    from units.flow_controller_fmu import FlowControllerUnit

    assert FlowControllerUnit.FEEDTHROUGH == {"Q_in": ("Q_ref", "Q_out"), "Q_out_hat": ("Q_out",)}
    for mode in ("flow", "observer"):
        o = open_fmu(unit_fmus.fmu_path("flow_controller", fmu_dir), f"fc_{mode}")
        s = o.slave
        s.setString(o.refs("mode"), [mode])
        s.exitInitializationMode()
        s.doStep(0.0, 1e-3)
        out = o.refs("Q_in", "Q_out_hat", "P_2_hat")
        before = s.getReal(out)
        s.setReal(o.refs("P_meas"), [2e5])
        assert s.getReal(out) == before               # never direct from the pressure
        s.setReal(o.refs("Q_ref", "Q_out"), [3e-9, 1e-9])
        after = s.getReal(out)
        if mode == "flow":
            assert after[0] == pytest.approx(3e-9 + 5.0 * (3e-9 - 1e-9), rel=1e-15) and after[1] == 1e-9
        else:
            assert after == before
