"""Our FMUs run in a host that is not Python: tests/helpers/c/host.c, compiled here with gcc.

The host dlopens the extracted FMU binary, instantiates it with the resources URI, sets
Real values, initialises, steps and prints outputs read by value reference (the VRs are
resolved by name from modelDescription.xml here). It runs in a clean environment (no
venv on PATH, no PYTHON* variables), as a collaborator's C tool would.
"""
from __future__ import annotations

import math
import os
from fractions import Fraction
import shutil
import subprocess

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from tests.helpers import HOST_SOURCE, hand_made_venv
from fmukit import c_slave, python_host
from tests.helpers import unit_fmus
from units.coupling import COUPLING, disturbance_torque

STEP, N_STEPS = 1e-3, 3
CLEAN_ENV = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp"), "LANG": "C.UTF-8"}


@pytest.fixture(scope="session")
def host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("c_host") / "host"
    subprocess.run([shutil.which("gcc"), "-O2", "-Wall", f"-I{c_slave.FMI2_HEADERS}", str(HOST_SOURCE),
                    "-o", str(exe), "-ldl"], check=True, capture_output=True, text=True)
    return exe


class Extracted:
    """An FMU unpacked for the host: binary path, GUID, resources URI, VR by name."""

    def __init__(self, fmu, where):
        self.md = read_model_description(str(fmu))
        self.dir = extract(str(fmu), unzipdir=str(where))
        self.identifier = self.md.coSimulation.modelIdentifier
        self.binary = os.path.join(self.dir, "binaries", "linux64", self.identifier + ".so")
        self.resources = "file://" + os.path.join(self.dir, "resources")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]

    def run(self, host, values: dict, outputs, env=None, binary=None):
        args = [str(host), binary or self.binary, self.md.guid, self.resources, repr(STEP), str(N_STEPS),
                *(f"{self.vr[k]}={v!r}" for k, v in values.items()), "--", *(str(self.vr[o]) for o in outputs)]
        return subprocess.run(args, capture_output=True, text=True, env=env or CLEAN_ENV, timeout=120)

    def parse(self, proc, outputs):
        assert proc.returncode == 0, f"host failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
        lines = proc.stdout.split("\n")
        assert "status ok" in lines
        by_vr = {int(vr): float(value) for vr, value in (line.split() for line in lines if line and line != "status ok")}
        return {name: by_vr[self.vr[name]] for name in outputs}


def fmpy_run(ex: Extracted, values: dict, outputs):
    """The same call sequence through fmpy, in this Python process."""
    fmu = FMU2Slave(guid=ex.md.guid, unzipDirectory=ex.dir, modelIdentifier=ex.identifier, instanceName="py")
    fmu.instantiate()
    try:
        for name, value in values.items():
            fmu.setReal([ex.vr[name]], [value])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for k in range(N_STEPS):
            fmu.doStep(k * STEP, STEP)
        return dict(zip(outputs, fmu.getReal([ex.vr[o] for o in outputs])))
    finally:
        fmu.terminate()
        fmu.freeInstance()


def series_torque(theta, pressure, radius, length):
    """Sec. II-C: 4 R^2 L P ((cos t - 1)/t + sin(t)/2), the bracket summed as its exact
    rational series sum_{j>=1} (-1)^j j / (2j+2)! t^(2j+1) (30 terms: converged for |t| < 2)."""
    t = Fraction(theta)
    bracket = sum(Fraction((-1) ** j * j, math.factorial(2 * j + 2)) * t ** (2 * j + 1) for j in range(1, 31))
    return 4.0 * radius * radius * length * pressure * float(bracket)


#: values the host sets per unit (default: none); the coupling is 0 at theta = 0
HOST_INPUTS = {unit: {"theta8": 0.5, "theta9": -0.04, "p8": 3.1e5, "p9": 2.2e5,
                      "R8": 1.2e-3, "L8": 7e-3, "R9": 1.0e-3, "L9": 9e-3}
               for unit in ("coupling", "coupling_c")}


@pytest.mark.parametrize("unit", [*unit_fmus.ADAPTERS, *unit_fmus.TWINS])
def test_every_fmu_runs_in_c_host(unit, host, fmu_dir, tmp_path):
    ex = Extracted(unit_fmus.fmu_path(unit, fmu_dir), tmp_path / unit)
    assert ex.outputs, f"{unit} has no Real outputs to read"
    inputs = HOST_INPUTS.get(unit, {})
    got = ex.parse(ex.run(host, inputs, ex.outputs), ex.outputs)
    assert all(math.isfinite(v) for v in got.values()), got
    # the C host gets what a Python host gets from the same call sequence
    expected = fmpy_run(ex, inputs, ex.outputs)
    for name in ex.outputs:
        assert got[name] == pytest.approx(expected[name], rel=1e-12, abs=1e-300), name
    if inputs:  # and what the physics says
        for j in ("8", "9"):
            exact = series_torque(*(inputs[name + j] for name in ("theta", "p", "R", "L")))
            assert exact != 0.0
            assert got["tau_dis" + j] == pytest.approx(exact, rel=1e-13, abs=0), j


