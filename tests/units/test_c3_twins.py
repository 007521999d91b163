"""The FMI 3.0 C twins ``<role>_c3`` (fmukit/c/fmi3_slave.c around the twins' sources)
against the FMI 2.0 twins ``<role>_c``.

An FMI 3.0 twin compiles the same model source (units/c_twins/<role>.c) with the same
compiler and flags as the FMI 2.0 twin; only the slave around the hooks differs, and it
passes the values through unchanged (a Float64 is the double an fmi2Real is). So every
output must equal the FMI 2.0 twin's bit for bit: the expected values are the FMI 2.0
twin's, whose agreement with the Python unit (and through it with the physics) is
tests/units/test_c_twins.py's subject; the coupling is also checked against the
bend-torque series directly. Driven through fmpy's FMU3Slave, simulate_fmu, our master,
an FMI 3.0 C host (tests/helpers/c/host3.c) with no Python in the process, and the win64
DLL under Wine.
"""
from __future__ import annotations

import csv
import importlib.metadata
import os
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Dict, List

import numpy as np
import pytest
import yaml
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fmukit import c_slave, twins
from units.catalogue import TWINS as TWINS_BY_ID
from tests.fmukit.test_c_host import series_torque
from tests.helpers import C_DIR, HOST_SOURCE, unit_fmus
from tests.units.test_c_twins import ROLES, TWINS, Case, Driven

HOST3_SOURCE = C_DIR / "host3.c"
STEP = 1e-3
CLEAN_ENV = {"PATH": "/usr/bin:/bin"}
MINGW = shutil.which(twins.MINGW_GCC)
WINE = shutil.which("wine")
#: FMI 2.0 type -> FMI 3.0 type of the same variable
FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def fmu(unit: str, fmu_dir) -> Path:
    return unit_fmus.fmu_path(unit, fmu_dir)


class Driven3:
    """One FMI 3.0 instance (fmpy FMU3Slave) with values set and read by name; the
    counterpart of test_c_twins.Driven, logging into ``records`` through its own callback."""

    def __init__(self, path: Path, where: Path, logging_on: bool = False, unzipdir: Path | None = None):
        self.records: List[tuple] = []
        self.logging_on = logging_on
        self.md = read_model_description(str(path))
        self.dir = str(unzipdir) if unzipdir else extract(str(path), unzipdir=str(where))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.slave = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=where.name)

    def instantiate(self) -> None:
        def log(env, status, category, message):
            self.records.append((int(status), category.decode(), message.decode()))
        self.slave.instantiate(loggingOn=self.logging_on, logMessage=log)

    def set(self, values: Dict[str, object]) -> None:
        for name, value in values.items():
            v = self.vars[name]
            setter = {"Float64": (self.slave.setFloat64, float), "Int32": (self.slave.setInt32, int),
                      "Boolean": (self.slave.setBoolean, bool), "String": (self.slave.setString, str)}[v.type]
            setter[0]([v.valueReference], [setter[1](value)])

    def get(self, names) -> List[float]:
        getters = {"Float64": self.slave.getFloat64, "Int32": self.slave.getInt32, "Boolean": self.slave.getBoolean}
        return [float(getters[self.vars[n].type]([self.vars[n].valueReference])[0]) for n in names]

    def start(self, case: Case) -> List[float]:
        self.instantiate()
        self.set(case.parameters)
        self.set(case.inputs(0.0))
        self.slave.enterInitializationMode(startTime=0.0)
        self.slave.exitInitializationMode()
        return self.get(self.outputs)

    def steps(self, case: Case, first: int, count: int) -> List[List[float]]:
        """Steps first .. first + count - 1 as Driven.run takes them: inputs, outputs, step."""
        rows = []
        for k in range(first, first + count):
            t = k * case.step
            self.set(case.inputs(t))
            rows.append(self.get(self.outputs))
            event, terminate, early, last = self.slave.doStep(t, case.step)
            assert (event, terminate, early) == (False, False, False) and last == t + case.step
        return rows

    def run(self, case: Case) -> np.ndarray:
        try:
            rows = [self.start(case), *self.steps(case, 0, case.steps), self.get(self.outputs)]
            self.slave.terminate()
            return np.array(rows)
        finally:
            self.slave.freeInstance()


