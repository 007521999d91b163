"""The wrist compensator, from first principles.

Model: the arm's massless wrist settles at K (theta - theta_cmd) = tau(theta, P),
tau = 4 R^2 L P b(theta) (paper Sec. II-C; docs/arm-dynamics.md). The compensator commands
theta_cmd = theta_d - tau_hat(theta_d) / K_hat, so with the exact model the equilibrium IS
theta_d (checked here by a bracketing root solve of the plant's equation, not by the
compensator's own Newton).

In a co-simulation the arm sees the coupling's torque of the previous communication point
(Gauss-Seidel, arm first; docs/step-size-sweep.md section 3), so with the exact model

    e_{k+1} = theta_{k+1} - theta_d(t_{k+1}) = [tau(theta_k, P) - tau(theta_d(t_{k+1}), P)] / K
            = (tau'/K) e_k - [tau(theta_d(t_{k+1})) - tau(theta_d(t_k))] / K + O(e^2),

and with |tau'| / K <= g < 1 along the motion, once the start transient has died out

    |e| <= h max|d tau(theta_d(t), P)/dt| / (K (1 - g)),   d tau/dt = 4 R^2 L P b'(theta_d) theta_d'

(the accuracy of the coupling step). Quasi-static (theta_d' = 0): e -> 0 geometrically. The
arm's own extrapolation of the command over a step adds O(h^3) terms, far below the bound.
"""
from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from master.engine import execution, scenario
from master.engine.observers import Observer
from tests.helpers import unit_fmus
from units.compensator import (CompensatorParameters, bend_bracket_derivative, feedforward_command,
                               feedforward_rate, reached_angle)
from units.coupling import COUPLING, bend_bracket, disturbance_torque

K = 0.003            # N m/rad, cases II and IV
PRESSURE = 3.0e5     # Pa
H = 1e-3
EXACT = CompensatorParameters(radius=COUPLING.radius8, length=COUPLING.length8, stiffness=K)


def plant_angle(theta_cmd, pressure, stiffness=K):
    """The plant's wrist: root of K (theta - theta_cmd) - tau(theta) (bracketing solve)."""
    f = lambda th: stiffness * (th - theta_cmd) - disturbance_torque(th, pressure, COUPLING.radius8,  # noqa: E731
                                                                     COUPLING.length8)
    return brentq(f, theta_cmd - 2.0, theta_cmd + 2.0, xtol=1e-15, rtol=8.9e-16)


def closed_form_bracket(theta):
    """b(theta) = (cos(theta) - 1) / theta + sin(theta) / 2, written out (|theta| >= 0.5 here,
    far from the cancellation near 0)."""
    return (math.cos(theta) - 1.0) / theta + 0.5 * math.sin(theta)


def closed_form_command(theta_d, pressure, stiffness, radius=COUPLING.radius8, length=COUPLING.length8):
    """theta_cmd = theta_d - 4 R^2 L P b(theta_d) / K_hat, written out."""
    return theta_d - 4.0 * radius ** 2 * length * pressure * closed_form_bracket(theta_d) / stiffness


def series_derivative(theta):
    """b'(theta) from the exact rational series of b: sum_j (-1)^j j (2j+1)/(2j+2)! theta^(2j)."""
    t = Fraction(theta)
    return float(sum(Fraction((-1) ** j * j * (2 * j + 1), math.factorial(2 * j + 2)) * t ** (2 * j)
                     for j in range(1, 31)))


@pytest.mark.parametrize("theta", [1e-4, 0.05, 0.1001, 0.2999, 0.3001, 0.5, 1.3, -1.57, 2.0])
def test_bracket_derivative(theta):
    assert bend_bracket_derivative(theta) == pytest.approx(series_derivative(theta), rel=1e-13, abs=1e-30)
    assert bend_bracket_derivative(theta) < 0.0       # the torque straightens harder the more it bends


