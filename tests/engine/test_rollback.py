"""Rollback: one :class:`master.engine.snapshot.Snapshot` for every algorithm that repeats
steps, and what it must not do after fmi2Fatal."""
from __future__ import annotations

import pytest
import yaml

from master.engine import execution, scenario
from tests.helpers import build_call_log_fmu


def test_no_call_after_fatal_inside_a_strong_coupling_step(tmp_path, test_fmus, monkeypatch):
    # FMI 2.0 sec. 2.1.3: after fmi2Fatal "it is not possible to call any other function
    # for any of the FMU instances". The fatal FMU logs every call it receives; its step
    # from 0.2 s would pass t_fatal = 0.25 s, inside the strong coupling's iteration (both
    # units are fed, so both are rolled back and their states saved).
    fatal = build_call_log_fmu("fatal", tmp_path)
    log = tmp_path / "calls.txt"
    monkeypatch.setenv("CFMU_CALL_LOG", str(log))
    data = {"units": {"integ": {"fmu": str(test_fmus / "integrator.fmu"), "parameters": {"x0": 1.0}},
                      "fat": {"fmu": str(fatal), "parameters": {"t_fatal": 0.25}}},
            "connections": ["integ.x -> fat.u", "fat.y -> integ.u"],
            "algorithm": "strong", "stop": 1.0, "step": 0.1, "output": str(tmp_path / "o")}
    path = tmp_path / "fatal.yaml"
    path.write_text(yaml.safe_dump(data))
    result = execution.run(scenario.parse(data, path), [])
    assert result.status == "error" and result.steps_taken == 2
    calls = [line.split() for line in log.read_text().splitlines()]
    fatal_at = calls.index(["fmi2DoStep", "4"])
    assert ["fmi2GetFMUstate", "0"] in calls[:fatal_at]  # the rollback saved its state
    assert calls[fatal_at + 1:] == []


def test_a_restored_unit_takes_its_terminate_request_back():
    # the step that asked to end the run is undone for the restored units only
    from types import SimpleNamespace

    from master.engine.run_control import RunControl
    from master.engine.snapshot import Snapshot

    calls = []

    def unit(name):
        inst = SimpleNamespace(get_state=lambda: f"{name}-state", free_state=lambda s: calls.append(("free", s)),
                               set_state=lambda s: calls.append(("set", s)), fatal=False, component=object())
        return SimpleNamespace(name=name, inst=inst, info=SimpleNamespace(path=name))

    a, b = unit("a"), unit("b")
    system = SimpleNamespace(units=[a, b], out_bank={}, in_bank={}, control=RunControl())
    snap = Snapshot(system, [a])
    snap.save_states()
    system.control.request_terminate("b")
    system.control.request_terminate("a")
    snap.restore_states()
    assert system.control.terminate_requests == ["b"] and calls == [("set", "a-state")]


@pytest.mark.parametrize("algorithm, on_discard, rolled_back", [
    ("jacobi", "stop", []),
    ("jacobi", "retry", ["src", "dst"]),
    ("adaptive", "stop", ["src", "dst"]),
    ("strong", "stop", ["dst"]),   # strong coupling iterates (and rolls back) the fed units only
])
def test_the_rollback_permission_follows_the_declared_needs(tmp_path, algorithm, on_discard, rolled_back):
    from master.engine.execution import rollback_units
    from master.engine.scenario import load
    from tests.engine.test_scenario import md_fmu

    md_fmu(tmp_path / "src.fmu", [("y", "output", "Real", "m")], state=True)
    md_fmu(tmp_path / "dst.fmu", [("u", "input", "Real", "m"), ("z", "output", "Real", "m")], state=True)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"units": {"src": {"fmu": "src.fmu"}, "dst": {"fmu": "dst.fmu"}},
                                    "connections": ["src.y -> dst.u"], "algorithm": algorithm,
                                    "on_discard": on_discard, "stop": 1.0, "step": 0.1}, sort_keys=False))
    assert rollback_units(load(path)) == rolled_back
