"""The commands a collaborator expects from other tools: ``master run FMU`` (like
``fmpy simulate``), ``master validate``, ``master info FMU``, the units of recorded
columns, and a second Ctrl-C inside a slow step.

FMUs: C test FMUs from tests/helpers/c compiled here. ``integrator``: x(t + h) = x(t) + k h u
with u held, so with u constant x(t) = x0 + k u t exactly; its model description
(integrator.xml) has DefaultExperiment start 0, stop 1, step 0.1. ``slow``: y = t, each
step from ``slow_from`` on takes ``seconds`` of wall time.
"""
from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from master.cli.main import main
from tests.helpers import C_DIR, build_c_test_fmu
from fmukit.c_slave import build_c_fmu

PROJECT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli_fmus")
    for name in ("integrator", "integrator_mm", "integrator_degC", "slow"):
        build_c_test_fmu(name, folder)
    return folder


def variant(folder: Path, name: str, *edits) -> Path:
    """integrator.c with integrator.xml changed by the (old, new) text edits."""
    xml = (C_DIR / "integrator.xml").read_text()
    for old, new in edits:
        assert old in xml
        xml = xml.replace(old, new)
    return build_c_fmu("integrator", [C_DIR / "integrator.c"], xml, folder / f"{name}.fmu")


def rows(path: Path):
    with open(path) as f:
        table = list(csv.reader(f))
    return table[0], np.array(table[1:], dtype=float)


# --------------------------------------------------------------------------- master run FMU
def test_single_fmu_runs_its_default_experiment_with_inputs_at_their_start(fmus, tmp_path, capsys):
    out = tmp_path / "one"
    K, X0, U = 3.0, 0.5, 2.0
    assert main(["run", str(fmus / "integrator.fmu"), "--quiet", "--no-plots", "--out", str(out),
                 "--set", f"integrator.k={K}", "--set", f"integrator.x0={X0}", "--set", f"integrator.u={U}"]) == 0
    assert "unconnected input" not in capsys.readouterr().err  # u is held at the value set on purpose
    header, data = rows(out / "results.csv")
    assert header == ["time", "integrator.x"]  # every output is recorded
    t = data[:, 0]
    assert np.allclose(t, np.linspace(0.0, 1.0, 11), rtol=0, atol=1e-12)  # DefaultExperiment: 0 -> 1 s by 0.1 s
    assert np.allclose(data[:, 1], X0 + K * U * t, rtol=1e-12)
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "ok" and report["scenario"]["file"] == str(fmus / "integrator.fmu")
    # --stop/--step override the default experiment; the input left at its start value 0
    assert main(["run", str(fmus / "integrator.fmu"), "-q", "--no-plots", "--out", str(out),
                 "--stop", "0.5", "--step", "0.05", "--set", "integrator.x0=1.5"]) == 0
    _, data = rows(out / "results.csv")
    assert len(data) == 11 and data[-1, 0] == pytest.approx(0.5) and np.all(data[:, 1] == 1.5)


def test_single_fmu_without_default_experiment_asks_for_stop_and_step(fmus, tmp_path, capsys):
    bare = variant(tmp_path, "bare", ('<DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>', ""))
    assert main(["run", str(bare), "-q", "--no-plots", "--out", str(tmp_path / "b")]) == 2
    text = capsys.readouterr().err
    assert "--stop" in text and "--step" in text and "DefaultExperiment" in text and str(bare) in text
    assert not (tmp_path / "b" / "results.csv").exists()
    assert main(["run", str(bare), "-q", "--no-plots", "--out", str(tmp_path / "b"), "--stop", "1",
                 "--step", "0.25", "--set", "u=4"]) == 0  # the variable alone: there is one unit
    _, data = rows(tmp_path / "b" / "results.csv")
    assert np.allclose(data[:, 0], [0, 0.25, 0.5, 0.75, 1.0]) and np.allclose(data[:, 1], 4.0 * data[:, 0])


def test_algorithm_options_on_the_command_line(fmus, tmp_path, capsys):
    """--algorithm name:key=value;key=value gives the options, and a malformed item is a usage error."""
    out = tmp_path / "opts"
    assert main(["run", str(fmus / "integrator.fmu"), "-q", "--no-plots", "--out", str(out),
                 "--algorithm", "jacobi:propagate=false"]) == 0
    algorithm = json.loads((out / "report.json").read_text())["algorithm"]
    assert algorithm["name"] == "jacobi" and algorithm["options"]["propagate"] is False
    assert main(["run", str(fmus / "integrator.fmu"), "-q", "--out", str(out), "--algorithm", "jacobi:propagate"]) == 2
    assert "expected key=value, got 'propagate'" in capsys.readouterr().err


# --------------------------------------------------------------------------- master validate
def without_linux_binary(fmu: Path, dest: Path) -> Path:
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dest, "w") as out:
        for item in src.infolist():
            if not item.filename.startswith("binaries/linux64/"):
                out.writestr(item, src.read(item))
    return dest


