"""Test-only: run the two-mass system through the master (scenario.parse + execution.run)."""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from master.engine import execution, scenario
from master.engine.observers import Observer

from tests.helpers.fmus.two_mass import TwoMassParameters

CONNECTIONS = ["m1.x -> m2.x_other", "m1.v -> m2.v_other", "m2.x -> m1.x_other", "m2.v -> m1.v_other"]


class Trajectory(Observer):
    """Keeps x1, x2 at every communication point in memory (index lookup done once)."""

    def start(self, system, sc):
        self.bank = system.out_real
        self.i1 = system.unit("m1").outputs["x"][1]
        self.i2 = system.unit("m2").outputs["x"][1]
        self.t = [sc.start]
        self.x = [(self.bank[self.i1], self.bank[self.i2])]

    def observe(self, k, t):
        self.t.append(t)
        self.x.append((self.bank[self.i1], self.bank[self.i2]))


def two_mass_scenario(fmu: Path, out: Path, algorithm: str, h: float, stop: float,
                      p: TwoMassParameters = TwoMassParameters(), **options):
    pars = asdict(p)
    unit = lambda i: {"fmu": str(fmu), "parameters": {  # noqa: E731
        "m": pars[f"m{i}"], "k": pars[f"k{i}"], "c": pars[f"c{i}"], "kc": p.kc, "dc": p.dc,
        "x0": pars[f"x{i}_0"]}}
    data = {"name": "two_mass", "units": {"m1": unit(1), "m2": unit(2)}, "connections": CONNECTIONS,
            "algorithm": {"name": algorithm, **options}, "start": 0.0, "stop": stop, "step": h,
            "recording": {"variables": ["m1.x", "m2.x"]}, "output": str(out)}
    return scenario.parse(data, Path(out) / "two_mass.yaml", Path(out))


def run_two_mass(fmu, out, algorithm, h, stop, p=TwoMassParameters(), **options):
    """(t, x (n, 2), RunResult) of a co-simulation run of the two masses."""
    sc = two_mass_scenario(fmu, out, algorithm, h, stop, p, **options)
    traj = Trajectory()
    result = execution.run(sc, [traj])
    return np.array(traj.t), np.array(traj.x), result
