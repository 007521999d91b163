"""The C twins (fmukit/twins.py, units/c_twins/) against their Python units.

Each twin ``<role>_c`` must be a drop-in for the Python FMU ``<role>``: the same variable
list, the same numbers, and it must run with no Python at all.

Tolerance of the C-vs-Python comparison: both sides evaluate the same equations in the
same order in IEEE double precision, with the same libm (glibc) for exp, sin, cos, sqrt
on Linux; the C is compiled without -ffast-math and without FMA contraction (-std=c99),
so each output agrees to a few ulps per step. Over thousands of steps of a stable
(contracting) dynamics rounding does not grow, so we require, for every output y over
the whole run, max |y_C - y_Py| <= RTOL * max |y_Py| + ATOL with RTOL = 1e-12 (about
4500 ulps: margin for the few places numpy's vectorised kernels round differently from
glibc by one ulp) and ATOL = 1e-300 (outputs identically 0 on both sides). Where a role
needs more, its entry in ROLES says why.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from tests.helpers import HOST_SOURCE
from fmukit import c_slave, twins
from tests.helpers import unit_fmus

RTOL, ATOL = 1e-12, 1e-300
STEP = 1e-3
CLEAN_ENV = {"PATH": "/usr/bin:/bin"}
MINGW = shutil.which(twins.MINGW_GCC)
WINE = shutil.which("wine")


@dataclass
class Case:
    """How to drive one role: parameters, inputs u(t) (name -> value), number of steps."""

    parameters: Dict[str, object]
    inputs: Callable[[float], Dict[str, float]]
    steps: int
    rtol: float = RTOL
    step: float = STEP
    #: absolute tolerance of an output given the Python run (name -> column); None: rtol
    tolerance: Optional[Callable[[str, Dict[str, np.ndarray]], Optional[float]]] = None


def _coupling_inputs(t: float) -> Dict[str, float]:
    # angles sweeping +-1.5 rad through 0 (both sides of the series threshold), pressures
    # around the operating 300 kPa
    return {"theta8": 1.5 * math.sin(2.0 * math.pi * 0.4 * t), "theta9": 0.15 * math.cos(2.0 * math.pi * 0.9 * t),
            "p8": 3e5 * (1.0 + 0.5 * math.sin(5.0 * t)), "p9": 2e5 * (1.0 + 0.3 * math.cos(3.0 * t))}


def _flow_inputs(t: float) -> Dict[str, float]:
    # Q_ref steps between 0 and twice nominal, Q_out a smooth wave crossing above Q_ref
    # (so the clip at 0 is active part of the time)
    q_ref = 2e-9 * (1.0 + math.copysign(1.0, math.sin(2.0 * math.pi * 0.7 * t)))
    return {"Q_ref": q_ref, "Q_out": 2e-9 * (1.0 + 1.5 * math.sin(2.0 * math.pi * 1.3 * t))}


def _observer_inputs(t: float) -> Dict[str, float]:
    # Q_ref steps between 0 and twice nominal, a measured pressure rising and falling through
    # the operating few hundred kPa (the observer's correction works throughout)
    q_ref = 2e-9 * (1.0 + math.copysign(1.0, math.sin(2.0 * math.pi * 0.7 * t)))
    return {"Q_ref": q_ref, "P_meas": 2.3e5 * (1.0 - math.exp(-2.0 * t)) * (1.0 + 0.2 * math.sin(9.0 * t))}


#: mode 'observer': scipy's Pade expm against the twin's closed-form blocks (flow_controller.c)
OBSERVER_RTOL = 1e-11


#: extruder 'nonlinear': scipy's Radau (order 5) against the twin's SDIRK2 with step doubling,
#: both to the local tolerances rtol 1e-7, atol 1e-3 Pa (units/c_twins/extruder.c); over
#: these runs the global difference of the pressures stays within 100 rtol. A flow is Eq. (1)
#: of a pressure difference: Q' of P_r - P_1, about a fifth of P_r, with d ln Q / d ln dP
#: about 2 (n = 0.7 and the yield stress), so it carries about 10 times the pressures'
#: relative difference: NONLINEAR_FLOW_RTOL.
NONLINEAR_RTOL = 1e-5
NONLINEAR_FLOW_RTOL = 10 * NONLINEAR_RTOL


def _nonlinear_tolerance(name: str, py: Dict[str, np.ndarray]) -> Optional[float]:
    if name.startswith("Q_"):
        return NONLINEAR_FLOW_RTOL * float(np.max(np.abs(py[name]))) + ATOL
    return None


def _extruder_inputs(t: float) -> Dict[str, float]:
    # Q_in around nominal with a step down to 0 and back (pressures rise and fall)
    return {"Q_in": 0.0 if 1.5 <= t < 2.2 else 2e-9 * (1.0 + 0.5 * math.sin(2.0 * math.pi * 0.9 * t))}


def _extruder_nearly_empty(t: float) -> Dict[str, float]:
    # a 20 mm^3 reservoir drained at ~50 mm^3/s: the frozen-volume substeps go up to ~10
    return {"Q_in": 5e-8 * (1.0 + 0.2 * math.sin(2.0 * math.pi * 3.0 * t))}


def _sensor_inputs(t: float) -> Dict[str, float]:
    # pressures rising and falling around the operating few hundred kPa (a step down at
    # 1.5 s), wrist angles sweeping through 0
    return {"P_2": 0.0 if 1.5 <= t < 1.6 else 3e5 * (1.0 + 0.3 * math.sin(2.0 * math.pi * 0.7 * t)),
            "P_r": 5e5 * (1.0 + 0.2 * math.cos(3.0 * t)),
            "theta8": 1.3 * math.sin(2.0 * math.pi * 0.4 * t), "theta9": -0.2 + 0.1 * math.cos(5.0 * t)}


def _compensator_inputs(t: float) -> Dict[str, float]:
    # desired wrist angles with their exact rates (through the series threshold of b and
    # b'), a pressure with noise-like wiggles, measured angles off the desired ones
    w8, w9 = 2.0 * math.pi * 0.4, 2.0 * math.pi * 0.9
    return {"theta8_des": 1.3 * math.sin(w8 * t), "theta8_dot_des": 1.3 * w8 * math.cos(w8 * t),
            "theta9_des": 0.25 * math.cos(w9 * t), "theta9_dot_des": -0.25 * w9 * math.sin(w9 * t),
            "theta8_meas": 1.3 * math.sin(w8 * t) + 0.02, "theta9_meas": 0.25 * math.cos(w9 * t) - 0.05,
            "P_meas": 3e5 * (1.0 + 0.3 * math.sin(2.0 * math.pi * 0.7 * t) + 0.01 * math.sin(900.0 * t))}


def _no_inputs(t: float) -> Dict[str, float]:
    return {}


def _path_tolerance(speed: float) -> Callable[[str, Dict[str, np.ndarray]], Optional[float]]:
    """Joint rates and accelerations are the spline's derivatives over the IK grid step
    dt = sample_spacing / speed. The IK samples agree to a few ulps only (numpy's
    vectorised sin, cos, arctan2, arccos round differently from glibc's by up to an ulp;
    the pose channels, computed without them, agree exactly), and the spline turns a
    sample difference delta into rate differences ~ 3 delta / dt and acceleration
    differences ~ 12 delta / dt^2. So with delta <= 1e-14 max|q| (45 ulps of margin):
    |dq_dot| <= 1e-14 max|q| / dt, |dq_ddot| <= 1e-14 max|q| / dt^2 (rates ~1e-12 and
    accelerations ~1e-9 relative at the default 5 ms grid). Rotation entries and normal
    components are parts of unit vectors: RTOL absolute (an entry that is 0 up to
    cancellation, as R31_des ~ 1e-17, carries the rounding of the vector). Other values
    at RTOL."""
    from units.path import PATH_PARAMETERS

    dt = PATH_PARAMETERS.sample_spacing / speed

    def tolerance(name, py):
        for suffix, power in (("_ddot_cmd", 2), ("_dot_cmd", 1)):
            if name.endswith(suffix):
                q = py[name[: -len(suffix)] + "_cmd"]
                return 1e-14 * float(np.max(np.abs(q))) / dt ** power + ATOL
        if (name.startswith("R") and name.endswith("_des")) or name.startswith("n_"):
            return RTOL
        return None
    return tolerance


#: a pose near the path's start [rad, m]: theta1..theta5, d6, theta7..theta9
ARM_POSE = (1.2569, -1.4036, 3.498, -1.5158, -2.434, 0.0913, 2.7587, 1.2653, -1.4015)
_RIGID = ("theta1", "theta2", "theta3", "theta4", "theta5", "d6")
_WRIST = ("theta7", "theta8", "theta9")


def _arm_inputs(amplitude: float = 0.05, jump_at: float | None = None):
    """Smooth commands q0 + A sin(w t + phase) with their exact rates and accelerations
    (a different frequency per joint), wrist commands and rates, and disturbance torques
    of the size the coupling gives; optionally a jump of 0.3 rad in theta1_cmd at jump_at
    (the controller saturates: the step is redone by RK4 on the saturated dynamics)."""
    def inputs(t: float) -> Dict[str, float]:
        u = {}
        for k, name in enumerate(_RIGID + _WRIST):
            a = amplitude * (0.2 if name == "d6" else 1.0)
            w = 2.0 * math.pi * (0.3 + 0.11 * k)
            u[f"{name}_cmd"] = ARM_POSE[k] + a * math.sin(w * t + 0.3 * k)
            u[f"{name}_dot_cmd"] = a * w * math.cos(w * t + 0.3 * k)
            if name in _RIGID:
                u[f"{name}_ddot_cmd"] = -a * w * w * math.sin(w * t + 0.3 * k)
        if jump_at is not None and t >= jump_at:
            u["theta1_cmd"] += 0.3
        u["tau_dis8"] = -2e-3 * (1.0 + 0.3 * math.sin(3.0 * t))
        u["tau_dis9"] = 1e-3 * math.cos(2.0 * t)
        return u
    return inputs


ROLES: Dict[str, List[Case]] = {
    "coupling": [
        Case({}, _coupling_inputs, 3000),
        Case({"R8": 0.5e-3, "L9": 12e-3}, _coupling_inputs, 500),
    ],
    "flow_controller": [
        Case({}, _flow_inputs, 3000),
        Case({"gain": 2.5, "feedforward": 0.0, "allow_retraction": True}, _flow_inputs, 1000),
        # the observer on P_2 and on P_r (re-discretised as its displaced volume grows), another omega
        Case({"mode": "observer"}, _observer_inputs, 3000, rtol=OBSERVER_RTOL),
        Case({"mode": "observer", "measured": "P_r", "observer_omega": 3.0, "allow_retraction": True},
             _observer_inputs, 3000, rtol=OBSERVER_RTOL),
        Case({"mode": "observer", "measured": "P_r"}, _observer_inputs, 400, step=0.02, rtol=OBSERVER_RTOL),
    ],
    "extruder": [
        Case({}, _extruder_inputs, 3000),
        Case({"V0r": 2e-8, "start_steady": True, "tau0": 50.0, "n": 0.9, "Q_nominal": 5e-8}, _extruder_nearly_empty,
             300),
        Case({"P_r_start": 4e5, "P_1_start": 1e5, "V_in_start": 1e-7, "radius2": 2e-4}, _extruder_inputs, 500),
        # the affine model from rest (its backflow at P = 0) and from its steady state
        Case({"resistance_model": "affine"}, _extruder_inputs, 3000),
        Case({"resistance_model": "affine", "start_steady": True, "tau0": 50.0, "Q_nominal": 5e-9}, _extruder_inputs,
             1000),
        # the nonlinear model flowing (from its steady state: the drop to Q_in = 0 at 1.5 s stops
        # the outlet flow at the yield drops) and from a start below the yield drops
        Case({"resistance_model": "nonlinear", "start_steady": True}, _extruder_inputs, 3000, rtol=NONLINEAR_RTOL,
             tolerance=_nonlinear_tolerance),
        Case({"resistance_model": "nonlinear", "P_r_start": 2e5, "P_1_start": 5e4}, _extruder_inputs, 1000,
             step=0.01, rtol=NONLINEAR_RTOL, tolerance=_nonlinear_tolerance),
        # communication steps of 0.25 s: the internal steps, so the error control, set the accuracy
        Case({"resistance_model": "nonlinear", "start_steady": True}, _extruder_inputs, 40, step=0.25,
             rtol=NONLINEAR_RTOL, tolerance=_nonlinear_tolerance),
    ],
    "sensor": [
        # noise on every channel (numpy's PCG64 and ziggurat, draw for draw), quantisation
        Case({"pressure_noise": 2e3, "pressure_quantum": 500.0, "angle_noise": 1e-3, "angle_quantum": 1e-4,
              "pressure_lag": 5e-3}, _sensor_inputs, 3000),
        # the reservoir pressure, a sample period not a multiple of the step, another seed, no lag
        Case({"pressure_source": "P_r", "sample_period": 2.5e-3, "seed": 7, "pressure_noise": 1e3,
              "angle_lag": 0.0, "pressure_lag": 0.0}, _sensor_inputs, 2000),
        # a sample period shorter than the step (instants skipped), the ideal default sensor
        Case({"sample_period": 4e-4}, _sensor_inputs, 500),
        # many draws (the ziggurat's rare wedge and tail paths): 60000 per channel
        Case({"pressure_noise": 1e3, "angle_noise": 1e-2, "seed": 123}, _sensor_inputs, 60000),
    ],
    "compensator": [
        Case({}, _compensator_inputs, 3000),
        # filter, integral feedback hitting its limit, model off the plant
        Case({"pressure_filter": 0.05, "feedback_gain": 20.0, "feedback_limit": 0.01, "R_hat": 1.3e-3,
              "K_hat": 0.002, "pressure_scale": 0.6}, _compensator_inputs, 3000),
        # no feedforward: the commands are the desired angles (plus the integral)
        Case({"feedforward": False, "feedback_gain": 5.0}, _compensator_inputs, 1000),
    ],
    "path": [
        # the start: dwell, ramp up, first row (1 ms steps)
        Case({"dwell": 0.5}, _no_inputs, 3000, tolerance=_path_tolerance(10e-3)),
        # a whole coarse pulsed raster, its end and the hold after it (20 ms steps)
        Case({"pitch": 5e-3, "speed": 20e-3, "dwell": 1.0, "flow_pattern": 1, "standoff": 1e-3}, _no_inputs,
             1800, step=0.02, tolerance=_path_tolerance(20e-3)),
    ],
    "arm": [
        # the paper's configuration: exact integrator, massless spring wrist, jerk estimate
        Case({}, _arm_inputs(), 3000),
        # saturation (RK4 fallback), dynamic wrist, no derivative estimate
        Case({"derivative_estimate": 0, "wrist_inertia": 2e-6, "wrist_damping": 1e-3, "K8": 0.003},
             _arm_inputs(jump_at=0.2), 600),
        # RK4 in every step, two substeps, underdamped controller
        Case({"integrator": "rk4", "substeps": 2, "ctrl_zeta": 0.7, "ctrl_omega": 30.0}, _arm_inputs(0.1), 600),
    ],
}
TWINS = [r for r in ROLES if f"{r}_c" in unit_fmus.TWINS]


# -- driving an FMU through fmpy --------------------------------------------------------------
class Driven:
    """One FMU instance (fmpy FMU2Slave) with values set and read by name.

    It logs through its own callbacks (messages in ``messages``), not fmpy's module-level
    default ones, whose logger proxy may point at a callback another test let go.
    logging_on: instantiate with loggingOn (pythonfmu passes no message on without it,
    the C slave its warnings and errors always)."""

    def __init__(self, fmu: Path, where: Path, unzipdir: str | None = None, logging_on: bool = False):
        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
            fmi2CallbackFreeMemoryTYPE
        from fmpy import calloc, free

        self.logging_on = logging_on
        self.messages: List[str] = []
        #: (fmi2Status, category, message) of every message, in order
        self.records: List[Tuple[int, str, str]] = []

        def logger(env, name, status, category, message):
            text = message.decode("utf-8", "replace")
            self.messages.append(text)
            self.records.append((int(status), category.decode("utf-8", "replace"), text))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.md = read_model_description(str(fmu))
        self.dir = unzipdir or extract(str(fmu), unzipdir=str(where))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=where.name)
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]

    def instantiate(self) -> None:
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=self.logging_on)

    def set(self, values: Dict[str, object]) -> None:
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.slave.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                self.slave.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self.slave.setBoolean([v.valueReference], [bool(value)])
            else:
                self.slave.setString([v.valueReference], [str(value)])

    def get(self, names) -> List[float]:
        """Values of the named variables (one fmi2Get call per type)."""
        by_type = {}
        for k, name in enumerate(names):
            by_type.setdefault(self.vars[name].type, []).append(k)
        out = [0.0] * len(names)
        for kind, positions in by_type.items():
            get = {"Real": self.slave.getReal, "Integer": self.slave.getInteger,
                   "Boolean": self.slave.getBoolean}[kind]
            for k, value in zip(positions, get([self.vars[names[k]].valueReference for k in positions])):
                out[k] = float(value)
        return out

    def run(self, case: Case) -> np.ndarray:
        """Outputs after initialisation and after every step: array (steps + 1, outputs).

        Inputs u(t_k) are set at every communication point t_k, then the outputs are read
        (so direct feedthrough shows), then the step t_k -> t_k + h is taken.
        """
        self.instantiate()
        try:
            self.set(case.parameters)
            self.set(case.inputs(0.0))
            self.slave.setupExperiment(startTime=0.0)
            self.slave.enterInitializationMode()
            self.slave.exitInitializationMode()
            rows = [self.get(self.outputs)]
            for k in range(case.steps):
                t = k * case.step
                self.set(case.inputs(t))
                rows.append(self.get(self.outputs))
                self.slave.doStep(t, case.step)
            rows.append(self.get(self.outputs))
            self.slave.terminate()
            return np.array(rows)
        finally:
            self.slave.freeInstance()


def compare(c: np.ndarray, py: np.ndarray, names, case: Case) -> Dict[str, float]:
    """Relative max difference per output (to the output's max |y|); asserts each is
    within the case's tolerance."""
    worst = {}
    columns = {name: py[:, k] for k, name in enumerate(names)}
    for k, name in enumerate(names):
        scale = float(np.max(np.abs(py[:, k])))
        diff = float(np.max(np.abs(c[:, k] - py[:, k])))
        worst[name] = diff / scale if scale > 0 else diff
        tol = case.tolerance(name, columns) if case.tolerance else None
        tol = case.rtol * scale + ATOL if tol is None else tol
        assert diff <= tol, f"{name}: max |C - Py| = {diff:.3e} > {tol:.3e}, max |Py| = {scale:.3e}"
    return worst


def fmu(unit: str, fmu_dir) -> Path:
    return unit_fmus.fmu_path(unit, fmu_dir)


# -- (1) the same numbers ---------------------------------------------------------------------
@pytest.mark.parametrize("role", TWINS)
def test_c_twin_equals_python_twin(role, fmu_dir, tmp_path, record_property):
    for n, case in enumerate(ROLES[role]):
        py = Driven(fmu(role, fmu_dir), tmp_path / f"py{n}")
        c = Driven(fmu(f"{role}_c", fmu_dir), tmp_path / f"c{n}")
        assert c.outputs == py.outputs
        worst = compare(c.run(case), py.run(case), py.outputs, case)
        record_property(f"case{n}_max_rel_diff", max(worst.values()))
        print(f"{role} case {n}: max relative difference C vs Python {max(worst.values()):.3e} "
              f"({max(worst, key=worst.get)})")


# -- the same interface -----------------------------------------------------------------------
def _variables(path: Path):
    """Every ScalarVariable's attributes and its type element's (tag, attributes), in order."""
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    return [(sv.attrib, [(child.tag, child.attrib) for child in sv])
            for sv in root.find("ModelVariables").findall("ScalarVariable")]


@pytest.mark.parametrize("role", TWINS)
def test_c_twin_has_the_python_variables(role, fmu_dir):
    """The Python unit's variables first, then its model-exchange states that the Python unit
    has no variable for and one der(state) per state (locals)."""
    twin, python = _variables(fmu(f"{role}_c", fmu_dir)), _variables(fmu(role, fmu_dir))
    assert twin[:len(python)] == python
    spec = unit_fmus.CATALOGUE.twins[f"{role}_c"].model_exchange
    names = {attrs["name"] for attrs, _ in python}
    added = [s.name for s in spec.states if s.name not in names] if spec else []
    derivatives = [f"der({s.name})" for s in spec.states] if spec else []
    assert [attrs["name"] for attrs, _ in twin[len(python):]] == added + derivatives
    assert all(attrs["causality"] == "local" for attrs, _ in twin[len(python):])


@pytest.mark.parametrize("role", TWINS)
def test_c_twin_model_description(role, fmu_dir):
    md = read_model_description(str(fmu(f"{role}_c", fmu_dir)))
    assert md.defaultExperiment.stepSize == "0.001" or float(md.defaultExperiment.stepSize) == STEP
    with zipfile.ZipFile(fmu(f"{role}_c", fmu_dir)) as archive:
        names = archive.namelist()
    sources = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert sources and all(f"sources/{s}" in names for s in sources)
    assert f"binaries/linux64/{role}_c.so" in names
    if MINGW:
        assert f"binaries/win64/{role}_c.dll" in names
    feedthrough = unit_fmus.CATALOGUE.feedthrough(role)
    spec = unit_fmus.CATALOGUE.twins[f"{role}_c"].model_exchange
    me_feedthrough = spec.feedthrough if spec else {}
    for out in md.outputs:  # dependencies="" (no direct feedthrough) reads as []
        deps = sorted(d.name for d in (out.dependencies or []))
        name = out.variable.name  # both interfaces' (model exchange may feed more through)
        assert deps == sorted({*feedthrough.get(name, ()), *me_feedthrough.get(name, ())}), name


# -- (3) validation ---------------------------------------------------------------------------
@pytest.mark.parametrize("role", TWINS)
def test_c_twin_validates(role, fmu_dir):
    assert validate_fmu(str(fmu(f"{role}_c", fmu_dir))) == []


# -- (2) no Python in the process -------------------------------------------------------------
@pytest.fixture(scope="module")
def host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("twin_host") / "host"
    subprocess.run([shutil.which("gcc"), "-O2", "-Wall", f"-I{c_slave.FMI2_HEADERS}", str(HOST_SOURCE),
                    "-o", str(exe), "-ldl"], check=True, capture_output=True, text=True)
    return exe


@pytest.fixture(scope="module")
def host_exe(tmp_path_factory):
    if not (MINGW and WINE):
        pytest.skip(f"needs {twins.MINGW_GCC} and wine")
    exe = tmp_path_factory.mktemp("twin_host_win") / "host.exe"
    subprocess.run([MINGW, "-O2", "-Wall", f"-I{c_slave.FMI2_HEADERS}", str(HOST_SOURCE), "-o", str(exe)],
                   check=True, capture_output=True, text=True)
    return exe


def host_values(md, case: Case) -> Dict[int, float]:
    """Real parameters and start inputs of a case as VR -> value (the host sets Reals only)."""
    vars_ = {v.name: v for v in md.modelVariables}
    values = {**{k: v for k, v in case.parameters.items() if vars_[k].type == "Real"}, **case.inputs(0.0)}
    return {vars_[k].valueReference: float(v) for k, v in values.items()}


def host_args(binary: str, md, resources: str, case: Case, steps: int, outputs) -> List[str]:
    return [binary, md.guid, resources, repr(STEP), str(steps),
            *(f"{vr}={v!r}" for vr, v in host_values(md, case).items()), "--",
            *(str(v.valueReference) for v in outputs)]


def parse_host(proc, outputs) -> Dict[str, float]:
    assert proc.returncode == 0, f"host failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr[-3000:]}"
    lines = [line for line in proc.stdout.replace("\r", "").split("\n") if line]
    assert lines[-1] == "status ok"
    by_vr = {int(a): float(b) for a, b in (line.split() for line in lines[:-1])}
    return {v.name: by_vr[v.valueReference] for v in outputs}


def fmpy_held_inputs(path: Path, where: Path, case: Case, steps: int) -> Dict[str, float]:
    """The host's call sequence through fmpy: Real parameters and the inputs at t = 0 set
    before initialisation, then steps with t accumulated as the host does (t += h)."""
    d = Driven(path, where)
    d.instantiate()
    try:
        d.set({**case.parameters, **case.inputs(0.0)})
        d.slave.setupExperiment(startTime=0.0)
        d.slave.enterInitializationMode()
        d.slave.exitInitializationMode()
        t = 0.0
        for _ in range(steps):
            d.slave.doStep(t, STEP)
            t += STEP
        values = dict(zip(d.outputs, d.get(d.outputs)))
        d.slave.terminate()
        return values
    finally:
        d.slave.freeInstance()


@pytest.mark.parametrize("role", TWINS)
def test_c_twin_runs_without_python(role, host, fmu_dir, tmp_path):
    path = fmu(f"{role}_c", fmu_dir)
    md = read_model_description(str(path))
    unzip = extract(str(path), unzipdir=str(tmp_path / "x"))
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    binary = os.path.join(unzip, "binaries", "linux64", f"{role}_c.so")
    ldd = subprocess.run(["ldd", binary], capture_output=True, text=True).stdout
    assert "python" not in ldd.lower(), ldd
    case = ROLES[role][0]  # the host sets Reals only: the first case has Real parameters only
    assert all(isinstance(v, float) for v in case.parameters.values())
    steps = 200
    proc = subprocess.run([str(host), *host_args(binary, md, "file://" + os.path.join(unzip, "resources"), case,
                                                 steps, outputs)],
                          capture_output=True, text=True, timeout=120, env={**CLEAN_ENV, "LD_DEBUG": "files"})
    got = parse_host(proc, outputs)
    loaded = [line for line in proc.stderr.splitlines() if "file=" in line]
    assert loaded and not any("python" in line.lower() for line in loaded), loaded
    expected = fmpy_held_inputs(path, tmp_path / "fmpy", case, steps)
    for v in outputs:
        assert got[v.name] == pytest.approx(expected[v.name], rel=1e-15, abs=1e-300), v.name


# -- (4) the FMU rebuilt from its sources/ -----------------------------------------------------
@pytest.mark.parametrize("role", TWINS)
def test_c_twin_rebuilt_from_sources(role, fmu_dir, tmp_path):
    from fmpy.build import build_platform_binary

    path = fmu(f"{role}_c", fmu_dir)
    unzip = Path(extract(str(path), unzipdir=str(tmp_path / "rebuilt")))
    shutil.rmtree(unzip / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzip, build_dir=tmp_path / "cmake")
    assert (unzip / "binaries" / "linux64" / f"{role}_c.so").is_file()
    case = ROLES[role][0]
    short = Case(case.parameters, case.inputs, min(case.steps, 500))
    rebuilt = Driven(path, tmp_path / "r", unzipdir=str(unzip)).run(short)
    shipped = Driven(path, tmp_path / "s").run(short)
    np.testing.assert_allclose(rebuilt, shipped, rtol=1e-14, atol=1e-300)


# -- (5) the win64 binary under Wine ----------------------------------------------------------
@pytest.mark.parametrize("role", TWINS)
def test_c_twin_win64_under_wine(role, host_exe, fmu_dir, tmp_path):
    """The tolerances of the C-vs-Python comparison: mingw-w64's libm may round exp, sin,
    cos, atan2 differently from glibc by an ulp, as numpy's kernels do (see the module
    docstring and the roles' tolerances)."""
    path = fmu(f"{role}_c", fmu_dir)
    md = read_model_description(str(path))
    unzip = str(extract(str(path), unzipdir=str(tmp_path / "x")))
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    dll = "Z:" + os.path.join(unzip, "binaries", "win64", f"{role}_c.dll").replace("/", "\\")
    case = ROLES[role][0]
    steps = 200
    proc = subprocess.run(["wine", str(host_exe), *host_args(dll, md, "file://" + unzip + "/resources", case,
                                                              steps, outputs)],
                          capture_output=True, text=True, timeout=120, env={**os.environ, "WINEDEBUG": "-all"})
    got = parse_host(proc, outputs)
    expected = fmpy_held_inputs(path, tmp_path / "fmpy", case, steps)
    columns = {name: np.array([value]) for name, value in expected.items()}
    for v in outputs:
        tol = case.tolerance(v.name, columns) if case.tolerance else None
        tol = RTOL * abs(expected[v.name]) + ATOL if tol is None else tol
        assert abs(got[v.name] - expected[v.name]) <= tol, (v.name, got[v.name], expected[v.name])


# -- role-specific ----------------------------------------------------------------------------
def _theta1_jumps(t: float) -> Dict[str, float]:
    """theta1_cmd 0.3 rad above the start pose for 0.4 s, back for 0.4 s, and so on (the
    other commands at their start values, the start pose at rest): each jump saturates
    theta1 while the arm accelerates and again while it brakes, so there are more onsets
    than the arm logs."""
    from units.path import START_COMMAND

    return {"theta1_cmd": START_COMMAND[0] + (0.3 if math.floor(t / 0.4 + 1e-9) % 2 == 0 else 0.0)}


def _unholdable_pose(t: float) -> Dict[str, float]:
    """The outstretched pose theta2 cannot hold against gravity (tests/units/test_defaults.py),
    commanded from the start."""
    from tests.units.test_defaults import REACH_OUT

    return {f"{name}_cmd": value for name, value in REACH_OUT.items()}


def _rotation_tolerance(name: str, py: Dict[str, np.ndarray]) -> Optional[float]:
    """Rotation entries are parts of unit vectors: RTOL absolute (at the start pose R31 is 0
    up to cancellation, ~3e-16, and carries the rounding of the vector). Other outputs at RTOL."""
    return RTOL if name[0] == "R" and name[1:].isdigit() else None


FMI2_WARNING = 1  # fmi2Status
ARM_SATURATION_CASES = {
    "onsets, exact integrator": Case({}, _theta1_jumps, 3200, tolerance=_rotation_tolerance),
    "onsets, rk4 integrator": Case({"integrator": "rk4"}, _theta1_jumps, 3200, tolerance=_rotation_tolerance),
    "saturated at initialisation": Case({}, _unholdable_pose, 200, tolerance=_rotation_tolerance),
}


@pytest.mark.parametrize("name", ARM_SATURATION_CASES)
def test_arm_c_reports_saturation_as_the_python_arm(name, fmu_dir, tmp_path):
    """arm_c gives the Python arm's outputs (all of them, saturated and saturated_joints
    exactly) from initialisation on, and logs the same warnings: one fmi2Warning (category logStatusWarning) per onset
    (step whose flag goes 0 -> 1), naming the joints, their demand, the limit and the time,
    at most MAX_SATURATION_WARNINGS, the last one saying so. The texts are compared
    exactly: the demands are printed to 4 significant digits and agree to ~1e-15."""
    from units.arm_fmu import MAX_SATURATION_WARNINGS

    case = ARM_SATURATION_CASES[name]
    py = Driven(fmu("arm", fmu_dir), tmp_path / "py", logging_on=True)
    c = Driven(fmu("arm_c", fmu_dir), tmp_path / "c", logging_on=True)
    out_py, out_c = py.run(case), c.run(case)
    compare(out_c, out_py, py.outputs, case)
    flags = {}
    for label in ("saturated", "saturated_joints"):
        k = py.outputs.index(label)
        assert (out_c[:, k] == out_py[:, k]).all(), label
        flags[label] = out_py[:, k]
    # rows: after initialisation, then before every step and after the last one
    per_step = flags["saturated"][2:]  # after each step
    assert len(per_step) == case.steps
    onsets = int(per_step[0] != 0) + int(np.count_nonzero(np.diff(per_step) > 0))
    warnings_py = [r for r in py.records if r[0] == FMI2_WARNING]
    warnings_c = [r for r in c.records if r[0] == FMI2_WARNING]
    assert warnings_c == warnings_py
    assert len(warnings_c) == min(onsets, MAX_SATURATION_WARNINGS) > 0
    assert all(category == "logStatusWarning" for _, category, _ in warnings_c)
    assert [r for r in c.records if r[0] > FMI2_WARNING] == []
    if name == "saturated at initialisation":
        assert flags["saturated"][0] == 1 and flags["saturated_joints"][0] == 2  # theta2
        assert warnings_c[0][2].startswith("arm: torque saturation from t = 0 s ")
    else:
        assert onsets > MAX_SATURATION_WARNINGS
        assert flags["saturated"][0] == 0 and set(flags["saturated_joints"][2:]) == {0, 1}  # theta1
        assert "Further onsets are not logged" in warnings_c[-1][2]


# -- every twin at once, in a paper case ------------------------------------------------------
def _case4(tmp_path: Path, fmu_dir: Path, suffix: str, stop: float) -> Dict[str, np.ndarray]:
    """scenarios/case4.yaml (pulsed, compliant) with the FMUs fmu_dir/<role><suffix>.fmu,
    run to stop [s] at its 1 ms step; the recorded columns."""
    import csv

    import yaml

    from master.engine import execution, loading
    from master.engine.observers import CsvRecorder
    from master.engine.request import RunRequest
    from master.engine.scenario import LoadOptions, load

    case = unit_fmus.PROJECT_DIR / "scenarios" / "case4.yaml"
    data = {"extends": str(case), "plots": None,   # only the FMUs change
            "units": {u.name: {"fmu": str(fmu_dir / f"{u.name}{suffix}.fmu")}
                      for u in loading.load(RunRequest(case, fmu_dir=fmu_dir)).units}}
    path = tmp_path / f"case4{suffix}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / f"out{suffix}"
    result = execution.run(load(path, LoadOptions(stop=stop, output=str(tmp_path / f"o{suffix}"))),
                           observers=[CsvRecorder(out)], logging_on=False)
    assert result.status == "ok", result.failure
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.skipif(len(TWINS) < len(ROLES), reason="needs a twin of every unit of the paper cases")
def test_all_twins_swapped_into_a_paper_case(fmu_dir, tmp_path):
    """Case IV's first 3 s (dwell, flow rising, motion starting) with every FMU swapped for
    its C twin (only ``fmu:`` changes): the same trajectories. The path's commands keep
    the spline-derivative tolerance of the path twin; everything the loop computes from
    them (arm joints and tip, flows, pressures, torques) agrees to 1e-12 relative: the
    tracking loop filters the commands' acceleration differences (~1e-10 m/s^2 at most)
    by 1/K_p."""
    py = _case4(tmp_path, fmu_dir, "", 3.0)
    c = _case4(tmp_path, fmu_dir, "_c", 3.0)
    assert py.keys() == c.keys() and len(py["time"]) == len(c["time"]) > 100
    assert max(py["extruder.P_2"]) > 1e4  # the loop is live
    commands = {name.split(".", 1)[1]: column for name, column in py.items() if name.startswith("arm.")}
    tolerance = _path_tolerance(10e-3)
    for name in py:
        scale = float(np.max(np.abs(py[name])))
        tol = tolerance(name.split(".", 1)[1], commands) if name.endswith("_cmd") else None
        tol = RTOL * scale + ATOL if tol is None else tol
        diff = float(np.max(np.abs(c[name] - py[name])))
        assert diff <= tol, f"{name}: max |C - Py| = {diff:.3e} > {tol:.3e}"
