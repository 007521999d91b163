"""master sweep on the two-mass system (no monolithic counterpart: Richardson fallback);
runs on the module's LocalCluster (tests/study/conftest.py) or, for the relative-folder
test, on a LocalCluster of its own."""
from __future__ import annotations

import csv
import math

import pytest
import yaml

from master.endo_am.sweep_profile import ENDO_AM
from master.engine import sweep
from tests.helpers.fmus.two_mass import TwoMassParameters
from tests.helpers.two_mass_harness import CONNECTIONS

P = TwoMassParameters()


def run_sweep(path, steps, algorithms, **options):
    """`master sweep` as the CLI runs it: the Endo AM profile (no reference for these units)."""
    return sweep.sweep(path, sweep.SweepOptions(steps=steps, algorithms=algorithms, **options), ENDO_AM,
                       log=lambda *_: None)


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory, study_fmus):
    folder = tmp_path_factory.mktemp("sweep")
    fmu = study_fmus["mass"]
    unit = lambda m, k, x0: {"fmu": str(fmu), "parameters": {  # noqa: E731
        "m": m, "k": k, "c": P.c1, "kc": P.kc, "dc": P.dc, "x0": x0}}
    data = {"name": "two_mass", "units": {"m1": unit(P.m1, P.k1, P.x1_0), "m2": unit(P.m2, P.k2, P.x2_0)},
            "connections": CONNECTIONS, "algorithm": "jacobi", "start": 0.0, "stop": 3.2, "step": 0.001,
            "recording": {"variables": ["m1.x", "m2.x"]}, "output": str(folder / "out")}
    path = folder / "two_mass.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_sweep_orders_failures_and_files(scenario_file, tmp_path, dask_cluster):
    steps = [0.0005, 0.001, 0.002, 0.004, 0.032]  # 32 ms: 3x Jacobi's limit (10.8 ms)
    algorithms = ["jacobi", "jacobi-x1", "strong:method=fixed_point;relaxation=0.05;max_iter=2"]
    summary = run_sweep(scenario_file, steps, algorithms, out=tmp_path, compare_interval=0.032,
                        compare=["m1.x"], scheduler=dask_cluster.scheduler_address)
    rows = {(r["algorithm"], r["step"]): r for r in summary["rows"]}
    md = (tmp_path / "sweep.md").read_text()
    assert "Richardson" in md  # no monolithic reference here
    assert "| jacobi | 4 | 32 |" in md  # summary: largest ok step 4 ms, unstable at 32 ms
    # orders between neighbouring steps (against the finest run of the same algorithm):
    # differences e(h) - e(h_min) follow C (h^p - h_min^p), so the slope between 2 and 4 ms
    # is log((4^p - 0.5^p) / (2^p - 0.5^p)) / log 2 = 1.22 for p = 1, 2.07 for p = 2
    assert rows[("jacobi", 0.004)]["order_m1.x"] == pytest.approx(1.22, abs=0.15)
    assert rows[("jacobi-x1", 0.004)]["order_m1.x"] == pytest.approx(2.07, abs=0.15)
    assert rows[("jacobi", 0.032)]["status"] == "unstable"
    assert rows[("jacobi-x1", 0.001)]["status"] == "ok"
    failed = [r for r in summary["rows"] if r["algorithm"].startswith("strong")]
    assert failed and all(r["status"] == "failed" and "NotConverged" in r["reason"] for r in failed)
    with open(tmp_path / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(steps) * len(algorithms)
    for name in ("study_error.png", "study_walltime.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert all(math.isfinite(float(r["wall_time"])) for r in table)


def test_sweep_rejects_steps_that_miss_the_comparison_grid(scenario_file, tmp_path):
    with pytest.raises(ValueError, match="does not divide the comparison interval"):
        run_sweep(scenario_file, [0.003, 0.004], ["jacobi"], out=tmp_path)


def test_algorithm_specifications(scenario_file):
    from master.engine import scenario
    sc = scenario.load(scenario_file)
    v = ENDO_AM.variant("jacobi-extrapolated:extrapolation=2;hold=end", sc)
    assert (v.name, v.options) == ("jacobi-extrapolated", {"extrapolation": 2, "hold": "end"})
    assert ENDO_AM.variant("strong", sc).options["connections"] == {}  # not the Endo AM roles
    with pytest.raises(ValueError, match="unknown algorithm or preset"):
        ENDO_AM.variant("jacobbi", sc)


def test_resume_keeps_finished_runs_and_min_step_skips(scenario_file, tmp_path, dask_cluster):
    kwargs = dict(out=tmp_path, compare_interval=0.004, compare=["m1.x"], scheduler=dask_cluster.scheduler_address)
    first = run_sweep(scenario_file, [0.002, 0.004], ["jacobi"], **kwargs)
    again = run_sweep(scenario_file, [0.001, 0.002, 0.004], ["jacobi"], resume=True,
                      min_step={"jacobi": 0.002}, **kwargs)
    walls = lambda s: {r["step"]: r["wall_time"] for r in s["rows"]}  # noqa: E731
    assert walls(again) == walls(first)  # nothing re-run, 1 ms skipped


def test_relative_output_folder_from_another_working_directory(scenario_file, tmp_path, monkeypatch):
    """`master sweep x.yaml --out results/s` run from a folder that is not the scenario's:
    the runs must find the FMU snapshot (relative paths in a scenario are taken from the
    scenario's folder, so the sweep must hand them absolute paths)."""
    monkeypatch.chdir(tmp_path)
    summary = run_sweep(scenario_file, [0.002, 0.004], ["jacobi"], jobs=1, out="relative/out",
                        compare_interval=0.004, compare=["m1.x"])
    assert [r["status"] for r in summary["rows"]] == ["ok", "ok"], [r["reason"] for r in summary["rows"]]
    assert (tmp_path / "relative" / "out" / "sweep.csv").exists()


def test_every_pair_is_checked_before_any_run(scenario_file, tmp_path):
    """stop 3.2 s: 0.3 ms does not divide it (and neither the 1.2 ms grid it must land on... it
    does not divide 3.2 s either); an unknown option of one variant: all said at once."""
    with pytest.raises(ValueError) as info:
        run_sweep(scenario_file, [0.0003, 0.0006, 0.0012], ["jacobi", "jacobi-extrapolated:extrapolaton=1"],
                  out=tmp_path, compare_interval=0.0012)
    text = str(info.value)
    assert "nothing was run" in text
    assert text.count("is not a whole number of steps") == 6  # 3 steps x 2 variants
    assert "unknown option 'extrapolaton'" in text
    assert not any(tmp_path.glob("jacobi_h*"))  # no run folder was made


def test_command_exits_non_zero_when_no_run_succeeds(scenario_file, tmp_path):
    from master.cli.main import main
    args = ["sweep", str(scenario_file), "--steps", "0.002", "0.004", "--stop", "0.4", "--out", str(tmp_path),
            "--algorithms", "strong:method=fixed_point;relaxation=0.05;max_iter=2", "--compare", "m1.x"]
    # two heavily under-relaxed iterations cannot converge: every run fails (NotConverged)
    assert main(args) == 3
    assert main([*args[:-4], "--algorithms", "jacobi", "--compare", "m1.x"]) == 0
