"""One task of a batch (a study's point, a sweep's (algorithm, step) pair, a paper case)
and the one worker function that runs it on a Dask worker, :func:`run_task`.

A :class:`Task` is a :class:`~master.engine.request.RunRequest` and what the batch wants
back: the row's labels (run id, grid values, step, algorithm), the metrics to compute
with the profile, whether the output folder is kept (else the run records into a
temporary folder, removed afterwards), a wall-time limit, what report.json adds, the
figures drawn. A task may instead carry a ``job`` (the profile's reference solution):
the worker then loads the request's scenario and returns ``job(scenario, folder)``.

:func:`run_task` never raises: a scenario that fails to load, an FMU or algorithm error,
a timeout are ``failed`` rows. With a profile, a non-finite exchanged output (the engine
stops the run there) or the profile's divergence rule make a ``diverged`` row, whose
metrics cover the rows recorded up to that point; without one, a run that did not end
ok is ``failed``. The run steps in a supervised child process
(:mod:`master.engine.supervision`): an FMU that kills it (a segmentation fault, abort())
makes a ``failed`` row whose reason names the signal and the unit, with the rows recorded
up to that point kept; the worker itself lives on. Not for a scenario with a pythonfmu
unit (:func:`~master.engine.supervision.forks_cheaply`): its instantiation costs seconds
per stepping process that a worker pays once; such a task runs in the worker. The row schema: :mod:`.rows`.
"""
from __future__ import annotations

import math
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple

from master.engine import execution, loading, observers, supervision
from master.engine.batch.rows import new_row, row_from_result
from master.engine.batch.runner import TaskRunner, flat, materialize, one_line
from master.engine.request import RunRequest
from master.engine.results import RESULTS, read_results


class RunTimeout(Exception):
    """The run exceeded the batch's wall-time limit per run."""


class Deadline(observers.Observer):
    """Stops a run (between two steps) once ``seconds`` of wall time have passed. It asks
    to be called about every :data:`CHECK_SECONDS` at the step rate measured so far, so
    that the compiled core takes long blocks of steps between two looks at the clock."""

    #: about how often the deadline looks at the clock [s]
    CHECK_SECONDS = 0.05

    def __init__(self, seconds: float):
        self.seconds = seconds
        self.t0 = time.perf_counter()
        self._stride = 1

    def observe(self, k, t):
        elapsed = time.perf_counter() - self.t0
        if elapsed > self.seconds:
            raise RunTimeout(f"timed out after {self.seconds:g} s of wall time (t = {t:g} s)")
        if elapsed > 0:
            self._stride = max(1, int(k / elapsed * self.CHECK_SECONDS))

    def next_observe(self, k):
        return k + self._stride


@dataclass(frozen=True)
class Task:
    """One run of a batch (see the module doc). ``request.output`` is the run's folder
    when ``keep``; shipped: unit -> (file name, bytes) of FMUs sent with the task."""

    id: str
    request: RunRequest
    algorithm: str = ""
    values: Tuple[Tuple[str, Any], ...] = ()
    metrics: Tuple[str, ...] = ()
    profile: Any = None
    keep: bool = True
    timeout: Optional[float] = None
    report: Optional[Mapping[str, Any]] = None
    figures: Optional[Mapping[str, Any]] = None
    shipped: Optional[Dict[str, Tuple[str, bytes]]] = field(default=None, repr=False)
    job: Optional[Callable[[Any, Path], dict]] = None

    @property
    def step(self) -> Optional[float]:
        return self.request.step

    @property
    def folder(self) -> str:
        return str(self.request.output) if self.keep and self.request.output is not None else ""


def compute_metrics(profile, names: Sequence[str], table) -> dict:
    out = {}
    for name in names:
        try:
            out[name] = float(profile.metric(name).fn(table))
        except Exception:  # noqa: BLE001 - e.g. no rows; the metric is unknown, not the run
            out[name] = math.nan
    return out


def _observers(task: Task, folder: Path) -> list:
    recorder = observers.CsvRecorder(folder)
    obs: list = [recorder]
    plotter = None
    if task.figures is not None:
        plotter = observers.Plotter(recorder, task.figures)
        obs.append(plotter)
    if task.keep and task.report is not None:
        obs.append(observers.JsonReport(folder, recorder, plotter=plotter, extra=dict(task.report)))
    if task.timeout:
        obs.append(Deadline(task.timeout))
    return obs


def _judge(row: dict, task: Task, outcome: str, folder: Path) -> None:
    """The row's status from the run's outcome ('ok', 'non_finite', 'failed') and the profile."""
    if task.profile is None or outcome == "failed":
        row["status"] = "ok" if outcome == "ok" else "failed"
        return
    table = read_results(folder / RESULTS)
    row.update(compute_metrics(task.profile, task.metrics, table))  # diverged: up to the last finite row
    why = row["reason"] if outcome == "non_finite" else task.profile.diverged(table)
    row["status"], row["reason"] = ("diverged", why) if why else ("ok", "")


#: how the stepping process of a task is supervised (no call timeout: the task's own
#: wall-time limit applies)
SUPERVISION = supervision.SupervisionOptions()


def _stepped(task: Task, sc, folder: Path, row: dict, t0: float) -> dict:
    """The run of a task and its row, in the stepping process."""
    try:
        result = execution.run(sc, _observers(task, folder))
        _judge(row, task, row_from_result(row, result, sc), folder)
    except RunTimeout as exc:
        row["reason"], row["wall_time"] = str(exc), time.perf_counter() - t0
    except Exception as exc:  # noqa: BLE001 - a failing run must not stop the batch
        row["reason"] = one_line(exc)
    return row


def run_task(task: Task) -> dict:
    """Worker: run one task; returns its row (see the module doc)."""
    row = new_row(task)
    folder = Path(task.request.output) if task.keep else Path(tempfile.mkdtemp(prefix="batch_run_"))
    t0 = time.perf_counter()
    try:
        fmus = materialize(task.shipped) if task.shipped else task.request.fmus
        sc = loading.load(task.request.but(output=folder, fmus=fmus))
        if task.job is not None:
            return {**row, "status": "ok", "info": task.job(sc, folder), "wall_time": time.perf_counter() - t0}
        if not (supervision.AVAILABLE and supervision.forks_cheaply(sc)):
            return _stepped(task, sc, folder, row, t0)
        end = supervision.supervise_call(lambda: _stepped(task, sc, folder, row, t0), sc, SUPERVISION)
        if end.result is not None:  # the stepping process died: its row from what it left
            _judge(row, task, row_from_result(row, end.result, sc), folder)
        elif end.value is not None:
            row = end.value
        else:
            row["reason"] = f"the stepping process ended with exit code {end.exit_code} and no row"
    except Exception as exc:  # noqa: BLE001 - a failing run must not stop the batch
        row["reason"] = one_line(exc)
        if math.isnan(row["wall_time"]):
            row["wall_time"] = time.perf_counter() - t0
    finally:
        if not task.keep:
            shutil.rmtree(folder, ignore_errors=True)
    return row


def submit(runner: TaskRunner, tasks: List[Task], label: str = "runs",
           progress: bool = True) -> Iterator[Tuple[Task, dict]]:
    """Every task through the runner with :func:`run_task`; yields (task, row) as they
    finish (a task lost with its workers gets a failed row with the reason)."""
    for task, row in runner.map(run_task, tasks, label=label, progress=progress, key=lambda t: f"{label}-{t.id}"):
        if "run" not in row:  # the task itself was lost (KilledWorker)
            row = {**new_row(task), "reason": flat(row.get("reason", "task lost"))}
        yield task, row
