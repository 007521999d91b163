"""The compiled stepping core (master/engine/core) against the Python loop: the same
scenario run both ways must give the same results.csv byte for byte, the same status,
failure record, steps, Warning counts and beacon counts, for every bundled scenario the
core can run and for the ways a run ends inside a block (Discard with the step completed,
FMI 3.0 terminateSimulation, an Error, an exchanged NaN, a value an input type cannot
hold, an algebraic loop that does not converge, Ctrl-C).

Test FMUs (tests/helpers/c): fmi3_gain y = k u (Float64, Float32, Int8 -> Int32, Boolean
yb = not ub), fmi3_dahlquist, the Stair (FMI 2.0 and 3.0), fmi3_blowup y = log(t_blow - t),
the integrator, stopper (y = t; fmi2Discard past t_end, asking to terminate or not) and
fatal (y = -u; fmi2Fatal from the step that would pass t_fatal).
"""
from __future__ import annotations

import dataclasses
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from master.engine import core, execution, observers, scenario
from master.engine.beacon import beacon
from master.engine.core import build
from master.engine.results import read_results
from master.engine.algorithms import fixed_step
from tests.helpers import build_c_test_fmu, build_call_log_fmu
from tests.helpers.fmi3_fmus import build_fmi3_fmu

PROJECT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((PROJECT / "scenarios").glob("*.yaml"))
#: the bundled scenarios whose units are Python FMUs run shorter (their Python code dominates)
STOP_NATIVE, STOP_PYTHON = 1.0, 0.3


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("core_fmus")
    for name in ("integrator", "integrator_degC", "integrator_K", "stair", "stopper", "ssp_add", "slow"):
        build_c_test_fmu(name, folder)
    build_call_log_fmu("fatal", folder)
    for name in ("fmi3_gain", "fmi3_dahlquist", "fmi3_stair", "fmi3_blowup", "fmi3_stopper"):
        build_fmi3_fmu(name, folder)
    return folder


def write(folder: Path, data: dict) -> Path:
    path = folder / "system.yaml"
    path.write_text(yaml.safe_dump({"output": str(folder / "out"), "start": 0.0, "stop": 1.0, "step": 0.01, **data},
                                   sort_keys=False))
    return path


def run_as(sc, loop: str, folder: Path):
    """The scenario run on ``loop`` into folder/loop: (result, report, results.csv bytes, beacon counts)."""
    sc = dataclasses.replace(sc, loop=loop, output=folder / loop)
    rec = observers.CsvRecorder(sc.output)
    rep = observers.JsonReport(sc.output, rec)
    calls0 = beacon().ints[1]
    result = execution.run(sc, [rec, rep])
    counts = (beacon().ints[1] - calls0, beacon().ints[2])
    data = rec.path.read_bytes() if rec.path.exists() else b""
    return result, rep.data, data, counts


def both_ways(sc, folder: Path):
    """Run both ways; assert that everything but the timings agrees; the compiled result."""
    c_result, c_report, c_csv, c_counts = run_as(sc, core.COMPILED, folder)
    p_result, p_report, p_csv, p_counts = run_as(sc, core.PYTHON, folder)
    assert c_report["loop"]["ran"] == core.COMPILED, c_report["loop"]
    assert p_report["loop"] == {"ran": core.PYTHON, "why": "the scenario's loop: python"}
    assert c_csv == p_csv
    for key in ("status", "error", "steps_taken", "time_reached", "fmu_warnings", "terminated_units", "warnings"):
        assert c_report[key] == p_report[key], key
    assert c_report["algorithm"]["stats"] == p_report["algorithm"]["stats"]
    assert c_counts == p_counts   # doStep and life-cycle calls made, steps completed
    assert c_result.status == p_result.status
    return c_result, c_report


def short(path: Path, stop: float, algorithm=None):
    sc = scenario.load(path)
    changes = {"stop": stop, "n_steps": int(round((stop - sc.start) / sc.step))}
    if algorithm is not None:
        changes["algorithm"] = dataclasses.replace(sc.algorithm, **algorithm)
    return dataclasses.replace(sc, **changes)


