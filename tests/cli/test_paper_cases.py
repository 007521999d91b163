"""``master paper-cases``: the scenarios come from a project folder (the checkout by default),
so the command also works from an installed package pointed at a folder of scenarios."""
from __future__ import annotations

from pathlib import Path

from master.cli.main import main
from master.endo_am.paper_cases import PROJECT, case_task


def test_the_checkout_is_the_default_project():
    assert (PROJECT / "scenarios" / "case1.yaml").is_file()
    assert PROJECT == Path(__file__).resolve().parents[2]


def test_a_project_without_scenarios_is_refused_before_anything_runs(tmp_path, capsys):
    assert main(["paper-cases", "--project", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"--project {tmp_path}: no scenarios/ folder" in err
    assert not (tmp_path / "out").exists() and not (tmp_path / "docs").exists()


def test_a_case_runs_the_project_scenario_on_the_given_fmus(tmp_path):
    task = case_task("case2_compensated", tmp_path / "out", 0.002, project=tmp_path, fmu_dir=tmp_path / "fmus")
    assert task.request.source == tmp_path / "scenarios" / "case2_compensated.yaml"
    assert task.request.fmu_dir == tmp_path / "fmus" and task.request.step == 0.002
    assert Path(task.request.output) == tmp_path / "out" / "case2_compensated"