@pytest.mark.parametrize("theta_d", [0.09, 0.5, 1.0, 1.3, 1.57, -1.2])
@pytest.mark.parametrize("pressure", [0.0, 2.285e5, 4.5e5])
def test_exact_model_puts_the_wrist_at_the_desired_angle(theta_d, pressure):
    cmd = feedforward_command(theta_d, pressure, EXACT)
    assert plant_angle(cmd, pressure) == pytest.approx(theta_d, abs=2e-15)
    assert reached_angle(cmd, pressure, EXACT) == pytest.approx(theta_d, abs=1e-14)
    if pressure and abs(theta_d) > 0.3:  # the command bends further than desired, against the torque
        assert (cmd - theta_d) * theta_d > 0


def test_rate_is_the_time_derivative_of_the_command():
    theta = lambda t: 1.3 + 0.4 * math.sin(2.0 * t)        # noqa: E731
    pressure = lambda t: 2.0e5 + 3.0e4 * t                 # noqa: E731
    for t in (0.1, 0.7, 1.9):
        d = 1e-5
        numeric = (feedforward_command(theta(t + d), pressure(t + d), EXACT)
                   - feedforward_command(theta(t - d), pressure(t - d), EXACT)) / (2 * d)
        analytic = feedforward_rate(theta(t), 0.8 * math.cos(2.0 * t), pressure(t), 3.0e4, EXACT)
        assert analytic == pytest.approx(numeric, rel=1e-8)


@pytest.mark.parametrize("e", [-0.3, -0.1, 0.1, 0.3])
def test_radius_error_acts_as_the_stiffness_error_it_is_equivalent_to(e):
    """tau_hat / K_hat goes as R_hat^2 / K_hat: R_hat (1 + e) is K_hat / (1 + e)^2."""
    r = CompensatorParameters(radius=COUPLING.radius8 * (1 + e), length=COUPLING.length8, stiffness=K)
    k = CompensatorParameters(radius=COUPLING.radius8, length=COUPLING.length8, stiffness=K / (1 + e) ** 2)
    assert feedforward_command(1.3, PRESSURE, r) == pytest.approx(feedforward_command(1.3, PRESSURE, k), rel=1e-15)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="K_hat"):
        CompensatorParameters(stiffness=0.0)
    with pytest.raises(ValueError, match="feedback_gain"):
        CompensatorParameters(feedback_gain=-1.0)


# -- in a co-simulation: path -> compensator -> arm <-> coupling ----------------------------
class Columns(Observer):
    def __init__(self, *names):
        self.names, self.rows = names, []

    def start(self, system, sc):
        self.bank = system.out_real
        self.index = [system.unit(n.split(".")[0]).outputs[n.split(".")[1]][1] for n in self.names]
        self.observe(0, sc.start)

    def observe(self, k, t):
        self.rows.append([t] + [self.bank[i] for i in self.index])

    def table(self):
        a = np.array(self.rows)
        return {"time": a[:, 0], **{n: a[:, i + 1] for i, n in enumerate(self.names)}}


