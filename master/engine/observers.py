"""Observers: everything a run writes or shows goes through them (the loop does no I/O).

Contract: ``start(system, scenario)`` once after initialisation (values at t0 are
available), ``observe(k, t)`` after a communication step (k steps done, t = t0 + k h):
after every one on the Python loop; on the compiled core (:mod:`master.engine.core`) at
the points the observer asks for, ``next_observe(k)`` being the next one after k (default
k + 1, every step; :data:`NEVER`: none before the run ends); ``finish(result)`` always,
also after an error or Ctrl-C (possibly without ``start`` when the run failed before
stepping); ``abort(result)`` instead of ``finish``
when a second Ctrl-C abandons the run while a unit is inside a call
(:mod:`master.engine.interrupts`).

* :class:`CsvRecorder`: ``results.csv`` with ``time`` then one ``unit.variable`` column per
  recorded variable, as the FMU gives it (its declared unit: SI for ours; a connected
  input as its source output at the same time, converted by the connection), at t0, every
  ``interval`` steps and at the stop time; ``results_units.csv`` beside it gives column,
  unit, causality, description and the factor and offset to SI (:mod:`.results`). Rows are kept in a preallocated
  block and written when the block is full or ``flush_seconds`` have passed, through a
  line-buffered file, so a crash or Ctrl-C keeps everything but the last moments.
* :class:`Plotter`: the scenario's figures as PNG files, drawn from results.csv when the
  run ends (the figures are the caller's, see :mod:`master.engine.plotting`).
* :class:`JsonReport`: ``report.json`` (schema in docs/master.md); it comes last, so it
  lists what the recorder and the plotter wrote.
* :class:`Progress`: tqdm bar on a terminal, plain ``progress`` lines otherwise (CI logs).
"""
from __future__ import annotations

import json
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path
from importlib import metadata
from typing import List, Mapping, Optional

import numpy as np
from tqdm import tqdm

from master.engine import plotting
from master.engine.held_rows import drop_held_block, held_block
from master.engine.outcome import NonFiniteOutput, RunStatus, non_finite_failure, output_failure
from master.engine.results import REPORT, RESULTS, UNITS, OutputWriteError, ResultsFile, unit_row, write_units

#: the FMU types recorded as Real columns (every other recorded type is an integer column)
REAL_TYPES = ("Real", "Float64", "Float32")
#: ``next_observe`` of an observer that needs no ``observe`` call
NEVER = sys.maxsize


class Observer:
    def start(self, system, scenario) -> None:
        pass

    def observe(self, k: int, t: float) -> None:
        pass

    def next_observe(self, k: int) -> int:
        """The next communication point after k at which :meth:`observe` must be called
        (the compiled core steps up to it in one go); every one by default."""
        return k + 1

    def stopped(self, k: int, t: float) -> None:
        """The run stops early at communication point k (interrupted between steps): the
        units still hold their values of t_k and can be read."""

    def finish(self, result) -> None:
        pass

    def abort(self, result) -> None:
        """The run is abandoned while a unit is inside a call (a second Ctrl-C, see
        :mod:`master.engine.interrupts`): write what is held, at once, from another thread;
        the process ends right after. Default: :meth:`finish`."""
        self.finish(result)


