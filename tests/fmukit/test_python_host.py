"""Our Python FMUs on someone else's machine, and their errors.

* A missing Python package is named at fmi2Instantiate, through the FMI logger with debug
  logging off, with the interpreter tried and the pip requirement (pinocchio's is ``pin``);
  in a C host and in a Python host. A configured ENDO_AM_PYTHON that does not exist is
  refused in a Python host too (the C host's case is in test_c_host.py).
* A wrong GUID is refused, as C FMUs do.
* Two different builds of one unit in one process each run their own code, in both
  load orders.
* A bad parameter is an fmi2Error at fmi2ExitInitializationMode, with the cause in the
  log; ``master run`` exits 3 naming the call, the unit and the parameter.

Each host runs in a subprocess: what a process has imported is what these tests are about.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile

import pytest
from fmpy import read_model_description

from tests.helpers import hand_made_venv
from tests.fmukit.test_c_host import CLEAN_ENV, Extracted, host  # noqa: F401  (fixture)
from tests.helpers import unit_fmus
from units.coupling import COUPLING, disturbance_torque

PROJECT = unit_fmus.PROJECT_DIR


@pytest.fixture(scope="module")
def venv_without_pinocchio(tmp_path_factory):
    """A venv whose interpreter sees the base site-packages as a plain path (numpy, scipy,
    fmpy importable) but not the .pth files processed there, so cmeel's pinocchio is not
    importable."""
    python = str(hand_made_venv(tmp_path_factory.mktemp("nopin") / "venv", False,
                                {"base.pth": sysconfig.get_paths()["purelib"] + "\n" + str(PROJECT) + "\n"}))
    probe = subprocess.run([python, "-c", "import numpy, scipy, fmpy\ntry:\n import pinocchio\nexcept "
                            "ModuleNotFoundError:\n print('no pinocchio')"], capture_output=True, text=True)
    assert probe.stdout.strip() == "no pinocchio", probe.stderr
    return python


def _python_host(python, script, env=None):
    """Run a Python host script (fmpy) with the given interpreter; its stdout + stderr."""
    proc = subprocess.run([python, "-c", textwrap.dedent(script)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, cwd=str(PROJECT), timeout=300)
    return proc, proc.stdout + proc.stderr


_INSTANTIATE = """
    import sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(sys.argv[1] if len(sys.argv) > 1 else {fmu!r})
    fmu = FMU2Slave(guid={guid}, unzipDirectory=extract({fmu!r}),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe")
    try:
        fmu.instantiate()  # loggingOn false: errors are logged all the same
    except Exception as err:
        print("INSTANTIATE FAILED", err)
    else:
        print("INSTANTIATED")
"""


def test_missing_module_named_in_c_host(host, fmu_dir, tmp_path, venv_without_pinocchio):  # noqa: F811
    ex = Extracted(unit_fmus.fmu_path("arm", fmu_dir), tmp_path / "arm")
    proc = ex.run(host, {}, ex.outputs[:1], env={**CLEAN_ENV, "ENDO_AM_PYTHON": venv_without_pinocchio})
    assert proc.returncode != 0 and "status ok" not in proc.stdout
    assert "module 'pinocchio' is missing" in proc.stderr
    assert "install the pip requirement 'pin==" in proc.stderr
    assert venv_without_pinocchio in proc.stderr and "from ENDO_AM_PYTHON" in proc.stderr
    assert "status=3" in proc.stderr  # logged as fmi2Error, debug logging off


def test_missing_module_named_in_python_host(fmu_dir, venv_without_pinocchio):
    fmu = str(unit_fmus.fmu_path("arm", fmu_dir))
    proc, out = _python_host(venv_without_pinocchio, _INSTANTIATE.format(fmu=fmu, guid="md.guid"))
    assert "INSTANTIATE FAILED" in out, out
    assert "[ERROR] cannot run this FMU's Python code with the interpreter" in out
    assert "module 'pinocchio' is missing" in out and "'pin==" in out
    assert "the host process's own Python" in out


def test_requirements_listed_in_the_fmu(fmu_dir):
    with zipfile.ZipFile(unit_fmus.fmu_path("arm", fmu_dir)) as fmu:
        requirements = fmu.read("resources/requirements.txt").decode()
        info = fmu.read("resources/python_host.txt").decode()
    lines = {line.split("#")[1].strip(): line.split("#")[0].strip()
             for line in requirements.splitlines()[1:]}
    assert set(lines) == {"import numpy", "import scipy", "import pinocchio"}
    assert lines["import pinocchio"].startswith("pin==")
    assert all(req in info for req in lines.values())


def test_configured_python_that_does_not_exist_is_refused_in_python_host(fmu_dir):
    fmu = str(unit_fmus.fmu_path("extruder", fmu_dir))
    proc, out = _python_host(sys.executable, _INSTANTIATE.format(fmu=fmu, guid="md.guid"),
                             env={"ENDO_AM_PYTHON": "/nonexistent/bin/python3"})
    assert "INSTANTIATE FAILED" in out, out
    assert "ENDO_AM_PYTHON=/nonexistent/bin/python3 is not an executable file" in out


def test_wrong_guid_is_refused(host, fmu_dir, tmp_path):  # noqa: F811
    fmu = str(unit_fmus.fmu_path("coupling", fmu_dir))
    proc, out = _python_host(sys.executable, _INSTANTIATE.format(fmu=fmu, guid="'{00000000-0000-0000-0000-0}'"))
    guid = read_model_description(fmu).guid
    assert "INSTANTIATE FAILED" in out, out
    assert f"GUID {{00000000-0000-0000-0000-0}} does not match the FMU's {guid}" in out
    ex = Extracted(unit_fmus.fmu_path("coupling", fmu_dir), tmp_path / "coupling")
    ex.md.guid = "wrong"
    proc = ex.run(host, {}, ["tau_dis8"])
    assert proc.returncode != 0 and "GUID wrong does not match" in proc.stderr


# -- two builds of one unit in one process ---------------------------------------------------
@pytest.fixture(scope="module")
def changed_coupling(tmp_path_factory):
    """coupling.fmu built from a copy of units/ whose torque law is doubled."""
    root = tmp_path_factory.mktemp("changed")
    source = root / "units"
    shutil.copytree(unit_fmus.CATALOGUE.source_dir, source, ignore=shutil.ignore_patterns("__pycache__"))
    law = source / "coupling.py"
    text = law.read_text()
    old = "    return 4.0 * radius * radius * length * pressure * bend_bracket(theta)"
    assert old in text
    law.write_text(text.replace(old, "    return 8.0 * radius * radius * length * pressure * bend_bracket(theta)"))
    return unit_fmus.build_unit("coupling", root / "fmus", units_dir=source)


_TWO_BUILDS = """
    import sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    slaves = []
    for k, path in enumerate(sys.argv[1:]):
        md = read_model_description(path)
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=f"c{{k}}")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["theta8"], vr["p8"]], [{theta!r}, {pressure!r}])
        fmu.exitInitializationMode()
        slaves.append((fmu, vr))
    for fmu, vr in slaves:
        fmu.doStep(0.0, 1e-3)
        print("TAU", repr(fmu.getReal([vr["tau_dis8"]])[0]))
