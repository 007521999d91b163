"""One run of a study on a worker: the base scenario with the point's values, step and
algorithm, its metrics computed from the recorded columns; the row it reports.

:func:`run_point` never raises: a scenario that fails to load, an FMU or algorithm error,
a timeout are ``failed`` rows; a non-finite exchanged output (the engine stops the run
there) or the profile's divergence rule make a ``diverged`` row, whose metrics cover the
rows recorded up to that point. The reason is in the row.
"""
from __future__ import annotations

import math
import shutil
import tempfile
import time
from pathlib import Path


from master.engine import execution, observers, scenario
from master.engine.results import RESULTS, read_results
from master.engine.scenario import LoadOptions, compose
from master.engine.study.cluster import flat, materialize, one_line

STATUSES = ("ok", "diverged", "failed")


class RunTimeout(Exception):
    """The run exceeded the study's wall-time limit per run."""


class Deadline(observers.Observer):
    """Stops a run (between two steps) once ``seconds`` of wall time have passed."""

    def __init__(self, seconds: float):
        self.seconds = seconds
        self.t0 = time.perf_counter()

    def observe(self, k, t):
        if time.perf_counter() - self.t0 > self.seconds:
            raise RunTimeout(f"timed out after {self.seconds:g} s of wall time (t = {t:g} s)")


def new_row(task: dict, status: str = "failed", reason: str = "") -> dict:
    """The row of a task; metrics not (yet) known are NaN."""
    row = {"run": task["id"], **dict(task["values"]), "step": task["step"], "algorithm": task["algorithm"],
           "status": status, "reason": reason}
    row.update({m: math.nan for m in task["metrics"]})
    row.update(wall_time=math.nan, time_reached=math.nan, folder=task.get("folder") or "")
    return row


def load_point(task: dict, output: Path):
    """The checked scenario of a task (its FMUs: the study's snapshot, or shipped copies)."""
    fmus = materialize(task["shipped"]) if task.get("shipped") else task.get("fmus")
    data, origins = scenario.compose.read(Path(task["scenario"]))
    data = compose.with_fmus(data, fmus)
    name, options = task["algorithm_name"], task.get("algorithm_options") or None
    return scenario.parse(data, Path(task["scenario"]), None,
                          LoadOptions(step=task["step"], stop=task["stop"], sets=task["sets"], algorithm=name,
                                      algorithm_options=options, output=str(output)), origins)


def compute_metrics(profile, names, table) -> dict:
    out = {}
    for name in names:
        try:
            out[name] = float(profile.metric(name).fn(table))
        except Exception:  # noqa: BLE001 - e.g. no rows; the metric is unknown, not the run
            out[name] = math.nan
    return out


def run_point(task: dict) -> dict:
    """Worker: run one point of the study; returns its row (see the module doc)."""
    row = new_row(task)
    keep = bool(task.get("folder"))
    folder = Path(task["folder"]) if keep else Path(tempfile.mkdtemp(prefix="study_run_"))
    t0 = time.perf_counter()
    try:
        sc = load_point(task, folder)
        recorder = observers.CsvRecorder(folder)
        obs = [recorder]
        if keep:
            obs.append(observers.JsonReport(folder, recorder, extra={"study": {"run": task["id"],
                                                                               "values": dict(task["values"])}}))
        if task.get("timeout"):
            obs.append(Deadline(task["timeout"]))
        try:
            result = execution.run(sc, obs)
        except RunTimeout as exc:
            row["reason"] = str(exc)
            row["wall_time"] = time.perf_counter() - t0
            return row
        row["wall_time"], row["time_reached"] = result.wall_time, result.time_reached
        error = result.error or {}
        non_finite = result.status == "error" and "non_finite" in error  # the engine's screening
        if result.status != "ok" and not non_finite:
            row["reason"] = flat(error.get("message", result.status))
            return row
        table = read_results(folder / RESULTS)
        profile = task["profile"]
        row.update(compute_metrics(profile, task["metrics"], table))  # diverged: up to the last finite row
        why = flat(error["message"]) if non_finite else profile.diverged(table)
        row["status"], row["reason"] = ("diverged", why) if why else ("ok", "")
    except Exception as exc:  # noqa: BLE001 - a failing run must not stop the study
        row["reason"] = one_line(exc)
        if math.isnan(row["wall_time"]):
            row["wall_time"] = time.perf_counter() - t0
    finally:
        if not keep:
            shutil.rmtree(folder, ignore_errors=True)
    return row
