"""The arm-coupling algebraic loop through the real arm and coupling FMUs.

Quasi-static wrist: K (theta - theta_cmd) = tau_dis(theta, p). Gauss-Seidel (arm, then
coupling) iterates theta_{k+1} = theta_cmd + tau_dis(theta_k)/K once per step, Jacobi
the same with a two-step delay; both converge only if the loop gain
g = |d tau_dis/d theta| / K at the equilibrium is below 1 (whatever the step size).
Strong coupling with end-value inputs solves the loop at every step. The loop gain and
the equilibrium are computed here from units.coupling with a scalar root solve.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from master.engine import execution, scenario
from master.engine.observers import Observer
from units.coupling import COUPLING, disturbance_torque

THETA_CMD = 1.3      # rad, the path centre's wrist angle
PRESSURE = 3.0e5     # Pa, the order of P_2 at the nominal flow


def tau(theta):
    return disturbance_torque(theta, PRESSURE, COUPLING.radius8, COUPLING.length8)


def equilibrium(K):
    return brentq(lambda th: K * (th - THETA_CMD) - tau(th), THETA_CMD - 2.0, THETA_CMD + 2.0, xtol=1e-15)


def slope(theta, d=1e-6):
    return (tau(theta + d) - tau(theta - d)) / (2 * d)


def stiffness_for_gain(g):
    """K [N m/rad] whose equilibrium has loop gain |dtau/dtheta| / K = g."""
    return brentq(lambda K: abs(slope(equilibrium(K))) / K - g, 1e-5, 1.0, xtol=1e-14)


class Theta8(Observer):
    def start(self, system, sc):
        self.bank, self.i = system.out_real, system.unit("arm").outputs["theta8"][1]
        self.values = [self.bank[self.i]]

    def observe(self, k, t):
        self.values.append(self.bank[self.i])


def run_loop(fmu_dir, tmp_path, K, algorithm, n=60, **options):
    data = {"name": "wrist_loop",
            "units": {"arm": {"fmu": str(Path(fmu_dir) / "arm.fmu"), "parameters": {"K": K},
                              "start": {"theta8_cmd": THETA_CMD}},
                      "coupling": {"fmu": str(Path(fmu_dir) / "coupling.fmu"), "start": {"p8": PRESSURE}}},
            "connections": ["arm.theta8 -> coupling.theta8", "coupling.tau_dis8 -> arm.tau_dis8"],
            "algorithm": {"name": algorithm, **options}, "start": 0.0, "stop": n * 1e-3, "step": 1e-3,
            "recording": {"variables": ["arm.theta8"]}, "output": str(tmp_path)}
    sc = scenario.parse(data, tmp_path / "loop.yaml")
    obs = Theta8()
    result = execution.run(sc, [obs])
    assert result.status == "ok", result.failure
    return np.array(obs.values)


@pytest.mark.parametrize("gain", [0.5, 1.5])
def test_delayed_loop_converges_only_below_unit_loop_gain(fmu_dir, tmp_path, gain):
    K = stiffness_for_gain(gain)
    theta_star = equilibrium(K)
    ratio = slope(theta_star) / K  # = -gain: the torque straightens the joint
    gs = run_loop(fmu_dir, tmp_path, K, "gauss-seidel", order=["arm", "coupling"]) - theta_star
    jac = run_loop(fmu_dir, tmp_path, K, "jacobi") - theta_star
    strong = run_loop(fmu_dir, tmp_path, K, "strong", method="newton", hold="end", rtol=1e-12) - theta_star
    assert np.max(np.abs(strong[1:])) < 1e-9  # solved at every communication point
    if gain < 1:
        assert abs(gs[-1]) < 1e-8 and abs(jac[-1]) < 1e-6
        k = np.flatnonzero(np.abs(gs) < 1e-3)[0]  # linear regime: e_{k+1} = (tau'/K) e_k
        assert gs[k + 1] / gs[k] == pytest.approx(ratio, rel=0.05)
        k = np.flatnonzero(np.abs(jac) < 1e-3)[0]  # two-step delay: e_{k+2} = (tau'/K) e_k
        assert jac[k + 2] / jac[k] == pytest.approx(ratio, rel=0.05)
    else:
        assert np.min(np.abs(gs[-10:])) > 1e-2 and np.min(np.abs(jac[-10:])) > 1e-2