# -- the same numbers as the FMI 2.0 twin ---------------------------------------------------------
@pytest.mark.parametrize("role", TWINS)
def test_c3_twin_equals_c_twin(role, fmu_dir, tmp_path):
    for n, case in enumerate(ROLES[role]):
        two = Driven(fmu(f"{role}_c", fmu_dir), tmp_path / f"c{n}")
        three = Driven3(fmu(f"{role}_c3", fmu_dir), tmp_path / f"c3{n}")
        assert three.outputs == two.outputs
        np.testing.assert_array_equal(three.run(case), two.run(case), err_msg=f"{role} case {n}")


def test_arm_c3_logs_the_saturation_warnings_of_arm_c(fmu_dir, tmp_path):
    """The arm's saturation onsets (test_c_twins' theta1 jumps): the same fmi3Warning
    messages, category and text, as the FMI 2.0 twin's fmi2Warning ones."""
    from tests.units.test_c_twins import ARM_SATURATION_CASES

    case = ARM_SATURATION_CASES["onsets, exact integrator"]
    two = Driven(fmu("arm_c", fmu_dir), tmp_path / "c", logging_on=True)
    three = Driven3(fmu("arm_c3", fmu_dir), tmp_path / "c3", logging_on=True)
    np.testing.assert_array_equal(three.run(case), two.run(case))
    warnings = [r for r in three.records if r[0] == 1]
    assert warnings and warnings == [r for r in two.records if r[0] == 1]


# -- the same interface, in FMI 3.0 terms ---------------------------------------------------------
def _attributes(v, fmi2: bool) -> tuple:
    return (v.name, v.valueReference, v.causality, v.variability, v.initial, v.description, v.start, v.unit,
            FMI3_TYPE[v.type] if fmi2 else v.type)


@pytest.mark.parametrize("role", TWINS)
def test_c3_twin_has_the_c_twin_variables(role, fmu_dir):
    """The FMI 2.0 twin's co-simulation variables (its model-exchange states and derivatives,
    appended after them, are not part of the co-simulation-only FMI 3.0 twin)."""
    two = read_model_description(str(fmu(f"{role}_c", fmu_dir)))
    three = read_model_description(str(fmu(f"{role}_c3", fmu_dir)))
    spec = TWINS_BY_ID[f"{role}_c"].model_exchange
    python_names = {v.name for v in read_model_description(str(fmu(role, fmu_dir))).modelVariables}
    added = {f"der({s.name})" for s in spec.states} | {s.name for s in spec.states} - python_names if spec else set()
    cosimulation = [v for v in two.modelVariables if v.name not in added]
    (time,) = [v for v in three.modelVariables if v.causality == "independent"]
    assert (time.name, time.type, time.variability, time.unit) == ("time", "Float64", "continuous", "s")
    assert time.valueReference == 1 + max(v.valueReference for v in cosimulation)
    assert [_attributes(v, False) for v in three.modelVariables if v is not time] == \
        [_attributes(v, True) for v in cosimulation]
    units = {u.name: (u.baseUnit.kg, u.baseUnit.m, u.baseUnit.s, u.baseUnit.rad) for u in two.unitDefinitions
             if any(v.unit == u.name for v in cosimulation)}
    assert {u.name: (u.baseUnit.kg, u.baseUnit.m, u.baseUnit.s, u.baseUnit.rad) for u in three.unitDefinitions} \
        == {**units, "s": (0, 0, 1, 0)}
    for attr in ("startTime", "stopTime", "stepSize", "tolerance"):
        assert getattr(three.defaultExperiment, attr) == getattr(two.defaultExperiment, attr), attr
    # the dependencies of co-simulation: the FMI 2.0 twin declares those of model exchange too
    feedthrough = unit_fmus.CATALOGUE.feedthrough(role)
    me_only = {o: set(i) - set(feedthrough.get(o, ())) for o, i in (spec.feedthrough if spec else {}).items()}
    deps = {o.variable.name: sorted({d.name for d in o.dependencies or []} - me_only.get(o.variable.name, set()))
            for o in two.outputs}
    assert {o.variable.name: sorted(d.name for d in o.dependencies or []) for o in three.outputs} == deps
    assert [u.variable.name for u in three.initialUnknowns] == \
        [u.variable.name for u in two.initialUnknowns if u.variable.name not in added]