# --------------------------------------------------------------------------- bundled scenarios
@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_bundled_scenario_gives_the_same_results_both_ways(tmp_path, path):
    sc = short(path, STOP_NATIVE if "native" in path.stem else STOP_PYTHON)
    tables = [u.name for u in sc.units if u.table is not None]
    if tables:
        pytest.skip(f"table units ({', '.join(tables)}) keep the Python loop")
    if sc.algorithm.cls not in (fixed_step.Jacobi, fixed_step.GaussSeidel):
        pytest.skip(f"algorithm {sc.algorithm.name} keeps the Python loop")
    result, _ = both_ways(sc, tmp_path)
    assert result.status == "ok"


def test_jacobi_with_and_without_propagation_the_same_both_ways(tmp_path):
    """The bundled native case I (its five C twins) under both forms of Jacobi."""
    path = PROJECT / "scenarios" / "case1_native.yaml"
    for propagate in (True, False):
        sc = scenario.load(path)
        options = {**sc.algorithm.options, "propagate": propagate}
        sc = short(path, 0.5)
        sc = dataclasses.replace(sc, algorithm=dataclasses.replace(sc.algorithm, name="jacobi", cls=fixed_step.Jacobi,
                                                                   options=options))
        result, _ = both_ways(sc, tmp_path / str(propagate))
        assert result.status == "ok"


# --------------------------------------------------------------------------- staged FMI 3.0 types, loops
def test_float32_int8_and_boolean_exchanges_the_same_both_ways(tmp_path, fmus):
    """d -> g through every staged type: Float32 (rounded as C rounds), Int32 -> Int8, Boolean."""
    path = write(tmp_path, {
        "units": {"d": {"fmu": str(fmus / "fmi3_dahlquist.fmu"), "parameters": {"lambda": -1.0, "x0": 2.0}},
                  "g": {"fmu": str(fmus / "fmi3_gain.fmu"), "parameters": {"k": 3.0}}},
        "connections": ["d.x -> g.u", "d.x32 -> g.uf", "d.n_steps -> g.ui", "d.decayed -> g.ub"],
        "algorithm": "jacobi", "recording": {"variables": ["d.x", "d.x32", "d.n_steps", "d.decayed", "g.*"]}})
    result, _ = both_ways(scenario.load(path), tmp_path)
    assert result.status == "ok"
    col = read_results(tmp_path / core.COMPILED / "results.csv")
    assert np.array_equal(col["g.yb"], 1.0 - col["d.decayed"])    # yb = not ub at every point


def test_connection_conversions_round_the_same_both_ways(tmp_path, fmus):
    """x * factor + offset in two roundings, as numpy computes it (no fused multiply-add,
    which rounds once and differs in the last bit for about half of these values): a
    connection's factor and offset read back through the gain y = u, and degC -> K."""
    path = write(tmp_path, {
        "units": {"d": {"fmu": str(fmus / "fmi3_dahlquist.fmu"), "parameters": {"lambda": -1.0, "x0": 2.0}},
                  "g": {"fmu": str(fmus / "fmi3_gain.fmu"), "parameters": {"k": 1.0}},
                  "c": str(fmus / "integrator_degC.fmu"), "k": str(fmus / "integrator_K.fmu")},
        "connections": [{"from": "d.x", "to": "g.u", "factor": 0.7071067811865476, "offset": -0.31,
                         "unit_conversion": False}, "c.x -> k.u"],
        "algorithm": "jacobi", "recording": {"variables": ["d.x", "g.y", "c.x", "k.x"]}})
    result, _ = both_ways(scenario.load(path), tmp_path)
    assert result.status == "ok"
    col = read_results(tmp_path / core.COMPILED / "results.csv")
    assert np.array_equal(col["g.y"], col["d.x"] * 0.7071067811865476 - 0.31)