"""


@pytest.mark.parametrize("changed_first", [False, True])
def test_two_builds_of_one_unit_run_their_own_code(fmu_dir, changed_coupling, changed_first):
    theta, pressure = 0.5, 3.1e5
    original = disturbance_torque(theta, pressure, COUPLING.radius8, COUPLING.length8)
    paths = [str(unit_fmus.fmu_path("coupling", fmu_dir)), str(changed_coupling)]
    expected = [original, 2.0 * original]
    if changed_first:
        paths, expected = paths[::-1], expected[::-1]
    script = _TWO_BUILDS.format(theta=theta, pressure=pressure)
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(script), *paths], capture_output=True, text=True,
                          cwd=str(PROJECT), timeout=300)
    assert proc.returncode == 0, proc.stderr
    got = [float(line.split()[1]) for line in proc.stdout.splitlines() if line.startswith("TAU")]
    assert got == pytest.approx(expected, rel=1e-15) and original != 0.0


# -- bad parameters: fmi2Error at fmi2ExitInitializationMode ---------------------------------
@pytest.mark.parametrize("unit,parameter,cause", [
    ("arm", "K", "arm parameter K = 0.0 must be > 0"),
    ("arm_c", "K", "arm parameter K = 0 must be > 0"),
    ("extruder", "radius1", "extruder parameter radius1 must be a finite number > 0 [m], got 0.0"),
    ("extruder_c", "radius1", "extruder parameter radius1 must be a finite number > 0 [m], got 0"),
])
def test_bad_parameter_is_an_error_at_exit_initialization(unit, parameter, cause, fmu_dir, tmp_path):
    """Set to 0 in initialization mode, outputs read there (as the master does), then
    fmi2ExitInitializationMode: status 3 (fmi2Error, not fmi2Fatal) with the cause logged."""
    fmu = str(unit_fmus.fmu_path(unit, fmu_dir))
    script = f"""
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi1 import FMICallException
        md = read_model_description({fmu!r})
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        out = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract({fmu!r}), modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="bad")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr[{parameter!r}]], [0.0])
        fmu.getReal(out)
        print("GET IN INIT OK")
        try:
            fmu.exitInitializationMode()
        except FMICallException as err:
            print("EXIT STATUS", err.status)
        fmu.freeInstance()
    """
    proc, out = _python_host(sys.executable, script)
    assert "GET IN INIT OK" in out, out
    assert "EXIT STATUS 3" in out, out
    assert "[ERROR] " in out and cause in out


def test_master_run_with_arm_k_zero_exits_3_naming_call_unit_and_parameter(fmu_dir, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "master.cli.main", "run", str(PROJECT / "scenarios" / "quick.yaml"),
                           "--stop", "0.01", "--set", "arm.K=0", "--out", str(out), "--no-plots", "--quiet",
                           "--fmu-dir", str(fmu_dir)],
                          capture_output=True, text=True, cwd=str(tmp_path), timeout=600,
                          env={**os.environ, "PYTHONPATH": str(PROJECT)})
    assert proc.returncode == 3, proc.stderr
    message = [line for line in proc.stderr.splitlines() if line.startswith("error: fmi2ExitInitializationMode")]
    assert message, proc.stderr
    assert "unit 'arm'" in message[0] and "returned Error" in message[0] and "parameter K = 0.0" in message[0]
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "error"
    assert report["error"]["function"] == "fmi2ExitInitializationMode" and report["error"]["unit"] == "arm"
    assert any("arm parameter K = 0.0 must be > 0" in m for m in report["error"]["log_messages"])