@pytest.mark.parametrize("role", TWINS)
def test_c3_twin_model_description(role, fmu_dir):
    path = fmu(f"{role}_c3", fmu_dir)
    md = read_model_description(str(path))
    cs = md.coSimulation
    assert md.fmiVersion == "3.0" and cs.modelIdentifier == f"{role}_c3" and md.modelExchange is None
    assert md.guid != read_model_description(str(fmu(f"{role}_c", fmu_dir))).guid
    assert (cs.canGetAndSetFMUstate, cs.canSerializeFMUstate, cs.canHandleVariableCommunicationStepSize) == \
        (True, True, True)
    assert (cs.hasEventMode, cs.providesIntermediateUpdate, cs.mightReturnEarlyFromDoStep) == (False, False, False)
    assert md.generationTool == f"endo-am-cosim {importlib.metadata.version('endo-am-cosim')}"
    assert md.description.endswith(" [C twin of the Python unit, no Python]")
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
    assert f"binaries/x86_64-linux/{role}_c3.so" in names
    if MINGW:
        assert f"binaries/x86_64-windows/{role}_c3.dll" in names
    (config,) = md.buildConfigurations  # from sources/buildDescription.xml
    assert config.modelIdentifier == f"{role}_c3"
    files = config.sourceFileSets[0].sourceFiles
    assert "fmi3_slave.c" in files and f"{role}.c" in files
    assert all(f"sources/{name}" in names for name in files)


@pytest.mark.parametrize("role", TWINS)
def test_c3_twin_validates(role, fmu_dir):
    assert validate_fmu(str(fmu(f"{role}_c3", fmu_dir))) == []


@pytest.mark.parametrize("role", TWINS)
def test_c3_twin_rebuilt_from_its_sources(role, fmu_dir, tmp_path):
    """sources/ with buildDescription.xml is enough: fmpy's build_platform_binary (cmake,
    the FMI 3.0 headers fmpy ships) rebuilds the binary, which gives the shipped one's
    outputs (to 1e-14, the bound of the FMI 2.0 twins' rebuild: cmake's Release flags are
    not the kit's)."""
    from fmpy.build import build_platform_binary

    path = fmu(f"{role}_c3", fmu_dir)
    unzip = Path(extract(str(path), unzipdir=str(tmp_path / "rebuilt")))
    shutil.rmtree(unzip / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzip, build_dir=tmp_path / "cmake")
    assert (unzip / "binaries" / "x86_64-linux" / f"{role}_c3.so").is_file()
    case = ROLES[role][0]
    short = Case(case.parameters, case.inputs, min(case.steps, 500))
    rebuilt = Driven3(path, tmp_path / "r", unzipdir=unzip)
    assert Path(rebuilt.slave.dll._name).parent == unzip / "binaries" / "x86_64-linux"
    np.testing.assert_allclose(rebuilt.run(short), Driven3(path, tmp_path / "s").run(short), rtol=1e-14, atol=1e-300)


# -- fmpy's simulate_fmu ------------------------------------------------------------------------
@pytest.mark.parametrize("role", TWINS)
def test_c3_twin_simulates_in_fmpy(role, fmu_dir):
    """fmpy's own co-simulation loop (its default 1 ms step of the DefaultExperiment, to
    0.3 s): the FMI 2.0 twin's outputs."""
    outputs = [v.name for v in read_model_description(str(fmu(f"{role}_c", fmu_dir))).modelVariables
               if v.causality == "output"]
    runs = [simulate_fmu(str(fmu(f"{role}{suffix}", fmu_dir)), stop_time=0.3, output=outputs,
                         logger=lambda *args: None) for suffix in ("_c3", "_c")]
    assert len(runs[0]) == len(runs[1]) > 300
    for name in ["time", *outputs]:
        np.testing.assert_array_equal(runs[0][name], runs[1][name], err_msg=name)