@pytest.mark.parametrize("unit", ["coupling", "coupling_c"])
@pytest.mark.parametrize("theta8, theta9", [(0.5, -1.3), (0.03, 1e-6)])
def test_coupling_physics_in_c_host(unit, theta8, theta9, host, fmu_dir, tmp_path):
    ex = Extracted(unit_fmus.fmu_path(unit, fmu_dir), tmp_path / unit)
    inputs = {"theta8": theta8, "theta9": theta9, "p8": 3.1e5, "p9": 2.2e5}
    got = ex.parse(ex.run(host, inputs, ["tau_dis8", "tau_dis9"]), ["tau_dis8", "tau_dis9"])
    assert got["tau_dis8"] == pytest.approx(
        disturbance_torque(theta8, 3.1e5, COUPLING.radius8, COUPLING.length8), rel=1e-15, abs=0)
    assert got["tau_dis9"] == pytest.approx(
        disturbance_torque(theta9, 2.2e5, COUPLING.radius9, COUPLING.length9), rel=1e-15, abs=0)
    assert got["tau_dis8"] * theta8 < 0 and got["tau_dis9"] * theta9 < 0  # opposes the bend


def test_raw_pythonfmu_binary_fails_in_c_host(host, fmu_dir, tmp_path):
    """The problem the shim solves: pythonfmu's own library does not load outside Python."""
    ex = Extracted(unit_fmus.fmu_path("coupling", fmu_dir), tmp_path / "raw")
    raw = ex.binary[:-3] + ".pythonfmu.so"
    proc = ex.run(host, {}, ["tau_dis8"], binary=raw)
    assert proc.returncode != 0 and "undefined symbol" in proc.stderr


def test_venv_packages_resolve_in_c_host(host, fmu_dir, tmp_path):
    """The embedded interpreter imports from the build venv's site-packages."""
    unit = next((u for u in ("arm", "extruder") if u in unit_fmus.ADAPTERS), None)
    if unit is None:
        pytest.skip("no unit importing numpy/scipy registered yet")
    ex = Extracted(unit_fmus.fmu_path(unit, fmu_dir), tmp_path / unit)
    proc = ex.run(host, {}, ex.outputs[:1], env={**CLEAN_ENV, "PYTHONVERBOSE": "1"})
    ex.parse(proc, ex.outputs[:1])
    import sysconfig
    assert sysconfig.get_paths()["purelib"] in proc.stderr


def test_missing_libpython_is_a_clear_error(host, fmu_dir, tmp_path):
    ex = Extracted(unit_fmus.fmu_path("coupling", fmu_dir), tmp_path / "coupling")
    proc = ex.run(host, {}, ["tau_dis8"], env={**CLEAN_ENV, "ENDO_AM_LIBPYTHON": "/nonexistent/libpython3.so"})
    assert proc.returncode != 0
    assert "ENDO_AM_LIBPYTHON" in proc.stderr and "/nonexistent/libpython3.so" in proc.stderr


def test_shim_is_idempotent_and_refuses_foreign_binaries(fmu_dir, tmp_path):
    copy = tmp_path / "coupling.fmu"
    shutil.copy(unit_fmus.fmu_path("coupling", fmu_dir), copy)
    before = copy.read_bytes()
    python_host.make_host_independent(copy)
    assert copy.read_bytes() == before
    with pytest.raises(ValueError, match="not pythonfmu"):
        python_host.make_host_independent(unit_fmus.fmu_path("coupling_c", fmu_dir))


def test_endo_am_python_chooses_the_interpreter(host, fmu_dir, tmp_path):
    """The embedded interpreter starts as $ENDO_AM_PYTHON: here a venv made by hand whose
    site-packages holds a .pth file that announces itself when that venv is the one used."""
    venv = tmp_path / "venv"
    hand_made_venv(venv, True, {"announce.pth": "import sys; sys.stderr.write('venv site-packages of ENDO_AM_PYTHON\\n')\n"})
    ex = Extracted(unit_fmus.fmu_path("coupling", fmu_dir), tmp_path / "coupling")
    inputs = {"theta8": 0.5, "p8": 3.1e5}

    plain = ex.run(host, inputs, ["tau_dis8"])
    assert "venv site-packages of ENDO_AM_PYTHON" not in plain.stderr
    chosen = ex.run(host, inputs, ["tau_dis8"], env={**CLEAN_ENV, "ENDO_AM_PYTHON": str(venv / "bin" / "python")})
    assert "venv site-packages of ENDO_AM_PYTHON" in chosen.stderr
    assert ex.parse(chosen, ["tau_dis8"]) == ex.parse(plain, ["tau_dis8"])


@pytest.mark.parametrize("python", ["/nonexistent/bin/python3", "/tmp"])
def test_unusable_endo_am_python_is_refused(python, host, fmu_dir, tmp_path):
    """No silent fallback to another interpreter: the FMU refuses to start and says which."""
    ex = Extracted(unit_fmus.fmu_path("coupling", fmu_dir), tmp_path / "coupling")
    proc = ex.run(host, {}, ["tau_dis8"], env={**CLEAN_ENV, "ENDO_AM_PYTHON": python})
    assert proc.returncode != 0 and "status ok" not in proc.stdout
    assert f"the Python executable {python} (from ENDO_AM_PYTHON)" in proc.stderr
