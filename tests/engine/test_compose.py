"""Scenario composition (``extends``): the merge rules of docs/scenario.md, errors that name
the file in which the bad key stands, and the paper cases built on quick.yaml."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from master.engine import loading
from master.engine.request import RunRequest
from master.engine.scenario import ScenarioError, compose, load

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def base(fmus: Path) -> dict:
    return {"name": "base", "units": {"ramp": {"fmu": str(fmus / "ramp.fmu"), "parameters": {"c": 1.0, "s": 2.0}},
                                      "integ": {"fmu": str(fmus / "integrator.fmu"), "parameters": {"k": 3.0}}},
            "connections": ["ramp.y -> integ.u"], "algorithm": {"name": "gauss-seidel", "order": ["ramp", "integ"]},
            "stop": 1.0, "step": 0.01, "recording": {"variables": ["integ.x"], "interval": 2}, "output": "out_base"}


def write(folder: Path, name: str, data: dict) -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_merge_rules():
    b = {"units": {"a": {"fmu": "a.fmu", "parameters": {"x": 1, "y": 2}}, "b": {"fmu": "b.fmu"}},
         "connections": ["a.o -> b.i"], "stop": 1.0}
    over = {"units": {"a": {"parameters": {"y": 5}}, "b": None, "c": {"fmu": "c.fmu"}}, "connections": [], "stop": 2.0}
    assert compose.merge(b, over) == {"units": {"a": {"fmu": "a.fmu", "parameters": {"x": 1, "y": 5}},
                                                "c": {"fmu": "c.fmu"}}, "connections": [], "stop": 2.0}
    assert b["units"]["a"]["parameters"] == {"x": 1, "y": 2}  # the base is not changed


def test_child_overrides_one_parameter_and_keeps_the_rest(tmp_path, test_fmus):
    write(tmp_path, "base.yaml", base(test_fmus))
    child = write(tmp_path, "child.yaml", {"extends": "base.yaml", "units": {"integ": {"parameters": {"x0": 0.5}}},
                                           "stop": 2.0})
    sc = load(child)
    assert sc.name == "child"                                    # name is not inherited
    assert sc.output == (Path.cwd() / "results" / "child").resolve()   # nor output
    assert dict(sc.unit("integ").parameters) == {"k": 3.0, "x0": 0.5}
    assert dict(sc.unit("ramp").parameters) == {"c": 1.0, "s": 2.0}
    assert (sc.stop, sc.step, sc.n_steps) == (2.0, 0.01, 200)
    assert sc.algorithm.options["order"] == ["ramp", "integ"] and sc.recording.interval == 2


def test_relative_fmu_paths_belong_to_the_file_they_stand_in(tmp_path, test_fmus):
    (tmp_path / "bases").mkdir()
    data = base(test_fmus)
    data["units"]["ramp"]["fmu"] = "../ramp_copy.fmu"          # relative to bases/
    (tmp_path / "ramp_copy.fmu").write_bytes((test_fmus / "ramp.fmu").read_bytes())
    write(tmp_path / "bases", "base.yaml", data)
    (tmp_path / "cases").mkdir()
    child = write(tmp_path / "cases", "c.yaml", {"extends": "../bases/base.yaml"})
    assert load(child).unit("ramp").fmu == (tmp_path / "ramp_copy.fmu").resolve()


def test_bad_key_is_reported_against_the_file_it_stands_in(tmp_path, test_fmus):
    data = base(test_fmus)
    data["units"]["integ"]["parameters"]["kk"] = 1.0              # a typo in the base
    write(tmp_path, "base.yaml", data)
    child = write(tmp_path, "child.yaml", {"extends": "base.yaml", "units": {"ramp": {"parameters": {"cc": 2.0}}}})
    with pytest.raises(ScenarioError) as info:
        load(child)
    by_key = {p.key: p.source for p in info.value.problems}
    assert by_key == {"units.integ.parameters.kk": str(tmp_path / "base.yaml"),
                      "units.ramp.parameters.cc": str(child)}


def test_missing_base_and_circles_are_errors(tmp_path, test_fmus):
    child = write(tmp_path, "child.yaml", {"extends": "nowhere.yaml"})
    with pytest.raises(ScenarioError, match="cannot read base scenario .*nowhere.yaml") as info:
        load(child)
    assert info.value.problems[0].source == str(child) and info.value.problems[0].key == "extends"
    write(tmp_path, "a.yaml", {"extends": "b.yaml"})
    write(tmp_path, "b.yaml", {"extends": "a.yaml"})
    with pytest.raises(ScenarioError, match="circle"):
        load(tmp_path / "a.yaml")


def test_paper_cases_hold_only_what_differs_from_quick(fmu_dir):
    quick = loading.load(RunRequest(SCENARIOS / "quick.yaml", fmu_dir=fmu_dir))
    for case, (pattern, K) in {1: (0, 0.249), 2: (0, 0.003), 3: (1, 0.249), 4: (1, 0.003)}.items():
        path = SCENARIOS / f"case{case}.yaml"
        assert len(path.read_text().splitlines()) < 25
        sc = loading.load(RunRequest(path, fmu_dir=fmu_dir))
        assert sc.name == f"case{case}" and sc.stop == 112.0
        assert sc.unit("path").parameters["flow_pattern"] == pattern and sc.unit("arm").parameters["K"] == K
        assert sc.connections == quick.connections and sc.recording == quick.recording
        assert sc.algorithm == quick.algorithm and sc.step == quick.step and sc.plots == quick.plots