@pytest.mark.parametrize("theta8, theta9", [(0.5, -1.3), (0.03, 1e-6)])
def test_coupling_c3_gives_the_bend_torque(theta8, theta9, fmu_dir):
    """Sec. II-C against the bracket's exact rational series (tests/fmukit/test_c_host.py)."""
    start = {"theta8": theta8, "theta9": theta9, "p8": 3.1e5, "p9": 2.2e5, "R8": 1.2e-3, "L8": 7e-3}
    path = str(fmu("coupling_c3", fmu_dir))
    result = simulate_fmu(path, stop_time=0.01, start_values=start, output=["tau_dis8", "tau_dis9"],
                          logger=lambda *args: None)
    defaults = {v.name: v.start for v in read_model_description(path).modelVariables}
    radius9, length9 = float(defaults["R9"]), float(defaults["L9"])
    assert result["tau_dis8"][-1] == pytest.approx(series_torque(theta8, 3.1e5, 1.2e-3, 7e-3), rel=1e-13, abs=0)
    assert result["tau_dis9"][-1] == pytest.approx(series_torque(theta9, 2.2e5, radius9, length9), rel=1e-13, abs=0)


# -- the C host, no Python in the process --------------------------------------------------------
def _host(compiler: str, source: Path, exe: Path) -> Path:
    subprocess.run([compiler, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{c_slave.FMI3_HEADERS}", str(source), "-o",
                    str(exe), *(["-ldl"] if compiler.endswith("gcc") and "mingw" not in compiler else [])],
                   check=True, capture_output=True, text=True)
    return exe


@pytest.fixture(scope="module")
def host3(tmp_path_factory):
    return _host(shutil.which("gcc"), HOST3_SOURCE, tmp_path_factory.mktemp("host3") / "host3")


def _host_values(md, case: Case) -> Dict[int, float]:
    """Float64 parameters and start inputs of a case as VR -> value (the hosts set those only)."""
    vars_ = {v.name: v for v in md.modelVariables}
    values = {**{k: v for k, v in case.parameters.items() if vars_[k].type in ("Real", "Float64")},
              **case.inputs(0.0)}
    return {vars_[k].valueReference: float(v) for k, v in values.items()}


def _host_args(binary: str, md, resources: str, case: Case, steps: int, outputs) -> List[str]:
    return [binary, md.guid, resources, repr(STEP), str(steps),
            *(f"{vr}={v!r}" for vr, v in _host_values(md, case).items()), "--",
            *(str(v.valueReference) for v in outputs)]


def _parse(proc, outputs) -> Dict[str, float]:
    assert proc.returncode == 0, f"host failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr[-3000:]}"
    lines = [line for line in proc.stdout.replace("\r", "").split("\n") if line]
    assert lines[-1] == "status ok"
    by_vr = {int(a): float(b) for a, b in (line.split() for line in lines[:-1])}
    return {v.name: by_vr[v.valueReference] for v in outputs}


def _held_inputs(driven, case: Case, steps: int) -> Dict[str, float]:
    """The host's call sequence through fmpy: Real parameters and the inputs at t = 0 set
    before initialisation, then steps with t accumulated as the host does (t += h)."""
    real = {k: v for k, v in {**case.parameters, **case.inputs(0.0)}.items() if isinstance(v, float)}
    constant = Case(real, lambda t: {}, steps)
    driven.start(constant)
    t = 0.0
    for _ in range(steps):
        driven.slave.doStep(t, STEP)
        t += STEP
    values = dict(zip(driven.outputs, driven.get(driven.outputs)))
    driven.slave.freeInstance()
    return values


