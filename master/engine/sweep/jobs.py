"""The runs of a sweep: one (algorithm variant, step) scenario each, as tasks on
dask.distributed (:class:`master.engine.study.cluster.TaskRunner`).

A row (:func:`new_row`) is what a run reports: algorithm label, step, folder, status
(ok / unstable / failed), reason, wall time, real-time factor, iterations per step; the
comparison adds max_/rms_/order_ columns per compared output.
"""
from __future__ import annotations

import copy
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, List, Optional

from master.engine import execution, observers, scenario
from master.engine.scenario import compose
from master.engine.scenario import STEP_RTOL, LoadOptions
from master.engine.study.cluster import one_line
from master.engine.study.runs import Deadline, RunTimeout


@dataclass(frozen=True)
class Variant:
    """One algorithm of the sweep: label in the table, registered name, options."""

    label: str
    name: str
    options: dict = field(default_factory=dict)


def new_row(label: str, step: float, folder: str, status: str = "failed", reason: str = "", **values) -> dict:
    """A result row; numbers not yet known are NaN."""
    row = {"algorithm": label, "step": step, "folder": folder, "status": status, "reason": reason,
           "wall_time": math.nan, "rtf": math.nan, "iterations": math.nan}
    row.update(values)
    return row


def by_algorithm(rows: Iterable[dict]) -> Dict[str, List[dict]]:
    """Rows grouped by algorithm label (first-seen order), each group sorted by step."""
    groups: Dict[str, List[dict]] = {}
    for r in rows:
        groups.setdefault(r["algorithm"], []).append(r)
    for group in groups.values():
        group.sort(key=lambda r: r["step"])
    return groups


def load_variant(path: Path, variant: Variant, step: float, output: Path, compare_interval: float,
                 overrides: LoadOptions = LoadOptions(), fmus: Optional[Dict[str, str]] = None):
    """The scenario with the variant's algorithm (replacing the file's), the step, and a
    recording interval that lands on the comparison grid; overrides: stop and sets."""
    data, origins = scenario.compose.read(Path(path))
    data = compose.with_fmus(data, fmus)
    data["algorithm"] = {"name": variant.name, **copy.deepcopy(variant.options)}
    interval = compare_interval / step
    if abs(interval - round(interval)) > 1e-6 * interval or round(interval) < 1:
        raise ValueError(f"step {step:g} s does not divide the comparison interval {compare_interval:g} s")
    rec = dict(data.get("recording") or {})
    rec["interval"] = int(round(interval))
    data["recording"] = rec
    options = LoadOptions(step=step, stop=overrides.stop, sets=overrides.sets, output=str(output))
    return scenario.parse(data, Path(path), None, options, origins)


def run_one(job: dict) -> dict:
    """Worker: one (variant, step) run; never raises (the reason goes into the row)."""
    variant, step = Variant(**job["variant"]), job["step"]
    row = new_row(variant.label, step, job["output"])
    t0 = time.perf_counter()
    try:
        sc = load_variant(Path(job["scenario"]), variant, step, Path(job["output"]), job["compare_interval"],
                          LoadOptions(stop=job["stop"], sets=job["sets"]), job.get("fmus"))
        recorder = observers.CsvRecorder(sc.output)
        report = observers.JsonReport(sc.output, recorder, extra={"sweep": {"algorithm": variant.label,
                                                                              "options": variant.options}})
        obs = [recorder, report] + ([Deadline(job["timeout"])] if job.get("timeout") else [])
        try:
            result = execution.run(sc, obs)
        except RunTimeout as exc:
            row["wall_time"], row["reason"] = time.perf_counter() - t0, str(exc)
            return row
        row["wall_time"] = result.wall_time
        stepping = result.stepping_time or result.wall_time
        row["rtf"] = (result.time_reached - sc.start) / stepping if stepping > 0 else math.nan
        row["iterations"] = result.algorithm_stats.get("iterations_per_step_mean", math.nan)
        row["evaluations"] = result.algorithm_stats.get("evaluations_per_step_mean", math.nan)
        if result.status == "ok":
            row["status"] = "ok"
        else:
            row["reason"] = (result.error or {}).get("message", result.status)
            row["time_reached"] = result.time_reached
    except Exception as exc:  # a failing run must not stop the sweep (strong: NotConverged)
        row["wall_time"] = time.perf_counter() - t0
        row["reason"] = one_line(exc)
    return row


def previous_row(job: dict) -> Optional[dict]:
    """The row of a finished run in job['output'] (same algorithm, options, step, stop), or None."""
    try:
        rep = json.loads(Path(job["output"], "report.json").read_text())
    except (OSError, ValueError):
        return None
    variant = job["variant"]
    same = (rep.get("status") in ("ok", "error") and rep.get("algorithm", {}).get("name") == variant["name"]
            and abs(rep.get("step", -1) - job["step"]) <= STEP_RTOL * job["step"]
            and (job["stop"] is None or abs(rep.get("stop", -1) - job["stop"]) < 1e-9)
            and rep.get("sweep", {}).get("options", variant["options"]) == variant["options"])
    if not same or rep.get("status") != "ok":
        return None
    stats = rep["algorithm"].get("stats") or {}
    return new_row(variant["label"], job["step"], job["output"], "ok", wall_time=rep.get("wall_time", math.nan),
                   rtf=rep.get("realtime_factor", math.nan),
                   iterations=stats.get("iterations_per_step_mean", math.nan))


def call(task: dict) -> dict:
    """Worker: task['fn'](task['job']) (the sweep's runs and the profile's reference job)."""
    return task["fn"](task["job"])
