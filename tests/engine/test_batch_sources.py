"""Every scenario source through the one loader, in the batch commands too: `master sweep`
and `master study` on an SSP base scenario (exported from the two-mass YAML scenario with
`master export-ssp`) give the numbers of the YAML scenario; `--fmu-dir` takes the units'
FMU files from a folder; `--set` values are typed once.

The expected values are the YAML scenario's own runs (the SSP archive carries the same
FMUs, parameters and connections, so every run must agree to the last bit), and for the
grid single runs of the YAML scenario with each grid value."""
from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from master.cli.main import main
from master.engine import execution, loading, observers
from master.engine.request import RunRequest, SetValue, parse_set
from master.engine.results import read_results
from master.engine.scenario import ScenarioError

NUMERIC = ("max_m1.x", "rms_m1.x", "order_m1.x", "iterations")


@pytest.fixture(scope="module")
def ssp_file(two_mass, tmp_path_factory):
    path = tmp_path_factory.mktemp("ssp") / "two_mass.ssp"
    assert main(["export-ssp", str(two_mass), "-o", str(path)]) == 0
    return path


def table(path: Path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_parse_set_reads_the_value_once_as_yaml():
    assert parse_set("m1.k=2") == SetValue("m1", "k", 2)
    assert parse_set("m1.on=true").value is True
    assert parse_set("k=0.5") == SetValue("", "k", 0.5)          # one FMU: the variable alone
    assert parse_set("SuT.mass.k=3") == SetValue("SuT", "mass.k", 3)  # the loader resolves dotted units
    with pytest.raises(ValueError, match="expected unit.variable=value"):
        parse_set("m1.k")


def test_sweep_of_an_ssp_base_scenario_has_the_yaml_numbers(two_mass, ssp_file, tmp_path):
    args = ["--steps", "0.002", "0.004", "--algorithms", "jacobi", "gauss-seidel", "--jobs", "1", "--stop", "0.4",
            "--compare-interval", "0.004", "--compare", "m1.x", "--set", "m2.k=30"]
    assert main(["sweep", str(two_mass), *args, "--out", str(tmp_path / "yaml")]) == 0
    assert main(["sweep", str(ssp_file), *args, "--out", str(tmp_path / "ssp")]) == 0
    a, b = table(tmp_path / "yaml" / "sweep.csv"), table(tmp_path / "ssp" / "sweep.csv")
    assert [(r["step"], r["algorithm"], r["status"]) for r in a] == [(r["step"], r["algorithm"], r["status"])
                                                                     for r in b]
    assert len(a) == 4 and all(r["status"] == "ok" for r in a)
    for ra, rb in zip(a, b):
        assert [ra[c] for c in NUMERIC] == [rb[c] for c in NUMERIC]
        ya, yb = read_results(Path(ra["folder"]) / "results.csv"), read_results(Path(rb["folder"]) / "results.csv")
        assert (ya["m1.x"] == yb["m1.x"]).all() and (ya["m2.x"] == yb["m2.x"]).all()
    # the --set reached the runs of both: m2's spring is not the file's
    report = yaml.safe_load((Path(b[0]["folder"]) / "report.json").read_text())
    assert report["units"]["m2"]["parameters"]["k"] == 30


def study_file(folder: Path, scenario: Path, output: Path) -> Path:
    path = folder / f"{scenario.stem}_{scenario.suffix[1:]}.yaml"
    path.write_text(yaml.safe_dump({"scenario": str(scenario), "grid": {"m1.k": [20.0, 80.0]}, "steps": [0.002],
                                    "metrics": ["absmax:m1.x", "final:m2.x"], "stop": 0.4, "output": str(output)}))
    return path


def test_study_of_an_ssp_base_scenario_has_the_yaml_numbers(two_mass, ssp_file, tmp_path, dask_cluster):
    for scenario, name in ((two_mass, "yaml"), (ssp_file, "ssp")):
        spec = study_file(tmp_path, scenario, tmp_path / name)
        assert main(["study", str(spec), "--scheduler", dask_cluster.scheduler_address, "--no-progress"]) == 0
    a, b = table(tmp_path / "yaml" / "study.csv"), table(tmp_path / "ssp" / "study.csv")
    assert [r["status"] for r in a] == [r["status"] for r in b] == ["ok", "ok"]
    for ra, rb in zip(a, b):
        assert (ra["m1.k"], ra["absmax:m1.x"], ra["final:m2.x"]) == (rb["m1.k"], rb["absmax:m1.x"], rb["final:m2.x"])
    # each grid value reached its SSP run: a single run of the YAML scenario with that value
    for row, k in zip(b, (20.0, 80.0)):
        sc = loading.load(RunRequest(two_mass, sets=(SetValue("m1", "k", k),), step=0.002, stop=0.4,
                                     output=tmp_path / f"single_{k:g}"))
        execution.run(sc, [observers.CsvRecorder(sc.output)])
        x = read_results(sc.output / "results.csv")
        assert float(row["absmax:m1.x"]) == float(np.max(np.abs(x["m1.x"])))
        assert float(row["final:m2.x"]) == float(x["m2.x"][-1])
    assert a[0]["final:m2.x"] != a[1]["final:m2.x"]


def test_fmu_dir_takes_the_units_fmus_from_a_folder(two_mass, tmp_path, capsys):
    original = {u.name: u.fmu for u in loading.load(RunRequest(two_mass)).units}
    folder = tmp_path / "other"
    folder.mkdir()
    name = Path(original["m1"]).name
    shutil.copy2(original["m1"], folder / name)
    sc = loading.load(RunRequest(two_mass, fmu_dir=folder))
    assert {u.name: u.fmu for u in sc.units} == {n: (folder / name).resolve() for n in original}
    assert main(["info", str(two_mass), "--fmu-dir", str(folder)]) == 0
    assert f"unit m1: {(folder / name).resolve()}" in capsys.readouterr().out
    # a unit whose file is not in the folder keeps its own; a missing folder is a usage error
    assert {u.fmu for u in loading.load(RunRequest(two_mass, fmu_dir=tmp_path)).units} == set(original.values())
    assert main(["run", str(two_mass), "--fmu-dir", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]) == 2
    assert "--fmu-dir" in capsys.readouterr().err


def test_typed_set_problems_name_the_set(two_mass):
    with pytest.raises(ScenarioError) as exc:
        loading.load(RunRequest(two_mass, sets=(parse_set("m1.kk=1"), parse_set("m3.k=1"), parse_set("m1.k=soft"))))
    text = str(exc.value)
    assert "--set[0] 'm1.kk=1': unit 'm1' has no variable 'kk'; did you mean 'k'?" in text
    assert "--set[1] 'm3.k=1': unknown unit 'm3'" in text
    assert "--set[2] 'm1.k=soft'" in text and len(exc.value.problems) == 3