def run_wrist(fmu_dir, tmp_path, stop, compensator=None, sensor=None, K_arm=K):
    """path -> compensator -> arm <-> coupling at a constant channel pressure PRESSURE (set
    as the start value of the unconnected pressure inputs), Gauss-Seidel as the scenarios."""
    fmu = lambda u: str(Path(fmu_dir) / f"{u}.fmu")  # noqa: E731
    units = {"arm": {"fmu": fmu("arm"), "parameters": {"K": K_arm}},
             "path": {"fmu": fmu("path")},
             "coupling": {"fmu": fmu("coupling"), "start": {"p8": PRESSURE, "p9": PRESSURE}},
             "compensator": {"fmu": fmu("compensator"), "start": {"P_meas": PRESSURE},
                             "parameters": {"K_hat": K, **(compensator or {})}}}
    connections = ["path.theta[1-7]_cmd -> arm.theta[1-7]_cmd", "path.theta[1-7]_dot_cmd -> arm.theta[1-7]_dot_cmd",
                   "path.d6_cmd -> arm.d6_cmd", "path.d6_*_cmd -> arm.d6_*_cmd",
                   "path.theta?_ddot_cmd -> arm.theta?_ddot_cmd",
                   "path.theta[89]_cmd -> compensator.theta[89]_des",
                   "path.theta[89]_dot_cmd -> compensator.theta[89]_dot_des",
                   "compensator.theta[89]_cmd -> arm.theta[89]_cmd",
                   "compensator.theta[89]_dot_cmd -> arm.theta[89]_dot_cmd",
                   "arm.theta[89] -> coupling.theta[89]", "coupling.tau_dis[89] -> arm.tau_dis[89]"]
    order = ["arm", "path", "coupling", "compensator"]
    if sensor is not None:
        units["sensor"] = {"fmu": fmu("sensor"), "parameters": sensor}
        connections += ["arm.theta[89] -> sensor.theta[89]", "sensor.theta[89]_meas -> compensator.theta[89]_meas"]
        order.insert(3, "sensor")
    data = {"name": "wrist_compensation", "units": units, "connections": connections,
            "algorithm": {"name": "gauss-seidel", "order": order}, "start": 0.0, "stop": stop, "step": H,
            "recording": {"variables": ["arm.theta8"]}, "output": str(tmp_path)}
    obs = Columns("arm.theta8", "arm.theta9", "path.theta8_cmd", "path.theta9_cmd",
                  "path.theta8_dot_cmd", "path.theta9_dot_cmd")
    result = execution.run(scenario.parse(data, tmp_path / "wrist.yaml"), [obs], logging_on=False)
    assert result.status == "ok", result.failure
    return obs.table()


def coupling_step_bound(c, j, moving):
    """h max|d tau(theta_d(t))/dt| / (K (1 - g)) over the rows ``moving`` (module doc)."""
    theta, rate = c[f"path.theta{j}_cmd"][moving], c[f"path.theta{j}_dot_cmd"][moving]
    factor = 4 * COUPLING.radius8 ** 2 * COUPLING.length8 * PRESSURE
    slope = factor * np.array([bend_bracket_derivative(x) for x in theta])
    g = np.max(np.abs(slope)) / K
    assert g < 1
    return H * np.max(np.abs(slope * rate)) / (K * (1 - g)), g


@pytest.mark.parametrize("j", [8, 9])
def test_compensated_wrist_follows_the_desired_angle_to_the_coupling_step(fmu_dir, tmp_path, j):
    c = run_wrist(fmu_dir, tmp_path, 6.0)
    t, e = c["time"], c[f"arm.theta{j}"] - c[f"path.theta{j}_cmd"]
    dwell = (t > 1.0) & (t < 2.9)          # the path waits at its start point for 3 s: quasi-static
    assert np.max(np.abs(e[dwell])) < 1e-12
    moving = t > 3.5                       # the start transient of the motion has died out
    bound, g = coupling_step_bound(c, j, moving)
    assert np.max(np.abs(e[moving])) <= 1.05 * bound
    # without the correction the wrist sits tau/K off: hundreds of times the bound
    tau = lambda th: disturbance_torque(th, PRESSURE, COUPLING.radius8, COUPLING.length8)  # noqa: E731
    theta_d = c[f"path.theta{j}_cmd"][dwell][0]
    uncompensated = plant_angle(theta_d, PRESSURE) - theta_d
    assert abs(uncompensated) > 100 * bound and uncompensated == pytest.approx(tau(theta_d + uncompensated) / K)


