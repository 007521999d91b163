"""The coupling unit written in C (units/c_twins/coupling.c) against the Python one (units/coupling.py).

Both FMUs run through fmpy over random inputs and parameters: they must agree to 1e-12
relative. Both are also checked against the bracket's series evaluated in exact rational
arithmetic (independent of either implementation's truncation and rounding). Finally the
C coupling is swapped in for the Python one in a closed loop run by the master.
"""
from __future__ import annotations

import csv
import math
import random
from fractions import Fraction

import pytest
import yaml
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from master.engine import execution, loading
from master.engine.observers import CsvRecorder
from master.engine.request import RunRequest
from master.engine.scenario import LoadOptions, load
from tests.helpers import unit_fmus
from units.coupling import COUPLING, SERIES_THRESHOLD
from units.coupling_fmu import CouplingUnit

OUTPUTS = ("tau_dis8", "tau_dis9")


def exact_bracket(theta: float) -> float:
    """(cos(theta) - 1)/theta + sin(theta)/2 from its series sum_{j>=1} (-1)^j j/(2j+2)! theta^(2j+1),
    summed in exact rationals until the terms are below 1e-40 relative."""
    x = Fraction(theta)
    total, j, factorial = Fraction(0), 1, Fraction(24)  # (2j+2)! at j = 1
    while True:
        term = Fraction((-1) ** j * j) / factorial * x ** (2 * j + 1)
        total += term
        if total != 0 and abs(term) < abs(total) * Fraction(1, 10 ** 40):
            return float(total)
        if x == 0:
            return 0.0
        j += 1
        factorial *= (2 * j + 1) * (2 * j + 2)


class Slave:
    """One FMU instance stepped once per input set (the coupling is algebraic)."""

    def __init__(self, fmu, where, parameters):
        md = read_model_description(str(fmu))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), unzipdir=str(where)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=where.name)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu.instantiate()
        for name, value in parameters.items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def __call__(self, **inputs):
        names = list(inputs)
        self.fmu.setReal([self.vr[n] for n in names], [inputs[n] for n in names])
        self.fmu.doStep(self.t, 1e-3)
        self.t += 1e-3
        return self.fmu.getReal([self.vr[o] for o in OUTPUTS])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def random_thetas(rng, n):
    """Joint angles [rad] spanning the wrist range, the series region and its threshold."""
    special = [0.0, 1e-12, -3e-7, 0.05, SERIES_THRESHOLD, -SERIES_THRESHOLD,
               math.nextafter(SERIES_THRESHOLD, 0.0), 1.3, -1.5]
    return special + [rng.uniform(-1.6, 1.6) for _ in range(n)] + [rng.uniform(-0.1, 0.1) for _ in range(n)]


@pytest.mark.parametrize("parameters", [
    {},  # defaults (units/coupling.py COUPLING)
    {"R8": 0.6e-3, "L8": 5e-3, "R9": 1.4e-3, "L9": 12e-3},
])
def test_c_and_python_coupling_agree(parameters, fmu_dir, tmp_path):
    rng = random.Random(6)
    py = Slave(unit_fmus.fmu_path("coupling", fmu_dir), tmp_path / "py", parameters)
    c = Slave(unit_fmus.fmu_path("coupling_c", fmu_dir), tmp_path / "c", parameters)
    R8 = parameters.get("R8", COUPLING.radius8)
    L8 = parameters.get("L8", COUPLING.length8)
    worst = 0.0
    try:
        for theta8, theta9 in zip(random_thetas(rng, 60), reversed(random_thetas(rng, 60))):
            inputs = dict(theta8=theta8, theta9=theta9, p8=rng.uniform(0, 1e6), p9=rng.uniform(0, 1e6))
            got_py, got_c = py(**inputs), c(**inputs)
            for a, b in zip(got_py, got_c):
                assert b == pytest.approx(a, rel=1e-12, abs=0.0), inputs
                if a:
                    worst = max(worst, abs(b - a) / abs(a))
            # and against the exact series. Above the threshold the closed form cancels twice
            # (cos - 1 ~ theta^2/2, then the bracket ~ theta^3/24 of terms ~ theta/2), so its
            # relative error grows like 24 eps / theta^4: ~2e-11 at theta = 0.1
            scale = 4.0 * R8 * R8 * L8 * inputs["p8"]
            eps = 2.0 ** -52
            tol = 1e-15 if abs(theta8) < SERIES_THRESHOLD else max(4e-15, 30 * eps / theta8 ** 4)
            assert got_c[0] == pytest.approx(scale * exact_bracket(theta8), rel=tol, abs=1e-300)
    finally:
        py.close()
        c.close()
    assert worst <= 1e-12


