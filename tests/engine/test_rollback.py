"""Rollback: one :class:`master.engine.snapshot.Snapshot` for every algorithm that repeats
steps, and what it must not do after fmi2Fatal."""
from __future__ import annotations

import pytest
import yaml

from master.engine import execution, scenario
from tests.helpers import build_call_log_fmu, run_recorded
from tests.helpers.fmi3_fmus import build_fmi3_fmu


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


def test_a_terminate_request_of_a_rolled_back_attempt_does_not_end_the_run(tmp_path):
    """Two FMI 3.0 stoppers under on_discard: retry, 0.1 s steps: 'quit' completes any step
    longer than 0.06 s asking to terminate (terminateSimulation), 'guard', stepped after it,
    discards any step longer than 0.06 s. Every 0.1 s attempt therefore asks to terminate
    and is then rolled back; its two 0.05 s halves neither discard nor ask. The request
    belonged to the undone attempt, so the run goes on to the stop time: status ok, every
    step taken, one discard per step, y = t for both units. Alone, 'quit' ends the run at
    0.1 s: the attempt does ask to terminate."""
    fmu = build_fmi3_fmu("fmi3_stopper", tmp_path)
    data = {"units": {"quit": {"fmu": str(fmu), "parameters": {"quit_step": 0.06}},
                      "guard": {"fmu": str(fmu), "parameters": {"max_step": 0.06}}},
            "algorithm": "jacobi", "on_discard": "retry", "stop": 0.5, "step": 0.1,
            "recording": {"variables": ["quit.y", "guard.y"]}, "output": str(tmp_path / "retry")}
    path = tmp_path / "retry.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    result, report, col = run_recorded(path)
    assert result.status == "ok", result.failure
    assert result.steps_taken == 5 and report["time_reached"] == pytest.approx(0.5)
    assert [d["unit"] for d in result.discarded_steps] == ["guard"] * 5
    assert [d["step"] for d in result.discarded_steps] == [0.1] * 5
    assert [d["time"] for d in result.discarded_steps] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4], abs=1e-12)
    assert list(col["time"]) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5], abs=1e-12)
    assert list(col["quit.y"]) == pytest.approx(list(col["time"]), abs=1e-12)
    assert list(col["guard.y"]) == pytest.approx(list(col["time"]), abs=1e-12)
    # the same 'quit' alone: its first 0.1 s step completes asking to terminate, and the run ends there
    del data["units"]["guard"]
    data.update(recording={"variables": ["quit.y"]}, output=str(tmp_path / "alone"))
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    result, report, _ = run_recorded(path)
    assert result.status == "terminated" and report["time_reached"] == pytest.approx(0.1)