def test_stiffness_error_leaves_the_deflection_the_model_misses(fmu_dir, tmp_path):
    """K_hat 30 % high: the correction is 1/1.3 of what the plant needs; the wrist settles at
    the plant's equilibrium for that command (bracketing solve), quasi-statically exact."""
    c = run_wrist(fmu_dir, tmp_path, 2.0, compensator={"K_hat": 1.3 * K})
    dwell = c["time"] > 1.0
    theta_d = c["path.theta8_cmd"][dwell][0]
    cmd = closed_form_command(theta_d, PRESSURE, 1.3 * K)   # R_hat, L_hat: the plant's (the defaults)
    expected = plant_angle(cmd, PRESSURE)
    assert abs(expected - theta_d) > 1e-3
    np.testing.assert_allclose(c["arm.theta8"][dwell], expected, rtol=0, atol=1e-12)


def test_angle_feedback_removes_the_steady_model_error(fmu_dir, tmp_path):
    """The same K_hat error with integral feedback of the measured angle (joint sensor, 1 ms
    lag): the steady error goes to 0; the loop's rate is about k_i / (1 + g)."""
    ki = 20.0
    c = run_wrist(fmu_dir, tmp_path, 2.9, compensator={"K_hat": 1.3 * K, "feedback_gain": ki},
                  sensor={"angle_lag": 1e-3})
    t, e = c["time"], c["arm.theta8"] - c["path.theta8_cmd"]
    # after 2 s, 40 / (1 + g) time constants (g < 0.7): below 1e-9 rad
    assert np.max(np.abs(e[t > 2.0])) < 1e-9


def test_fmu_outputs_change_only_in_do_step(fmu_dir, open_fmu):
    from units.compensator_fmu import CompensatorUnit

    assert CompensatorUnit.FEEDTHROUGH == {}
    o = open_fmu(unit_fmus.fmu_path("compensator", fmu_dir), "comp_ft")
    s = o.slave
    s.setReal(o.refs("K_hat"), [K])
    s.exitInitializationMode()
    out = o.refs("theta8_cmd", "theta8_dot_cmd", "theta9_cmd", "P_hat")
    s.doStep(0.0, H)
    before = s.getReal(out)
    s.setReal(o.refs("theta8_des", "theta8_dot_des", "P_meas"), [1.3, 0.1, PRESSURE])
    assert s.getReal(out) == before
    s.doStep(H, H)
    assert s.getReal(out)[0] == pytest.approx(feedforward_command(1.3, PRESSURE, EXACT), rel=1e-15)
    assert bend_bracket(1.3) < 0


def test_fmu_predicts_the_desired_angle_with_its_own_k_hat(fmu_dir, open_fmu):
    """K_hat = 1.3 K (neither the arm's default 0.249 nor the plant's K), R_hat and L_hat the
    defaults: theta_cmd = theta_d - tau_hat / K_hat with tau_hat = 4 R^2 L P b(theta_d) in
    closed form; the model's wrist for that command is theta_d itself, so theta*_pred =
    theta*_des and tau_hat* is the torque at theta_d, for both joints."""
    k_hat = 1.3 * K
    o = open_fmu(unit_fmus.fmu_path("compensator", fmu_dir), "comp_k_hat")
    s = o.slave
    s.setReal(o.refs("K_hat"), [k_hat])
    s.exitInitializationMode()
    desired = {8: 1.3, 9: -0.7}
    s.setReal(o.refs("theta8_des", "theta9_des", "P_meas"), [desired[8], desired[9], PRESSURE])
    s.doStep(0.0, H)
    c = 4.0 * COUPLING.radius8 ** 2 * COUPLING.length8
    for j, theta_d in desired.items():
        cmd, pred, tau = s.getReal(o.refs(f"theta{j}_cmd", f"theta{j}_pred", f"tau_hat{j}"))
        tau_expected = c * PRESSURE * closed_form_bracket(theta_d)
        assert abs(tau_expected) > 1e-4                                   # a torque that matters at K_hat
        assert tau == pytest.approx(tau_expected, rel=1e-12), j
        assert cmd == pytest.approx(theta_d - tau_expected / k_hat, rel=1e-12, abs=1e-14), j
        assert pred == pytest.approx(theta_d, abs=1e-12), j
        assert k_hat * (pred - cmd) == pytest.approx(tau, rel=1e-10)       # the model's equilibrium