def loop_of_gains(tmp_path, fmus, k: float) -> Path:
    """The adder a (FMI 2.0) y = u1 + u2 with u1 = x of the Dahlquist unit and u2 = k a.y
    through the FMI 3.0 gain g: an algebraic loop whose fixed point is a.y = x / (1 - k)
    (swept to it when |k| < 1)."""
    return write(tmp_path, {
        "units": {"d": {"fmu": str(fmus / "fmi3_dahlquist.fmu"), "parameters": {"lambda": -1.0, "x0": 2.0}},
                  "a": str(fmus / "ssp_add.fmu"),
                  "g": {"fmu": str(fmus / "fmi3_gain.fmu"), "parameters": {"k": k}}},
        "connections": [{"from": "d.x", "to": "a.u1", "unit_conversion": False}, "g.y -> a.u2", "a.y -> g.u"],
        "algorithm": "jacobi", "stop": 0.2, "recording": {"variables": ["d.x", "a.y", "g.y"]}})


def test_an_algebraic_loop_is_swept_the_same_both_ways(tmp_path, fmus):
    k = 0.5
    result, report = both_ways(scenario.load(loop_of_gains(tmp_path, fmus, k)), tmp_path)
    assert result.status == "ok" and report["algorithm"]["stats"]["loop_sweeps_max"]["a+g"] > 10
    col = read_results(tmp_path / core.COMPILED / "results.csv")
    # t0 too: the initialisation sweeps the loop again after exit (the gain computes its output there)
    assert np.allclose(col["a.y"], col["d.x"] / (1 - k), rtol=1e-11)


def test_an_algebraic_loop_that_does_not_converge_ends_the_same_both_ways(tmp_path, fmus):
    result, report = both_ways(scenario.load(loop_of_gains(tmp_path, fmus, 2.0)), tmp_path)
    assert result.status == "error" and report["error"]["kind"] == "algorithm"
    assert "a+g did not converge in 100 sweeps" in result.message


@pytest.mark.parametrize("source, target", [("x", "uf"), ("n_steps", "ui")])
def test_a_value_an_input_type_cannot_hold_ends_the_same_both_ways(tmp_path, fmus, source, target):
    """d.x = 1e38 (1 + h)^k passes the largest Float32 (3.4e38) at step 123; d.n_steps the
    largest Int8 at step 128."""
    path = write(tmp_path, {"units": {"d": {"fmu": str(fmus / "fmi3_dahlquist.fmu"),
                                            "parameters": {"lambda": 1.0, "x0": 1e38}},
                                      "g": str(fmus / "fmi3_gain.fmu")},
                            "connections": [{"from": f"d.{source}", "to": f"g.{target}", "unit_conversion": False}],
                            "stop": 2.0, "algorithm": "gauss-seidel", "recording": {"variables": ["d.x", "g.y"]}})
    result, report = both_ways(scenario.load(path), tmp_path)
    assert result.status == "error" and report["error"]["kind"] == "value_range"
    assert report["steps_taken"] == (123 if target == "uf" else 127), result.message


# --------------------------------------------------------------------------- statuses inside a block
@pytest.mark.parametrize("ask", [True, False])
def test_fmi3_discard_with_the_step_completed_ends_the_same_both_ways(tmp_path, fmus, ask):
    path = write(tmp_path, {"units": {"s": {"fmu": str(fmus / "fmi3_stair.fmu"),
                                            "parameters": {"ask": ask, "t_end": 0.5}},
                                      "i": str(fmus / "integrator.fmu")},
                            "recording": {"variables": ["s.counter", "i.x"]}})
    result, report = both_ways(scenario.load(path), tmp_path)
    assert result.status == ("terminated" if ask else "error") and report["steps_taken"] == 50


def test_fmi3_terminate_simulation_after_a_completed_step_ends_the_same_both_ways(tmp_path, fmus):
    path = write(tmp_path, {"units": {"s": {"fmu": str(fmus / "fmi3_stopper.fmu"), "parameters": {"t_end": 0.25}},
                                      "i": str(fmus / "integrator.fmu")},
                            "recording": {"variables": ["s.y", "i.x"]}})
    result, report = both_ways(scenario.load(path), tmp_path)
    assert result.status == "terminated" and report["steps_taken"] == 25