class CsvRecorder(Observer):
    """Recorded variables to CSV (see module doc). ``rows_written`` counts data rows."""

    def __init__(self, folder: Path, block_rows: int = 2000, flush_seconds: float = 2.0):
        self.folder = Path(folder)
        self.block_rows = block_rows
        self.flush_seconds = flush_seconds
        self.rows_written = 0
        self.last_time = float("nan")   # time of the last row written [s]
        self.path = self.folder / RESULTS
        self._file = None
        self._non_finite_rows = 0
        self.salvaged: Optional[str] = None   # what was kept of an earlier run's unfinished results
        self.write_error: Optional[str] = None   # why results.csv could not be written on

    # -- preparation: where every column comes from ---------------------------------------
    def start(self, system, scenario):
        self.folder.mkdir(parents=True, exist_ok=True)
        self.interval = scenario.recording.interval
        self._last = scenario.n_steps
        columns = scenario.recording.variables
        self.columns = [f"{u}.{v}" for u, v in columns]
        self._sources(system, columns)
        self._block = held_block(self.folder, self.block_rows, len(columns) + 1)
        self._iblock = np.zeros((self.block_rows, len(self._icols)), dtype=np.int64)
        self._int_cols = np.array(list(self._icols), dtype=np.intp)
        self._int_src = np.array([j for j, _ in self._icols.values()], dtype=np.intp)
        self._rows = 0
        self._last_flush = time.monotonic()
        self._file = ResultsFile(self.folder, self.columns, self._icols)
        self.salvaged = self._file.salvaged
        infos = [system.unit(uname).info for uname, _ in columns]
        try:
            write_units(self.folder, [unit_row(col, info.variables[var], info.unit_definitions)
                                      for col, info, (_, var) in zip(self.columns, infos, columns)])
        except OSError as exc:
            self._file.close()
            self._file = None
            raise OutputWriteError(self.folder / UNITS, exc) from None
        self._screen_setup(system, scenario, columns)
        self._record(scenario.start)
        self._recorded_k = 0

    def _sources(self, system, columns) -> None:
        """Where every column comes from: an exchanged output from its bank; a connected
        input from the bank entry of its source output, converted as the connection converts
        it (so an input column always equals its source's output at the same time, whatever
        the algorithm set into the unit within the step); anything else by an extra fmi2Get
        call per unit and type. Integer, Enumeration and Boolean columns go to the int64
        block (``_icols``: row column -> (int block column, unsigned)), written exactly."""
        feeding = {(s.connection.dst_unit, s.connection.dst_var): s for s in system.connections}
        bank_src, conv_src, extra = [], [], {}
        for col, (uname, var) in enumerate(columns):
            u = system.unit(uname)
            slot = feeding.get((uname, var))
            if var in u.outputs:
                kind, i = u.outputs[var]
                bank_src.append((col, kind, i))
            elif slot is not None and (slot.scale != 1.0 or slot.offset != 0.0):
                conv_src.append((col, slot))
            elif slot is not None:
                bank_src.append((col, slot.kind, slot.src))
            else:
                v = u.info.variables[var]
                extra.setdefault((uname, v.fmi_type), []).append((col, v))
        integer = sorted({c + 1 for c, k, _ in bank_src if k != "real"}
                         | {c + 1 for (_, ftype), items in extra.items() if ftype not in REAL_TYPES for c, _ in items})
        self._icols = {c: (j, False) for j, c in enumerate(integer)}
        for (_, ftype), items in extra.items():
            for c, _ in items:
                if ftype == "UInt64":
                    self._icols[c + 1] = (self._icols[c + 1][0], True)
        self._bank = []
        for kind in ("real", "int", "bool"):
            items = [(c, i) for c, k, i in bank_src if k == kind]
            if items:
                cols = [c + 1 for c, _ in items]
                self._bank.append((system.out_bank[kind], np.array([i for _, i in items], dtype=np.intp),
                                   np.array([self._icols[c][0] if kind != "real" else c for c in cols],
                                            dtype=np.intp), kind != "real"))
        self._converted = None
        if conv_src:
            self._converted = (system.out_real, np.array([s.src for _, s in conv_src], dtype=np.intp),
                               np.array([c + 1 for c, _ in conv_src], dtype=np.intp),
                               np.array([s.scale for _, s in conv_src]), np.array([s.offset for _, s in conv_src]))
        self._extra = []
        for (uname, ftype), items in extra.items():
            real = ftype in REAL_TYPES
            buf = np.zeros(len(items), dtype=np.float64 if real else np.uint64 if ftype == "UInt64" else np.int64)
            tr = system.unit(uname).inst.transfer(ftype, [v.vr for _, v in items], buf, False,
                                                  [v.name for _, v in items])
            tr.bind()
            cols = [c + 1 for c, _ in items]
            self._extra.append((tr.get, buf if real else buf.view(np.int64),
                                np.array(cols if real else [self._icols[c][0] for c in cols], dtype=np.intp), not real))

    def _screen_setup(self, system, scenario, columns) -> None:
        """The Real outputs and locals read by the extra calls (the exchanged ones are
        screened by the stepping loop): a NaN or inf among them stops the run at the row,
        which is not kept, unless the scenario allows non-finite values; then they are
        counted and reported."""
        extra_cols = {int(c) for _, _, cols, integer in self._extra if not integer for c in cols}
        picked = [(col + 1, uname, var) for col, (uname, var) in enumerate(columns)
                  if col + 1 in extra_cols and system.unit(uname).info.variables[var].type == "Real"
                  and system.unit(uname).info.variables[var].causality in ("output", "local")]
        self._screened = np.array([c for c, _, _ in picked], dtype=np.intp)
        self._screened_names = [(u, v) for _, u, v in picked]
        self._screen = not scenario.allow_non_finite
        self._non_finite_rows = 0
        self._first_non_finite = None

    def _check_row(self, row, t: float) -> bool:
        """True when the row may be kept (module doc of :meth:`_screen_setup`)."""
        values = row[self._screened]
        if np.isfinite(values).all():
            return True
        bad = [(u, v, float(x)) for (u, v), x in zip(self._screened_names, values) if not np.isfinite(x)]
        if not self._screen:
            self._non_finite_rows += 1
            self._first_non_finite = self._first_non_finite or (t, bad)
            return True
        kept = (f"the last recorded row, t = {self.last_time_held():.9g} s" if self.rows_held() else "nothing")
        raise NonFiniteOutput(non_finite_failure(bad, t, "recorded outputs", kept))

    def rows_held(self) -> int:
        return self.rows_written + self._rows

    def last_time_held(self) -> float:
        return float(self._block[self._rows - 1, 0]) if self._rows else self.last_time

    def _record(self, t: float, screen: bool = True):
        row, irow = self._block[self._rows], self._iblock[self._rows]
        for bank, idx, cols, integer in self._bank:
            (irow if integer else row)[cols] = bank[idx]
        if self._converted is not None:
            bank, idx, cols, scale, offset = self._converted
            row[cols] = bank[idx] * scale + offset
        for get, buf, cols, integer in self._extra:
            get(t)
            (irow if integer else row)[cols] = buf
        if self._int_cols.size:  # as numbers in the block too: what a supervisor salvages (held_block)
            row[self._int_cols] = irow[self._int_src]
        if screen and len(self._screened):
            self._check_row(row, t)
        row[0] = t  # last: a row a supervisor finds (see held_block) is whole
        self._rows += 1
        if self._rows == self.block_rows or time.monotonic() - self._last_flush > self.flush_seconds:
            self.flush()

    def observe(self, k, t):
        if k % self.interval == 0 or k == self._last:  # the stop time is always recorded
            self._record(t)
            self._recorded_k = k
        elif self._rows and not k & 255 and time.monotonic() - self._last_flush > self.flush_seconds:
            self.flush()  # a long recording interval must not hold recorded rows for long

    def next_observe(self, k):
        """The next recorded point, the stop time, or the next 256th step (where rows held
        for long are flushed)."""
        return min((k // self.interval + 1) * self.interval, max(self._last, k + 1), (k | 255) + 1)

    def stopped(self, k, t):
        if self._file is not None and k != self._recorded_k:
            try:
                self._record(t)  # the last point reached is always recorded (when finite)
            except (NonFiniteOutput, OutputWriteError):  # the run's own outcome is reported
                pass
            self._recorded_k = k

    def flush(self):
        if self._file is None:
            return
        rows, self._rows = self._rows, 0
        self._last_flush = time.monotonic()
        try:
            self._file.append(self._block[:rows], self._iblock[:rows])
        except OutputWriteError as exc:  # the file is cut to its last whole row and closed
            self._file = None
            self.write_error = str(exc)
            if exc.lines:
                self.last_time = float(self._block[exc.lines - 1, 0])
            self.rows_written += exc.lines
            raise
        if rows:
            self.last_time = float(self._block[rows - 1, 0])
        self.rows_written += rows

    def finish(self, result):
        if self._file is not None:
            try:
                self.flush()
            except OutputWriteError as exc:
                self.failed_writing(result, exc)
            if self._file is not None:
                self._file.close()
                self._file = None
            drop_held_block(self.folder)
        if self.salvaged:
            result.warnings.append(self.salvaged)
        if self._non_finite_rows:
            t, bad = self._first_non_finite
            names = ", ".join(f"{u}.{v}" for u, v, _ in bad)
            result.warnings.append(f"{RESULTS}: {self._non_finite_rows} rows hold NaN or inf in recorded outputs "
                                   f"(allow_non_finite: true), the first at t = {t:.9g} s in {names}")


    def failed_writing(self, result, exc: OutputWriteError) -> None:
        """The last rows could not be written when the run ended: an ok run becomes an
        error (its results are short); another outcome keeps its status, with a warning."""
        kept = f"{RESULTS} holds the {self.rows_written} rows written before, to its last whole row"
        if result.status is RunStatus.OK:
            result.end(RunStatus.ERROR, output_failure(exc, kept, result.time_reached))
        else:
            result.warnings.append(f"{exc}; {kept}")


class Plotter(Observer):
    """Draws the scenario's ``plots`` from the recorder's results.csv at the end of the run
    (also after an error or Ctrl-C, from the rows recorded). A plotting problem never hides
    the run's results: it is kept in ``error`` and reported as a warning."""

    def __init__(self, recorder: CsvRecorder, figures: Mapping[str, plotting.Figure], names=None,
                 title: Optional[str] = None):
        self.recorder = recorder
        self.figures = figures
        self.names = names
        self.title = title
        self.made: List[Path] = []
        self.error: Optional[str] = None

    def next_observe(self, k):
        return NEVER

    def finish(self, result):
        sc = result.scenario
        names = self.names if self.names is not None else sc.plots
        if not names or self.recorder.rows_written < 2:
            return
        try:
            self.made = plotting.draw(self.recorder.path, names, self.figures, sc.output,
                                      self.title if self.title is not None else sc.name)
        except Exception as exc:  # noqa: BLE001 - reported, never raised over the results
            self.error = f"plotting failed: {exc}"

    def abort(self, result):
        """No figures when the run is abandoned: drawing takes seconds, and the rows are
        in results.csv to draw from."""


#: installed packages whose versions every report names (when installed)
REPORTED_PACKAGES = ("fmpy", "pythonfmu", "endo-am-cosim")


def versions() -> dict:
    out = {"python": platform.python_version(), "numpy": np.__version__, "platform": platform.platform()}
    for name in REPORTED_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


#: bytes reserved for report.json when a run starts (the Endo AM case's report is about
#: 4.3 kB; eight times that leaves room for long FMU logs and many units)
REPORT_RESERVE = 32768


class JsonReport(Observer):
    """Writes report.json at the end of every run (ok, error or interrupted)."""

    def __init__(self, folder: Path, recorder: Optional[CsvRecorder] = None, extra: Optional[dict] = None,
                 plotter: Optional[Plotter] = None):
        self.folder = Path(folder)
        self.recorder = recorder
        self.plotter = plotter
        self.extra = extra or {}
        self.path = self.folder / REPORT
        self.data: dict = {}
        self.error: Optional[str] = None  # why report.json could not be written

    def next_observe(self, k):
        return NEVER

    def finish(self, result):
        sc = result.scenario
        dostep = {name: ns / 1e9 for name, ns in result.dostep_ns.items()}
        exchange = {name: ns / 1e9 for name, ns in result.io_ns.items()}
        stepping = result.stepping_time
        self.data = {
            "scenario": {"file": str(sc.source), "name": sc.name, "description": sc.description},
            "status": result.status,
            "error": result.failure.to_report() if result.failure is not None else None,
            "versions": versions(),
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "algorithm": {"name": sc.algorithm.name, "options": dict(sc.algorithm.options),
                          "stats": result.algorithm_stats},
            "start": sc.start, "stop": sc.stop, "step": sc.step,
            "steps_planned": sc.n_steps, "steps_taken": result.steps_taken,
            "time_reached": result.time_reached,
            "wall_time": result.wall_time, "init_time": result.init_time,
            "stepping_time": stepping,
            "realtime_factor": result.realtime_factor,
            "dostep_time": dostep,
            "exchange_time": exchange,
            "master_time": max(stepping - sum(dostep.values()), 0.0),
            "master_own_time": max(stepping - sum(dostep.values()) - sum(exchange.values()), 0.0),
            "init_sweeps": result.init_sweeps,
            "fmu_warnings": result.fmu_warnings,
            "terminated_units": result.terminate_called,
            "discarded_steps": result.discarded_steps,
            "loop": {"ran": result.loop, "why": result.loop_reason or "the run ended before its stepping loop"},
            "warnings": result.warnings + ([self.plotter.error] if self.plotter and self.plotter.error else []),
            "units": {u.name: _unit_entry(u, sc.infos.get(u.name)) for u in sc.units},
            "connections": [str(c) + (f" (x {c.scale:g} + {c.offset:g})" if c.converts else "")
                            for c in sc.connections],
            "results": {"file": RESULTS, "units_file": UNITS,
                        "rows": self.recorder.rows_written if self.recorder else 0,
                        "interval_steps": sc.recording.interval},
            **({"plots": [p.name for p in self.plotter.made]} if self.plotter and self.plotter.made else {}),
            **self.extra,
        }
        self.folder.mkdir(parents=True, exist_ok=True)
        text = json.dumps(self.data, indent=2, default=str) + "\n"
        tmp = self.path.with_suffix(".json.tmp")
        try:
            tmp.write_text(text)
            tmp.replace(self.path)
        except OSError as exc:  # disk full: into the space reserved at the start, else none
            tmp.unlink(missing_ok=True)
            short = json.dumps({k: self.data[k] for k in ("scenario", "status", "error", "steps_taken",
                                                          "time_reached", "results")}, default=str) + "\n"
            if not (self._in_place(text.encode()) or self._in_place(short.encode())):
                self.path.unlink(missing_ok=True)  # no provisional report left saying "running"
                self.error = f"cannot write {self.path}: {exc.strerror or exc}"

    def start(self, system, scenario):
        """A provisional report.json (status ``running``) padded to :data:`REPORT_RESERVE`
        bytes: the space the final report needs is taken before the results fill the
        disk (best effort: a file size limit below it leaves the report to the end)."""
        head = json.dumps({"scenario": {"file": str(scenario.source), "name": scenario.name}, "status": "running"})
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            self.path.write_text(head + " " * max(REPORT_RESERVE - len(head) - 1, 0) + "\n")
        except OSError:
            pass

    def _in_place(self, data: bytes) -> bool:
        """The report written over the reserved file (no new space needed); False when it
        is not there or too small."""
        try:
            if self.path.stat().st_size < len(data):
                return False
            with open(self.path, "r+b") as f:
                f.write(data)
                f.truncate(len(data))
            return True
        except OSError:
            return False


def _unit_entry(u, info) -> dict:
    """report.json's entry of one unit; a model-exchange unit's with its integrator options
    (atol null: the relative tolerance times each state's nominal)."""
    entry = {"fmu": str(u.fmu), "parameters": dict(u.parameters), "start": dict(u.start),
             "tolerance": u.tolerance, "tolerance_from": u.tolerance_from}
    if getattr(info, "interface", None) == "model-exchange":
        entry.update(interface="model-exchange", atol=u.atol, solver=u.solver or "cvode")
    return entry


class Progress(Observer):
    """tqdm on a TTY; otherwise a plain line about every ``every_seconds``."""

    def __init__(self, stream=None, tty: Optional[bool] = None, every_seconds: float = 5.0):
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.every_seconds = every_seconds
        self._bar = None

    def start(self, system, scenario):
        self.n = scenario.n_steps
        self.stride = max(1, self.n // 200)
        self.t_wall = time.monotonic()
        self._next = self.t_wall + self.every_seconds
        self._done = 0
        self.stop = scenario.stop
        if self.tty:
            self._bar = tqdm(total=self.n, file=self.stream, unit="step", desc=scenario.name,
                             dynamic_ncols=True, leave=True)

    def next_observe(self, k):
        return min((k // self.stride + 1) * self.stride, max(self.n, k + 1))

    def observe(self, k, t):
        if k % self.stride and k != self.n:
            return
        if self._bar is not None:
            self._bar.update(k - self._done)
            self._done = k
        else:
            now = time.monotonic()
            if now >= self._next or k == self.n:
                self._next = now + self.every_seconds
                print(f"progress {100.0 * k / self.n:5.1f} %  t = {t:.6g} / {self.stop:.6g} s  "
                      f"wall {now - self.t_wall:.1f} s", file=self.stream, flush=True)

    def finish(self, result):
        if self._bar is not None:
            self._bar.close()
            self._bar = None
