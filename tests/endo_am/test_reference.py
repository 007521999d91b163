"""The monolithic reference (master.reference) and the co-simulation converging to it."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from master.endo_am import reference
from master.endo_am.profile import ENDO_AM
from master.engine import execution, loading, observers, sweep
from master.engine.request import RunRequest, parse_set
from master.engine.results import read_results
from master.engine.sweep.compare import errors_against

QUICK = Path(__file__).resolve().parents[2] / "scenarios" / "quick.yaml"


def quick(fmu_dir, tmp, step, stop, sets=(), recording_interval=1):
    return loading.load(RunRequest(QUICK, sets=tuple(map(parse_set, sets)), step=step, stop=stop,
                                   recording_interval=recording_interval, output=tmp, fmu_dir=fmu_dir))


@pytest.mark.parametrize("K", [0.249, 0.003])
def test_wrist_spring_balances_the_pressure_torque_exactly(fmu_dir, tmp_path, K):
    sc = quick(fmu_dir, tmp_path / "ref", 0.05, 4.0, sets=[f"arm.K={K}"])
    info = reference.reference(sc, tmp_path / "ref", log=lambda *_: None)
    c = read_results(Path(info["results"]))
    # quasi-static wrist: K (theta8 - theta8_cmd) = tau_dis8 (root solved, no delay)
    balance = K * (c["arm.theta8"] - c["arm.theta8_cmd"]) - c["coupling.tau_dis8"]
    assert np.max(np.abs(balance)) < 1e-14
    # tau_dis opposes the bend, so theta8 is pulled towards 0 by tau/K
    bent = c["coupling.tau_dis8"][c["arm.theta8"] > 0.1]
    assert np.all(bent <= 0) and np.min(bent) < 0
    deflection = np.max(np.abs(c["arm.theta8"] - c["arm.theta8_cmd"]))
    assert (deflection > 0.05) if K == 0.003 else (deflection < 5e-3)


def test_flow_loop_reaches_its_closed_loop_fixed_point_and_overrides_count(fmu_dir, tmp_path):
    sc = quick(fmu_dir, tmp_path / "a", 0.5, 10.0)
    c = read_results(Path(reference.reference(sc, tmp_path / "a", log=lambda *_: None)["results"]))
    q_ref = c["path.Q_ref"][-1]
    # feedforward 1 + proportional feedback: Q_out -> Q_ref (closed-loop poles -0.78, -2.35 1/s)
    assert c["extruder.Q_out"][-1] == pytest.approx(q_ref, rel=1e-3)
    # circuit: the same flow through nozzle 2, P_2 = Q_out R_2 (linearised model)
    from units.extruder import EXTRUDER, linearised_resistances
    assert c["extruder.P_2"][-1] == pytest.approx(q_ref * linearised_resistances(EXTRUDER)["R_2"], rel=1e-3)
    # without feedback (gain 0) the open loop is far slower (time constant ~10 s)
    sc = quick(fmu_dir, tmp_path / "b", 0.5, 5.0, sets=["flow_controller.gain=0"])
    c = read_results(Path(reference.reference(sc, tmp_path / "b", log=lambda *_: None)["results"]))
    assert c["extruder.Q_out"][-1] < 0.6 * q_ref


def _run(sc):
    rec = observers.CsvRecorder(sc.output)
    result = execution.run(sc, [rec])
    assert result.status == "ok", result.failure
    return read_results(rec.path)


def test_cosimulation_converges_to_the_reference(fmu_dir, tmp_path):
    stop, grid = 4.0, 0.008  # dwell and the first second of motion, compared every 8 ms
    steps = (0.002, 0.004, 0.008)
    sc = quick(fmu_dir, tmp_path / "ref", grid, stop)
    ref = read_results(Path(reference.reference(sc, tmp_path / "ref", log=lambda *_: None)["results"]))
    errors = {}
    for label in ("gauss-seidel", "jacobi-x1", "strong"):
        variant = ENDO_AM.variant(label, sc)
        for h in steps:
            request = RunRequest(QUICK, stop=stop, fmu_dir=fmu_dir)
            run_sc = loading.load(sweep.variant_task(request, variant, h, tmp_path / f"{label}{h}", grid).request)
            errors[label, h] = errors_against(_run(run_sc), ref, ["standoff", "arm.theta8", "extruder.P_2"], ENDO_AM)

    def order(label, name):
        """Least-squares slope of log(max error) against log(h) over the three steps; the
        points must lie on that line (asymptotic range: residuals below 0.05 in log2)."""
        log_h = np.log2(steps)
        log_e = np.log2([errors[label, h][name][0] for h in steps])
        slope, intercept = np.polyfit(log_h, log_e, 1)
        assert np.max(np.abs(log_e - (slope * log_h + intercept))) < 0.05, (label, name, log_e)
        return slope
    # zero-order hold, and the wrist loop one step behind: first order
    assert order("gauss-seidel", "arm.theta8") == pytest.approx(1.0, abs=0.1)
    assert order("gauss-seidel", "extruder.P_2") == pytest.approx(1.0, abs=0.1)
    # extrapolated flow loop: second order; its wrist loop (order 0, delayed) stays first order
    assert order("jacobi-x1", "extruder.P_2") == pytest.approx(2.0, abs=0.1)
    assert order("jacobi-x1", "arm.theta8") == pytest.approx(1.0, abs=0.1)
    # strong coupling solves the wrist loop at every point: second order everywhere
    # (theta8 at least second order: here ~3, the wrist command being extrapolated to third
    # order and the stiff loop nearly decoupled)
    assert order("strong", "arm.theta8") > 1.9
    assert order("strong", "extruder.P_2") == pytest.approx(2.0, abs=0.1)
    # ... and in the nozzle stand-off, which also needs the arm to track its commands to
    # second order inside a step (jerk estimate; holding qdd_cmd made it first order)
    assert order("strong", "standoff") == pytest.approx(2.0, abs=0.15)
    assert errors["strong", 0.002]["extruder.P_2"][0] < 1.0  # Pa, on ~2e5 Pa


def test_reference_refuses_a_scenario_without_the_endo_am_units(tmp_path, study_fmus):
    from tests.helpers.two_mass_harness import two_mass_scenario
    fmu = study_fmus["mass"]
    sc = two_mass_scenario(fmu, tmp_path, "jacobi", 0.01, 0.1)
    with pytest.raises(reference.MonolithicReferenceError, match="no monolithic counterpart"):
        reference.reference(sc, tmp_path / "ref")


def test_reference_command_line(fmu_dir, study_fmus, tmp_path, capsys):
    """`master reference` through main: --stop, --every, --rtol, --method reach the
    integration; exit 2 for a bad scenario or option, 3 for units without a reference."""
    import json

    from master.cli.main import main

    out = tmp_path / "ref"
    assert main(["reference", str(QUICK), "--fmu-dir", str(fmu_dir), "--stop", "0.5", "--every", "5", "--rtol", "1e-8",
                 "--method", "Radau", "--out", str(out)]) == 0
    # quick.yaml: step 1 ms, recorded every 10 steps; every 5th of those: a 50 ms grid
    c = read_results(out / "results.csv")
    assert len(c["time"]) == 11
    assert np.allclose(c["time"], np.arange(11) * 0.05, rtol=0, atol=1e-12)
    info = json.loads((out / "reference.json").read_text())
    assert (info["stop"], info["rows"], info["rtol"], info["method"]) == (0.5, 11, 1e-8, "Radau")
    assert info["grid"] == pytest.approx(0.05, rel=1e-12)
    assert "reference of quick: 11 rows" in capsys.readouterr().out
    # inside the 3 s dwell the commands hold the start pose: the wrist command is constant
    assert np.ptp(c["arm.theta8_cmd"]) == 0.0
    bad = tmp_path / "bad"
    assert main(["reference", str(tmp_path / "missing.yaml"), "--out", str(bad)]) == 2
    assert main(["reference", str(QUICK), "--fmu-dir", str(fmu_dir), "--stop", "0.5", "--method", "Euler",
                 "--out", str(bad)]) == 2
    assert "reference method must be" in capsys.readouterr().err
    assert main(["reference", str(QUICK), "--fmu-dir", str(fmu_dir), "--stop", "0.5", "--rtol", "0.1", "--out", str(bad)]) == 2
    assert main(["reference", str(QUICK), "--fmu-dir", str(fmu_dir), "--set", "arm.KK=1", "--out", str(bad)]) == 2
    assert main(["reference", str(QUICK), "--fmu-dir", str(fmu_dir), "--every", "x"]) == 2  # argparse
    assert not bad.exists()
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump({"units": {"m1": {"fmu": str(study_fmus["mass"])}}, "stop": 0.1, "step": 0.01}))
    assert main(["reference", str(other), "--out", str(bad)]) == 3
    assert "no monolithic counterpart" in capsys.readouterr().err
