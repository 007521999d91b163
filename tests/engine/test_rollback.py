"""Rollback: one :class:`master.engine.snapshot.Snapshot` for every algorithm that repeats
steps, and what it must not do after fmi2Fatal."""
from __future__ import annotations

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