def test_fmi2_discard_with_terminated_ends_the_same_both_ways(tmp_path, fmus):
    path = write(tmp_path, {"units": {"s": {"fmu": str(fmus / "stair.fmu"), "parameters": {"t_end": 0.37}},
                                      "i": str(fmus / "integrator.fmu")},
                            "algorithm": "gauss-seidel", "recording": {"variables": ["s.counter", "i.x"]}})
    result, report = both_ways(scenario.load(path), tmp_path)
    assert result.status == "terminated" and report["steps_taken"] == 37


@pytest.mark.parametrize("discard, status", [(0, "terminated"), (1, "error")])
def test_a_discard_inside_a_step_ends_the_same_both_ways(tmp_path, fmus, discard, status):
    path = write(tmp_path, {"units": {"i": str(fmus / "integrator.fmu"),
                                      "s": {"fmu": str(fmus / "stopper.fmu"),
                                            "parameters": {"t_end": 0.255, "discard": bool(discard)}}},
                            "connections": [{"from": "s.y", "to": "i.u", "unit_conversion": False}],
                            "recording": {"variables": ["s.y", "i.x"]}})
    result, report = both_ways(scenario.load(path), tmp_path)
    assert result.status == status and report["steps_taken"] == 25
    assert report["error"]["function"] == "fmi2DoStep" and report["error"]["status"] == "Discard"


def test_a_fatal_inside_a_block_ends_the_same_both_ways(tmp_path, fmus):
    path = write(tmp_path, {"units": {"i": str(fmus / "integrator.fmu"), "f": str(fmus / "fatal.fmu")},
                            "connections": ["i.x -> f.u", "f.y -> i.u"], "algorithm": "gauss-seidel",
                            "recording": {"variables": ["f.y", "i.x"]}})
    result, report = both_ways(scenario.load(path), tmp_path)
    assert result.status == "error" and report["error"]["function"] == "fmi2DoStep"
    assert report["error"]["status"] == "Fatal" and report["steps_taken"] == 25


def test_an_exchanged_nan_inside_a_block_ends_the_same_both_ways(tmp_path, fmus):
    path = write(tmp_path, {"units": {"a": {"fmu": str(fmus / "fmi3_blowup.fmu"), "parameters": {"t_blow": 0.555}},
                                      "i": str(fmus / "integrator.fmu")},
                            "connections": ["a.y -> i.u"], "recording": {"variables": ["a.x", "i.x"],
                                                                         "interval": 7}})
    result, report = both_ways(scenario.load(path), tmp_path)
    assert result.status == "error" and report["error"]["kind"] == "non_finite"
    assert report["steps_taken"] == 55   # y(0.56) = log(-0.005) is NaN: step 56 is not counted


