"""The row of one run of a batch, the one schema of studies, sweeps and paper cases.

``run`` (the task's id), one entry per grid value, ``step``, ``algorithm`` (the label),
``status`` (ok / diverged / failed; a sweep adds unstable), ``reason``, one entry per
metric (SI, NaN until known), ``wall_time`` [s], ``time_reached`` [s], ``rtf`` (simulated
over stepping time), ``iterations`` and ``evaluations`` (per step, the algorithm's means),
``folder`` (the kept results, or empty). Each table writes the columns it shows.

:func:`row_from_result` is the one place a run's result is read into a row.
"""
from __future__ import annotations

import math

from master.engine.batch.runner import flat

STATUSES = ("ok", "diverged", "failed")


def new_row(task, status: str = "failed", reason: str = "") -> dict:
    """The row of a task; numbers not (yet) known are NaN."""
    row = {"run": task.id, **dict(task.values), "step": task.step, "algorithm": task.algorithm,
           "status": status, "reason": reason}
    row.update({m: math.nan for m in task.metrics})
    row.update(wall_time=math.nan, time_reached=math.nan, rtf=math.nan, iterations=math.nan,
               evaluations=math.nan, folder=task.folder)
    return row


def row_from_result(row: dict, result, sc) -> str:
    """The run's numbers and reason into the row; returns its outcome: 'ok', 'non_finite'
    (the engine stopped at a non-finite exchanged output) or 'failed'."""
    row["wall_time"], row["time_reached"] = result.wall_time, result.time_reached
    stepping = result.stepping_time or result.wall_time
    row["rtf"] = (result.time_reached - sc.start) / stepping if stepping > 0 else math.nan
    row["iterations"] = result.algorithm_stats.get("iterations_per_step_mean", math.nan)
    row["evaluations"] = result.algorithm_stats.get("evaluations_per_step_mean", math.nan)
    if result.status == "ok":
        return "ok"
    row["reason"] = flat(result.message)
    return "non_finite" if result.non_finite else "failed"