def test_c_coupling_is_odd_and_straightens(fmu_dir, tmp_path):
    c = Slave(unit_fmus.fmu_path("coupling_c", fmu_dir), tmp_path / "c", {})
    try:
        for theta in (1e-9, 0.07, 0.1, 0.8, 1.5):
            plus = c(theta8=theta, theta9=-theta, p8=2e5, p9=2e5)
            assert plus[0] < 0 < plus[1]  # opposes the bend
            assert plus[1] == -plus[0]  # odd in theta, exactly
        # small-angle limit: -theta^3/24 * 4 R^2 L P
        theta = 1e-3
        expected = -theta ** 3 / 24 * 4 * COUPLING.radius8 ** 2 * COUPLING.length8 * 2e5
        assert c(theta8=theta, theta9=0.0, p8=2e5, p9=0.0)[0] == pytest.approx(expected, rel=1e-6)
    finally:
        c.close()


def test_c_coupling_interface_matches_python_ports(fmu_dir):
    md_c = read_model_description(str(unit_fmus.fmu_path("coupling_c", fmu_dir)))
    md_py = read_model_description(str(unit_fmus.fmu_path("coupling", fmu_dir)))

    def table(md):
        return {v.name: (v.causality, v.variability, v.unit, v.description, v.start) for v in md.modelVariables}

    assert table(md_c) == table(md_py)
    ports = {p.name: p for p in CouplingUnit.PORTS}
    assert set(table(md_c)) == set(ports)
    for v in md_c.modelVariables:
        assert v.unit == ports[v.name].unit
        if ports[v.name].causality == "parameter":
            assert float(v.start) == ports[v.name].start


def test_c_coupling_refuses_bad_parameter(fmu_dir, tmp_path):
    with pytest.raises(Exception, match="fmi2ExitInitializationMode failed"):
        Slave(unit_fmus.fmu_path("coupling_c", fmu_dir), tmp_path / "c", {"R8": -1e-3})


# -- swapped into a closed loop run by the master ---------------------------------------------
# Arm (compliant wrist bent by constant commands), coupling, extruder and flow controller in
# the paper's loop: P_2 drives the coupling, tau_dis bends the wrist back, the wrist angles
# feed the coupling (the algebraic loop across two FMUs). No path unit exists yet, so this
# is not a whole paper case: constant joint commands stand in for the raster.
RECORDED = ["arm.theta8", "arm.theta9", "coupling.tau_dis8", "coupling.tau_dis9", "extruder.P_2",
            "extruder.Q_out"]


def closed_loop(tmp_path, fmu_dir, coupling_fmu: str):
    data = {
        "name": f"swap-{coupling_fmu}",
        "units": {
            "arm": {"fmu": str(fmu_dir / "arm.fmu"), "parameters": {"K": 0.003},
                    "start": {"theta8_cmd": 1.3, "theta9_cmd": -0.2}},
            "coupling": {"fmu": str(fmu_dir / coupling_fmu)},
            "extruder": {"fmu": str(fmu_dir / "extruder.fmu")},
            "flow_controller": {"fmu": str(fmu_dir / "flow_controller.fmu")},
        },
        "connections": [
            "arm.theta8 -> coupling.theta8", "arm.theta9 -> coupling.theta9",
            "coupling.tau_dis8 -> arm.tau_dis8", "coupling.tau_dis9 -> arm.tau_dis9",
            "extruder.P_2 -> coupling.p8", "extruder.P_2 -> coupling.p9",
            "flow_controller.Q_in -> extruder.Q_in", "extruder.Q_out -> flow_controller.Q_out",
        ],
        "stop": 2.0, "step": 0.01,
        "recording": {"variables": RECORDED},
    }
    path = tmp_path / f"{coupling_fmu}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / coupling_fmu
    result = execution.run(load(path), observers=[CsvRecorder(out)], logging_on=False)
    assert result.status == "ok", result.failure
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in ["time", *RECORDED]}