@pytest.mark.parametrize("role", TWINS)
def test_c3_twin_runs_in_c_host_without_python(role, host3, fmu_dir, tmp_path):
    path = fmu(f"{role}_c3", fmu_dir)
    md = read_model_description(str(path))
    unzip = extract(str(path), unzipdir=str(tmp_path / "x"))
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]
    binary = os.path.join(unzip, "binaries", "x86_64-linux", f"{role}_c3.so")
    case, steps = ROLES[role][0], 200
    proc = subprocess.run([str(host3), *_host_args(binary, md, os.path.join(unzip, "resources") + os.sep, case,
                                                   steps, outputs)],
                          capture_output=True, text=True, timeout=120, env={**CLEAN_ENV, "LD_DEBUG": "files"})
    got = _parse(proc, outputs)
    loaded = [line for line in proc.stderr.splitlines() if "file=" in line]
    assert loaded and not any("python" in line.lower() for line in loaded), loaded
    expected = _held_inputs(Driven3(path, tmp_path / "fmpy"), case, steps)
    assert got == {v.name: expected[v.name] for v in outputs}


@pytest.mark.parametrize("role", TWINS)
def test_c3_twin_win64_under_wine(role, fmu_dir, tmp_path_factory, tmp_path):
    """The x86_64-windows DLL in the FMI 3.0 host under Wine against the FMI 2.0 twin's
    win64 DLL in the FMI 2.0 host (both built by mingw-w64 with its libm): equal."""
    if not (MINGW and WINE):
        pytest.skip(f"needs {twins.MINGW_GCC} and wine")
    hosts = tmp_path_factory.mktemp("hosts_win")
    got = {}
    for suffix, source, platform in (("_c3", HOST3_SOURCE, "x86_64-windows"), ("_c", HOST_SOURCE, "win64")):
        exe = _host(MINGW, source, hosts / f"host{suffix}.exe")
        path = fmu(f"{role}{suffix}", fmu_dir)
        md = read_model_description(str(path))
        unzip = str(extract(str(path), unzipdir=str(tmp_path / suffix)))
        outputs = [v for v in md.modelVariables if v.causality == "output" and v.type in ("Float64", "Real")]
        dll = "Z:" + os.path.join(unzip, "binaries", platform, f"{role}{suffix}.dll").replace("/", "\\")
        resources = ("Z:" + os.path.join(unzip, "resources").replace("/", "\\") + "\\" if suffix == "_c3"
                     else "file://" + unzip + "/resources")
        proc = subprocess.run(["wine", str(exe), *_host_args(dll, md, resources, ROLES[role][0], 200, outputs)],
                              capture_output=True, text=True, timeout=300, env={**os.environ, "WINEDEBUG": "-all"})
        got[suffix] = _parse(proc, outputs)
    assert got["_c3"] == got["_c"]


# -- FMU state ----------------------------------------------------------------------------------
@pytest.mark.parametrize("role", TWINS)
def test_c3_state_restore_and_serialisation_continue_the_run(role, fmu_dir, tmp_path):
    """FMU state taken after k steps, restored in the same instance and, serialised and
    deserialised, in a new one (of a binary loaded anew, initialised with the same
    parameters: the path twin keeps its plan, built from them at initialisation, outside
    the FMU state): the steps after it equal an uninterrupted run's."""
    case = ROLES[role][0]
    k, rest = 150, 100
    whole = Driven3(fmu(f"{role}_c3", fmu_dir), tmp_path / "whole").run(Case(case.parameters, case.inputs, k + rest))
    expected = whole[1 + k: 1 + k + rest]  # rows: after initialisation, then before each step

    d = Driven3(fmu(f"{role}_c3", fmu_dir), tmp_path / "saved")
    d.start(case)
    d.steps(case, 0, k)
    state = d.slave.getFMUState()
    data = d.slave.serializeFMUState(state)
    np.testing.assert_array_equal(d.steps(case, k, rest), expected)
    d.slave.setFMUState(state)  # back to step k
    np.testing.assert_array_equal(d.steps(case, k, rest), expected)
    d.slave.freeFMUState(state)
    d.slave.freeInstance()

    fresh = Driven3(fmu(f"{role}_c3", fmu_dir), tmp_path / "fresh")
    fresh.start(case)  # the state after initialisation, not the saved one
    restored = fresh.slave.deserializeFMUState(data)
    fresh.slave.setFMUState(restored)
    np.testing.assert_array_equal(fresh.steps(case, k, rest), expected)
    fresh.slave.freeFMUState(restored)
    fresh.slave.freeInstance()