# --------------------------------------------------------------------------- no compiler, Ctrl-C
def test_without_a_compiler_the_python_loop_runs_and_says_why(tmp_path, fmus, monkeypatch):
    monkeypatch.setenv("MASTER_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    build.forget()
    try:
        path = write(tmp_path, {"units": {"i": str(fmus / "integrator.fmu")}})
        sc = scenario.load(path)
        rep = observers.JsonReport(sc.output)
        result = execution.run(sc, [rep])
    finally:
        build.forget()
    assert result.status == "ok" and rep.data["loop"]["ran"] == core.PYTHON
    why = rep.data["loop"]["why"]
    assert "compiled core is not available" in why and "no-such-cc" in why and why in result.warnings


def test_ctrl_c_during_a_compiled_run_keeps_the_steps_done(tmp_path, fmus):
    path = write(tmp_path, {"units": {"g": str(fmus / "fmi3_gain.fmu"), "i": str(fmus / "integrator.fmu")},
                            "connections": ["g.y -> i.u"], "stop": 1e5, "step": 1e-3,
                            "recording": {"variables": ["g.y", "i.x"], "interval": 1000}})
    proc = subprocess.Popen([sys.executable, "-m", "master.cli.main", "run", str(path), "--quiet", "--no-plots",
                             "--in-process"], cwd=PROJECT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    report_path = tmp_path / "out" / "report.json"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not report_path.exists():   # the provisional report: started
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()   # still running: the signal did not end it (the test fails)
    assert proc.returncode == 130, err
    report = json.loads(report_path.read_text())
    assert report["status"] == "interrupted" and report["loop"]["ran"] == core.COMPILED
    col = read_results(tmp_path / "out" / "results.csv")
    assert col["time"][-1] == pytest.approx(report["time_reached"], abs=1e-9)   # the last step done is the last row
    assert report["steps_taken"] > 0 and report["error"]["kind"] == "interrupted"


@pytest.mark.parametrize("loop", [core.COMPILED, core.PYTHON])
def test_a_ctrl_c_ends_the_run_after_the_step_in_progress(tmp_path, fmus, loop):
    """The unit's step from t = 1 s (step 1000) sends SIGINT and computes 50 ms: the
    run ends after that step, at step 1001, on either loop. The compiled core's block
    would run on to the next recorded point (step 2000) if the first signal reached it
    only when the block returns."""
    path = write(tmp_path, {"units": {"s": {"fmu": str(fmus / "slow.fmu"),
                                            "parameters": {"signal_at": 1.0, "slow_from": 1.0, "seconds": 0.05}}},
                            "stop": 100.0, "step": 1e-3, "loop": loop,
                            "recording": {"variables": ["s.y"], "interval": 1000}})
    proc = subprocess.run([sys.executable, "-m", "master.cli.main", "run", str(path), "--quiet", "--no-plots",
                           "--in-process"], cwd=PROJECT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 130, proc.stderr
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["status"] == "interrupted" and report["loop"]["ran"] == loop
    assert report["steps_taken"] == 1001
    col = read_results(tmp_path / "out" / "results.csv")
    assert col["time"][-1] == pytest.approx(1.001, abs=1e-12) and col["s.y"][-1] == pytest.approx(1.001, abs=1e-12)


# --------------------------------------------------------------------------- choosing the loop
def test_the_loop_is_chosen_by_the_scenario_and_the_command_line(tmp_path, fmus, capsys):
    from master.cli.main import main
    report = tmp_path / "out" / "report.json"
    path = write(tmp_path, {"units": {"i": str(fmus / "integrator.fmu")}, "loop": "python"})
    assert main(["run", str(path), "--quiet", "--no-plots", "--in-process"]) == 0
    assert json.loads(report.read_text())["loop"] == {"ran": "python", "why": "the scenario's loop: python"}
    assert main(["run", str(path), "--quiet", "--no-plots", "--in-process", "--loop", "compiled"]) == 0
    assert json.loads(report.read_text())["loop"]["ran"] == "compiled"
    path = write(tmp_path, {"units": {"i": str(fmus / "integrator.fmu")}, "algorithm": "gauss-seidel-extrapolated"})
    assert main(["run", str(path), "--quiet", "--no-plots", "--in-process"]) == 0
    loop = json.loads(report.read_text())["loop"]
    assert loop["ran"] == "python" and "gauss-seidel-extrapolated runs on the Python loop" in loop["why"]
    path = write(tmp_path, {"units": {"i": str(fmus / "integrator.fmu")}, "loop": "fast"})
    capsys.readouterr()
    assert main(["run", str(path), "--quiet", "--no-plots", "--in-process"]) == 2
    assert "loop: must be compiled or python, got 'fast'" in capsys.readouterr().err


def test_the_sampled_timers_account_for_every_step(tmp_path, fmus):
    """The core times one step in eight and scales: a unit whose every doStep waits 2 ms
    of wall time (or more: it sleeps in 10 ms pauses) over 44 steps spends at least 88 ms
    inside doStep, and the report says so; the estimate of a sample may exceed the
    stepping loop's own time by a little, not by an eighth of it."""
    path = write(tmp_path, {"units": {"s": {"fmu": str(fmus / "slow.fmu"), "parameters": {"seconds": 0.002}}},
                            "stop": 0.44, "step": 0.01, "recording": {"variables": ["s.y"], "interval": 11}})
    result = execution.run(scenario.load(path), [])
    assert result.status == "ok" and result.loop == core.COMPILED
    inside = result.dostep_ns["s"] * 1e-9
    assert 0.088 * 0.9 <= inside <= 1.1 * result.stepping_time