def test_validate_fmu_lists_every_problem(fmus, tmp_path, capsys):
    assert main(["validate", str(fmus / "integrator.fmu")]) == 0
    assert "ok" in capsys.readouterr().out
    # three planted problems: an undefined unit, no ModelStructure/Outputs, no binary for linux64;
    # and a warning: an input without a unit
    bad = variant(tmp_path, "bad_built", ('unit="m" start="0"', 'unit="furlong" start="0"'),
                  ('<Outputs><Unknown index="2"/></Outputs>', ""), ('<Real unit="m/s" start="0"/>', '<Real start="0"/>'))
    bad = without_linux_binary(bad, tmp_path / "bad.fmu")
    assert main(["validate", str(bad)]) == 2
    out = capsys.readouterr().out
    problems = [line for line in out.splitlines() if line.strip().startswith("problem:")]
    assert len(problems) == 3, out
    assert any("furlong" in p for p in problems)
    assert any("ModelStructure/Outputs" in p for p in problems)
    assert any("no binary for this platform" in p and "linux64" in p for p in problems)
    assert re.search(r"warning: .*without a unit.*: u$", out, re.M)
    # an unreadable file is one problem, not a traceback
    junk = tmp_path / "junk.fmu"
    junk.write_text("not a zip")
    assert main(["validate", str(junk)]) == 2