def test_c_coupling_swapped_in_gives_the_same_trajectories(tmp_path, fmu_dir):
    py = closed_loop(tmp_path, fmu_dir, "coupling.fmu")
    c = closed_loop(tmp_path, fmu_dir, "coupling_c.fmu")
    assert len(py["time"]) == len(c["time"]) == 201
    # the loop is live: pressure builds up, the wrist is bent and torqued
    assert max(py["extruder.P_2"]) > 1e5 and min(py["coupling.tau_dis8"]) < 0
    assert py["arm.theta8"][-1] < 1.3 - 0.05  # tau_dis straightens the compliant wrist
    for name in RECORDED:
        for a, b in zip(py[name], c[name]):
            assert b == pytest.approx(a, rel=1e-12, abs=1e-300), name


# -- a paper case with the C coupling swapped in ------------------------------------------------
PAPER_CASE = unit_fmus.PROJECT_DIR / "scenarios" / "case4.yaml"  # pulsed, compliant: most sensitive


def paper_case(tmp_path, fmu_dir, coupling_fmu: str, stop, step=None):
    """scenarios/case4.yaml with the given coupling FMU, run to stop [s] (None: whole case)
    at the communication step [s] (None: the scenario's)."""
    names = [u.name for u in loading.load(RunRequest(PAPER_CASE, fmu_dir=fmu_dir)).units]
    data = {"extends": str(PAPER_CASE), "plots": None,
            "units": {name: {"fmu": str(fmu_dir / (coupling_fmu if name == "coupling" else f"{name}.fmu"))}
                      for name in names}}
    path = tmp_path / f"case4_{coupling_fmu}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    sc = load(path, LoadOptions(stop=stop, step=step, output=str(tmp_path / coupling_fmu)))
    out = tmp_path / f"out_{coupling_fmu}"
    result = execution.run(sc, observers=[CsvRecorder(out)], logging_on=False)
    assert result.status == "ok", result.failure
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    return sc, {k: [float(r[k]) for r in rows] for k in rows[0]}


def assert_same_trajectories(py, c):
    assert py.keys() == c.keys()
    for name in py:
        assert len(py[name]) == len(c[name])
        for k, (a, b) in enumerate(zip(py[name], c[name])):
            assert b == pytest.approx(a, rel=1e-12, abs=1e-300), f"{name} at row {k}"


@pytest.mark.slow
def test_whole_paper_case_with_c_coupling_at_5ms(tmp_path, fmu_dir):
    """The whole of case IV (112 s) at a 5 ms step: equal to 1e-12 relative."""
    sc, py = paper_case(tmp_path, fmu_dir, "coupling.fmu", stop=None, step=0.005)
    _, c = paper_case(tmp_path, fmu_dir, "coupling_c.fmu", stop=None, step=0.005)
    assert len(py["time"]) == sc.n_steps // sc.recording.interval + 1
    assert min(py["coupling.tau_dis8"]) < 0 < max(py["extruder.P_2"])  # the coupling acts
    assert_same_trajectories(py, c)


@pytest.mark.slow
def test_whole_paper_case_with_c_coupling(tmp_path, fmu_dir):
    """The whole of case IV (112 s at a 1 ms step: minutes): equal to 1e-12 relative."""
    _, py = paper_case(tmp_path, fmu_dir, "coupling.fmu", stop=None)
    _, c = paper_case(tmp_path, fmu_dir, "coupling_c.fmu", stop=None)
    assert_same_trajectories(py, c)
