"""The runs of a sweep: one (algorithm variant, step) scenario each, in worker processes.

A row (:func:`new_row`) is what a run reports: algorithm label, step, folder, status
(ok / unstable / failed), reason, wall time, real-time factor, iterations per step; the
comparison adds max_/rms_/order_ columns per compared output.
"""
from __future__ import annotations

import copy
import json
import math
import multiprocessing
import time
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence


from master.engine import execution, observers, scenario
from master.engine.scenario import STEP_RTOL, LoadOptions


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


def with_fmus(data: dict, fmus: Optional[Dict[str, str]]) -> dict:
    """The scenario mapping with the units' FMU files replaced by the sweep's snapshot."""
    for unit, path in (fmus or {}).items():
        spec = data["units"][unit]
        if isinstance(spec, str):
            data["units"][unit] = {"fmu": path}
        else:
            spec["fmu"] = path
    return data


def one_line(exc: Exception, limit: int = 300) -> str:
    """The exception as one table cell: every line of its message (a ScenarioError lists
    its problems on the following lines), joined with '; ', at most limit characters."""
    lines = [ln.strip() for ln in f"{type(exc).__name__}: {exc}".splitlines() if ln.strip()]
    text = "; ".join(lines)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def load_variant(path: Path, variant: Variant, step: float, output: Path, compare_interval: float,
                 overrides: LoadOptions = LoadOptions(), fmus: Optional[Dict[str, str]] = None):
    """The scenario with the variant's algorithm (replacing the file's), the step, and a
    recording interval that lands on the comparison grid; overrides: stop and sets."""
    data, origins = scenario.compose.read(Path(path))
    data = with_fmus(data, fmus)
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
        result = execution.run(sc, [recorder, report])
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


def _child(fn, job, conn):
    try:
        conn.send(fn(job))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, never lost
        conn.send({"reason": f"{type(exc).__name__}: {exc}"})
    finally:
        conn.close()


def run_parallel(tasks, jobs: int, timeout: Optional[float] = None):
    """Run (kind, fn, job) tasks, each in its own process, at most ``jobs`` at a time;
    yields (kind, job, result) as they finish. A worker that crashes (no result) or
    exceeds ``timeout`` [s] yields {'reason': ...} instead, and the others go on.
    Processes are forked where possible (the parent has read model descriptions only,
    no FMU is loaded), else spawned."""
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    queue = list(tasks)
    running = []  # (process, conn, kind, job, started)
    while queue or running:
        while queue and len(running) < jobs:
            kind, fn, job = queue.pop(0)
            parent, child = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(fn, job, child), daemon=True)
            proc.start()
            child.close()
            running.append((proc, parent, kind, job, time.monotonic()))
        ready = wait([r[1] for r in running] + [r[0].sentinel for r in running], timeout=1.0)
        still = []
        for proc, conn, kind, job, started in running:
            result = None
            if conn in ready or proc.sentinel in ready:
                try:
                    result = conn.recv() if conn.poll() else None
                except (EOFError, OSError):
                    result = None
                if result is None and proc.is_alive():
                    still.append((proc, conn, kind, job, started))
                    continue
                proc.join(5)
                if result is None:
                    result = {"reason": f"worker died (exit code {proc.exitcode})"}
            elif timeout is not None and time.monotonic() - started > timeout:
                proc.kill()
                proc.join(5)
                result = {"reason": f"timed out after {timeout:g} s"}
            else:
                still.append((proc, conn, kind, job, started))
                continue
            conn.close()
            yield kind, job, result
        running = still