def two_integrators(folder: Path, fmus: Path, **changes) -> Path:
    data = {"units": {"a": {"fmu": str(fmus / "integrator.fmu"), "parameters": {"x0": 1.0}},
                      "b": {"fmu": str(fmus / "integrator_mm.fmu")}},
            "connections": ["a.x -> b.u"], "stop": 1.0, "step": 0.1, "output": "out"}
    data.update(changes)
    path = folder / "two.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_validate_scenario_and_ssp_list_every_problem(fmus, tmp_path, capsys):
    """a.x [m] -> b.u [mm/s] cannot convert: different dimensions. Planted: that unit
    mismatch and a step that does not divide the time span; a.u stays unconnected (warning)."""
    bad = two_integrators(tmp_path, fmus, step=0.3)
    assert main(["validate", str(bad)]) == 2
    out = capsys.readouterr().out
    problems = [line for line in out.splitlines() if line.strip().startswith("problem:")]
    assert len(problems) == 2, out
    assert any("connections[0]" in p and "incompatible dimensions" in p for p in problems)
    assert any("whole number of steps" in p for p in problems)
    assert "warning:" in out and "a: unconnected input(s) keep their start values: u" in out
    assert not (tmp_path / "out").exists()  # nothing was run
    # a clean scenario (no connections) and its SSP archive
    good = two_integrators(tmp_path, fmus, connections=[])
    assert main(["validate", str(good)]) == 0
    ssp = tmp_path / "two.ssp"
    assert main(["export-ssp", str(good), "-o", str(ssp)]) == 0
    capsys.readouterr()
    assert main(["validate", str(ssp), str(good)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"SSP {ssp}: ok") and f"scenario {good}: ok" in out
    # --strict: the warnings (unconnected inputs) count as problems
    assert main(["validate", "--strict", str(good)]) == 2


# --------------------------------------------------------------------------- master info FMU
def info_lines(fmu: Path, capsys) -> list:
    assert main(["info", str(fmu)]) == 0
    return capsys.readouterr().out.splitlines()


def test_info_finds_the_binary_of_an_fmi3_fmu_under_its_platform_tuple(fmu_dir, capsys):
    """FMI 3.0 names the binaries' folders x86_64-linux, not linux64 (the FMI 2.0 name)."""
    text = "\n".join(info_lines(fmu_dir / "coupling_c3.fmu", capsys))
    assert "FMI version: 3.0" in text
    assert re.search(r"platforms: x86_64-linux, x86_64-windows \(this machine: x86_64-linux, has a binary\)", text) \
        or re.search(r"platforms: x86_64-linux \(this machine: x86_64-linux, has a binary\)", text), text


def test_info_shows_version_tool_platforms_capabilities_and_experiment(fmus, tmp_path, capsys):
    """Expected values are those written in tests/helpers/c/integrator_mm.xml."""
    lines = info_lines(fmus / "integrator_mm.fmu", capsys)
    text = "\n".join(lines)
    assert "FMI version: 2.0" in text and "generation tool: fmukit/c_slave.py" in text
    assert re.search(r"platforms: linux64 \(this machine: linux64, has a binary\)", text)
    caps = dict(item.split("=") for item in next(line for line in lines if "capabilities:" in line)
                .split("capabilities:")[1].strip().split(", "))
    assert caps["canHandleVariableCommunicationStepSize"] == "true"
    assert caps["canGetAndSetFMUstate"] == "true" and caps["canSerializeFMUstate"] == "true"
    assert caps["canInterpolateInputs"] == "false" and caps["maxOutputDerivativeOrder"] == "0"
    assert "default experiment: start 0, stop 1, step 0.1" in text
    assert "mm = 0.001 m" in text and "mm/s = 0.001 m.s-1" in text
    start = next(i for i, line in enumerate(lines) if line.strip().startswith("variables (4)"))
    table = {r.split()[0]: r.split()[1:4] for r in lines[start + 1:]}
    assert table == {"k": ["parameter", "Real", "1"], "x0": ["parameter", "Real", "mm"],
                     "u": ["input", "Real", "mm/s"], "x": ["output", "Real", "mm"]}
    # the capabilities are read from the FMU, not assumed
    fixed = variant(tmp_path, "fixed", ('canHandleVariableCommunicationStepSize="true"',
                                        'canHandleVariableCommunicationStepSize="false"'),
                    ('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"'),
                    ('<DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>', ""))
    text = "\n".join(info_lines(fixed, capsys))
    assert "canHandleVariableCommunicationStepSize=false" in text and "canGetAndSetFMUstate=false" in text
    assert "default experiment: none" in text


# --------------------------------------------------------------------------- recorded units
def test_results_are_recorded_in_the_fmus_units_with_the_way_to_si(fmus, tmp_path):
    """integrator_mm: x in mm, u in mm/s; integrator_degC: x in degC (K = degC + 273.15)."""
    out = tmp_path / "mm"
    assert main(["run", str(fmus / "integrator_mm.fmu"), "-q", "--no-plots", "--out", str(out),
                 "--set", "integrator_mm.u=250", "--set", "integrator_mm.x0=40"]) == 0
    _, data = rows(out / "results.csv")
    t, x_mm = data[:, 0], data[:, 1]
    assert np.allclose(x_mm, 40.0 + 250.0 * t, rtol=1e-12)  # what the FMU gives: mm, not converted
    with open(out / "results_units.csv") as f:
        units = {r["column"]: r for r in csv.DictReader(f)}
    col = units["integrator_mm.x"]
    assert (col["unit"], col["si_unit"]) == ("mm", "m")
    x_si = float(col["si_factor"]) * x_mm + float(col["si_offset"])
    assert np.allclose(x_si, 0.040 + 0.250 * t, rtol=1e-12)
    assert (units["time"]["unit"], units["time"]["si_unit"], units["time"]["si_factor"]) == ("s", "s", "1.0")
    out = tmp_path / "degC"
    assert main(["run", str(fmus / "integrator_degC.fmu"), "-q", "--no-plots", "--out", str(out),
                 "--set", "integrator_degC.x0=20"]) == 0
    _, data = rows(out / "results.csv")
    with open(out / "results_units.csv") as f:
        col = {r["column"]: r for r in csv.DictReader(f)}["integrator_degC.x"]
    assert np.all(data[:, 1] == 20.0) and (col["unit"], col["si_unit"]) == ("degC", "K")
    assert float(col["si_factor"]) * 20.0 + float(col["si_offset"]) == pytest.approx(293.15, rel=1e-15)


# --------------------------------------------------------------------------- Ctrl-C in a slow step
def start_slow_run(fmus: Path, out: Path, seconds: float, slow_from: float = 5.0):
    """`master run slow.fmu`: steps of 1 s, instant before slow_from, `seconds` of wall time
    each from there on; returns the process once it is inside the first slow step."""
    proc = subprocess.Popen([sys.executable, "-m", "master", "run", str(fmus / "slow.fmu"), "--out", str(out),
                             "--no-plots", "-q", "--set", f"slow.seconds={seconds}", "--set", f"slow.slow_from={slow_from}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=dict(os.environ, PYTHONPATH=str(PROJECT)))
    partial = out / ".results.csv.part"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not partial.exists():  # written just before the first step
        time.sleep(0.05)
    time.sleep(1.0)  # the fast steps take microseconds: the run is inside the slow one
    return proc


def test_second_ctrl_c_aborts_at_once_inside_a_slow_step(fmus, tmp_path):
    out = tmp_path / "slow"
    proc = start_slow_run(fmus, out, seconds=600.0)
    try:
        proc.send_signal(signal.SIGINT)   # the first waits for the step (ten minutes) ...
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)   # ... the second does not
        rc = proc.wait(timeout=60)
    finally:
        proc.kill()
    assert rc == 130, proc.stderr.read().decode()
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "interrupted" and report["error"]["aborted"] is True
    assert report["error"]["signal"] == "SIGINT" and report["steps_taken"] == 5
    header, data = rows(out / "results.csv")  # every row recorded before the slow step, on disk
    assert header == ["time", "slow.y"] and np.array_equal(data[:, 0], np.arange(6.0))
    assert np.array_equal(data[:, 1], data[:, 0]) and report["results"]["rows"] == 6
    assert not (out / ".results.csv.part").exists() and not (out / ".master.lock").exists()


def test_first_ctrl_c_inside_a_slow_step_stops_after_it(fmus, tmp_path):
    out = tmp_path / "slow1"
    proc = start_slow_run(fmus, out, seconds=3.0)
    try:
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=120)
    finally:
        proc.kill()
    assert rc == 130, proc.stderr.read().decode()
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "interrupted" and "aborted" not in report["error"]
    assert report["steps_taken"] == 6  # the slow step from t = 5 s was completed and recorded
    _, data = rows(out / "results.csv")
    assert np.array_equal(data[:, 0], np.arange(7.0)) and np.array_equal(data[:, 1], data[:, 0])
    assert report["terminated_units"] == ["slow"]  # a clean end: fmi2Terminate as usual
