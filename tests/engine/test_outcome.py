"""The typed outcome of a run: status strings, the failure record and its one serialiser."""
from __future__ import annotations

import json

from master.engine.fmi import FmiCallError
from master.engine.outcome import Failure, FailureKind, RunError, RunStatus, failure_of


def test_status_is_written_and_compared_as_its_report_string():
    assert json.dumps({"status": RunStatus.UNIT_ENDED}) == '{"status": "terminated"}'
    assert f"{RunStatus.INTERRUPTED}: 3 steps" == "interrupted: 3 steps"
    assert RunStatus.OK == "ok" and RunStatus("error") is RunStatus.ERROR


def test_a_phase_in_which_several_units_failed_lists_each():
    a = FmiCallError("a", "fmi2ExitInitializationMode", 3, 0.0, ["Error [x] a failed"])
    c = FmiCallError("c", "fmi2ExitInitializationMode", 4, None)
    exc = RunError("fmi2ExitInitializationMode", [a, c])
    each = [{"kind": "fmi", "message": str(a), "unit": "a", "function": "fmi2ExitInitializationMode",
             "status": "Error", "time": 0.0, "log_messages": ["Error [x] a failed"]},
            {"kind": "fmi", "message": str(c), "unit": "c", "function": "fmi2ExitInitializationMode",
             "status": "Fatal", "time": None, "log_messages": []}]
    assert failure_of(exc).to_report() == {"kind": "fmi", "message": str(exc),
                                           "phase": "fmi2ExitInitializationMode", "errors": each}
    # one unit: its call is the record's own (unit, function, status, time, log)
    one = failure_of(RunError("fmi2ExitInitializationMode", [a])).to_report()
    assert one == {**each[0], "message": str(RunError("fmi2ExitInitializationMode", [a])),
                   "phase": "fmi2ExitInitializationMode", "errors": [each[0]]}


def test_only_what_applies_is_written():
    f = Failure(FailureKind.NON_FINITE, "unit 'r': output 'y' is inf", "stepping", "r", time=1.5, variable="y",
                variables=("r.y", "r.z"))
    assert f.to_report() == {"kind": "non_finite", "message": "unit 'r': output 'y' is inf", "phase": "stepping",
                             "unit": "r", "variable": "y", "time": 1.5, "non_finite": ["r.y", "r.z"]}
    aborted = Failure(FailureKind.ABORTED, "aborted", "stepping", time=2.0, signal="SIGTERM")
    assert aborted.to_report() == {"kind": "aborted", "message": "aborted", "phase": "stepping", "time": 2.0,
                                   "signal": "SIGTERM", "aborted": True}
    loading = failure_of(RuntimeError("cannot load x.fmu"))
    assert loading.kind is FailureKind.LOADING and loading.to_report() == {
        "kind": "loading", "message": "cannot load x.fmu", "phase": "loading"}