def test_c3_refuses_a_foreign_serialised_state(fmu_dir, tmp_path):
    """A state of another twin, or of the same twin's FMI 2.0 FMU, is not one of its own."""
    from fmpy.fmi1 import FMICallException

    states = {}
    for unit in ("coupling_c3", "flow_controller_c3"):
        d = Driven3(fmu(unit, fmu_dir), tmp_path / unit)
        d.instantiate()
        state = d.slave.getFMUState()
        states[unit] = d.slave.serializeFMUState(state)
        d.slave.freeFMUState(state)
        d.slave.freeInstance()
    d = Driven(fmu("coupling_c", fmu_dir), tmp_path / "coupling_c")
    d.instantiate()
    state = d.slave.getFMUstate()
    states["coupling_c"] = d.slave.serializeFMUstate(state)
    d.slave.freeFMUstate(state)
    d.slave.freeInstance()
    d = Driven3(fmu("coupling_c3", fmu_dir), tmp_path / "target")
    d.instantiate()
    d.slave.freeFMUState(d.slave.deserializeFMUState(states["coupling_c3"]))  # its own: accepted
    for unit in ("coupling_c", "flow_controller_c3"):
        with pytest.raises(FMICallException):
            d.slave.deserializeFMUState(states[unit])
    assert any("not a state of this FMU" in r[2] for r in d.records), d.records
    d.slave.freeInstance()


# -- the paper cases from the FMI 3.0 twins ---------------------------------------------------------
def _results(tmp_path: Path, scenario: Path, fmus: Dict[str, Path], label: str) -> bytes:
    """results.csv of the scenario with its units' FMUs replaced (only ``fmu:`` changes)."""
    from master.engine import execution
    from master.engine.observers import CsvRecorder
    from master.engine.scenario import LoadOptions, load

    data = {"extends": str(scenario), "plots": None, "units": {u: {"fmu": str(p)} for u, p in fmus.items()}}
    path = tmp_path / f"{label}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / label
    result = execution.run(load(path, LoadOptions(output=str(tmp_path / f"o_{label}"))),
                           observers=[CsvRecorder(out)], logging_on=False)
    assert result.status == "ok", result.failure
    return (out / "results.csv").read_bytes()


@pytest.mark.slow  # two whole paper cases twice (about 30 s); the per-unit equality tests run by default
@pytest.mark.parametrize("case", ["case1_native", "case4_native"])
def test_paper_case_from_c3_twins_equals_c_twins(case, fmu_dir, tmp_path):
    """Case I (constant flow, stiff wrist) and case IV (pulsed, compliant) over their
    whole 112 s with every FMI 2.0 twin swapped for its FMI 3.0 twin: results.csv equal
    byte for byte."""
    scenario = unit_fmus.PROJECT_DIR / "scenarios" / f"{case}.yaml"
    with open(scenario) as f:
        native = yaml.safe_load(f)
    base = yaml.safe_load((scenario.parent / native["extends"]).read_text())
    units = {name: Path(spec["fmu"]).stem for name, spec in base["units"].items()}
    assert all(stem.endswith("_c") for stem in units.values()), units
    two = _results(tmp_path, scenario, {u: fmu(stem, fmu_dir) for u, stem in units.items()}, "fmi2")
    three = _results(tmp_path, scenario, {u: fmu(stem + "3", fmu_dir) for u, stem in units.items()}, "fmi3")
    rows = list(csv.reader(three.decode().splitlines()))
    assert len(rows) > 1000 and float(rows[-1][0]) == pytest.approx(112.0)
    assert three == two
