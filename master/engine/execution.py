"""The run: the FMI call order, the stepping loop, and what happens on failure.

Call order (every status checked; an error names unit, function, time, FMU log):

1. load every FMU (extract, dlopen) and build the exchange banks (:class:`System`);
2. ``fmi2Instantiate`` every unit;
3. ``fmi2SetupExperiment(tolerance, startTime=t0, stopTime=stop)`` (FMI 3.0: these go to
   ``fmi3EnterInitializationMode``); the tolerance is the unit's (:class:`UnitSpec`:
   the scenario's, else the FMU's DefaultExperiment tolerance, else none);
4. set parameters, then start values (scenario overrides, FMU units);
5. ``fmi2EnterInitializationMode`` / ``fmi3EnterInitializationMode``;
6. propagate outputs to inputs in dependency order (strongly connected components in
   topological order; a component with a loop is swept until its outputs stop changing,
   relative change below ``INIT_RTOL``, at most ``INIT_MAX_SWEEPS`` sweeps);
7. ``fmi2ExitInitializationMode`` unit by unit in the same dependency order, each
   unit's inputs set from the outputs of the units that exited before it and its outputs
   read right after its exit (FMUs may compute outputs only on exit, as our pythonfmu
   units do); the components with a loop are swept once more (step mode, t0); finally
   every connected input is set once more from the outputs at t0;
8. observers ``start`` (they record t0), the algorithm's ``initialize``;
9. for k = 0 .. n-1: ``algorithm.step(k, t0 + k h, h)`` then each observer's
   ``observe(k + 1, t0 + (k + 1) h)``; on the compiled core (:mod:`master.engine.core`,
   chosen by :func:`master.engine.core.choose`) the same calls in C a block of steps at a
   time, each observer called at the points it asks for (``next_observe``);
10. ``fmi2Terminate`` (units that have not failed), ``fmi2FreeInstance`` (all, except
    instances of an FMU that returned fmi2Fatal: FMI 2.0 forbids any further call); the
    fmi3 functions for FMI 3.0 units.

The FMI 2.0 names stand for both versions (phases in the report keep them); each error
names the version's own function. Steps 2-7 and 10 are :mod:`master.engine.lifecycle`.

Failures of several units in one phase (instantiate, setup, initialisation, terminate)
are gathered and raised once as :class:`master.engine.outcome.RunError`. The outcome is a
:class:`master.engine.outcome.RunResult` (status and failure record), finalised by one
method on the normal path and on the abort from the watcher thread. Observers always get
``finish`` (also on Ctrl-C and errors), so results computed so far are flushed.
"""
from __future__ import annotations

import copy
import math
import os
import signal
import sys
import threading
import time
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from master.engine import core
from master.engine.algorithms.base import AlgorithmError, Capability, UnitEnded
from master.engine.fmi import DO_STEP_FUNCTIONS, FmiCallError, FmiError
from master.engine.interrupts import AbortWatch
from master.engine.lifecycle import initialize, shutdown
from master.engine.outcome import (Failure, FailureKind, NonFiniteOutput, RunError, RunResult, RunStatus,
                                   failure_of, non_finite_failure, output_failure)
from master.engine.results import OutputWriteError, release_locks
from master.engine.run_control import RunControl
from master.engine.scenario import Scenario
from master.engine.snapshot import Snapshot
from master.engine.system import System

#: ``on_discard: retry``: a discarded step is split in halves at most this often, so the
#: smallest step taken is the scenario's step / 2**MAX_HALVINGS (1/1024 of it)
MAX_HALVINGS = 10


def rollback_units(scenario: Scenario) -> List[str]:
    """The units whose steps may be repeated from a saved state: every unit for
    ``on_discard: retry``, else those of the algorithm's declared state needs."""
    names = [u.name for u in scenario.units]
    if scenario.on_discard == "retry":
        return names
    chosen = set()
    for need in getattr(scenario.algorithm.cls, "NEEDS", ()):
        if need.capability is Capability.STATE:
            chosen.update(need.units_of(names, scenario.connections))
    return [n for n in names if n in chosen]


class _Run:
    """One run's moving parts, so that every exit path can close what was opened."""

    def __init__(self, scenario: Scenario, observers: Sequence, logging_on: bool):
        self.scenario, self.observers, self.logging_on = scenario, list(observers), logging_on
        self.result = RunResult(scenario, warnings=list(scenario.warnings))
        self.system: Optional[System] = None
        self.algorithm = None
        self.started: List = []
        self.loop0: Optional[float] = None
        self.control = RunControl(rollback_units(scenario))
        self.between_steps = False  # stopped by a request between two steps: the units hold t_k
        self.snapshot: Optional[Snapshot] = None
        self.halved_to: Optional[float] = None  # on_discard retry gave up at this step [s]
        self.core: Optional[core.CompiledLoop] = None  # the compiled loop, when it runs
        self.wall0 = time.perf_counter()

    def prepare(self) -> None:
        """Steps 1-8 of the call order."""
        sc, result = self.scenario, self.result
        self.system = System(sc, logging_on=self.logging_on, control=self.control)
        result.init_sweeps = initialize(self.system, sc)
        self.system.where[0] = -1
        self.algorithm = sc.algorithm.cls(self.system, sc.algorithm.options)
        self.algorithm.initialize(sc.start, sc.step)
        self.core, result.loop_reason, warn = core.choose(self.system, self.algorithm, sc)
        result.loop = core.COMPILED if self.core is not None else core.PYTHON
        if warn:
            result.warnings.append(result.loop_reason)
        for obs in self.observers:
            obs.start(self.system, sc)
            self.started.append(obs)
        result.init_time = time.perf_counter() - self.wall0

    def loop(self) -> None:
        """Step 9: the stepping loop, on the compiled core or in Python."""
        for u in self.system.units:  # the timers cover the stepping loop only
            u.step_ns = u.io_ns = 0
        self.loop0 = time.perf_counter()
        if self.core is not None:
            self.core.run(self)
        else:
            self.python_loop()
        self.result.stepping_time = time.perf_counter() - self.loop0

    def python_loop(self) -> None:
        """The stepping loop in Python (no allocation, no I/O but the observers'). After every
        step the exchanged Real outputs are screened: their dot product with zeros is NaN
        exactly when one of them is NaN or inf (one BLAS call, no temporary array)."""
        sc, result, stops = self.scenario, self.result, self.control.stop_signals
        t0, h, n = sc.start, sc.step, sc.n_steps
        observe = tuple(obs.observe for obs in self.observers)
        step = self.algorithm.step if sc.on_discard != "retry" else self._retrying_step()
        bank = self.system.out_real
        zeros, dot, isfinite = np.zeros_like(bank), np.dot, math.isfinite
        screen = not sc.allow_non_finite
        ending = self.control.terminate_requests
        where = self.system.where  # the steps completed, for a supervisor
        with np.errstate(invalid="ignore"):  # inf * 0 in the screen is the point, not a warning
            for k in range(n):
                if stops:
                    self.between_steps = True
                    raise KeyboardInterrupt
                step(k, t0 + k * h, h)
                t = t0 + (k + 1) * h
                if screen and not isfinite(dot(bank, zeros)):
                    raise NonFiniteOutput(self._non_finite(t))
                result.steps_taken = where[2] = k + 1
                where[0] = -1  # the observers' time is nobody's call
                for fn in observe:
                    fn(k + 1, t)
                if ending:
                    self.between_steps = True  # the units hold t_{k+1}: the recorder keeps it
                    raise UnitEnded

    def _retrying_step(self):
        """The algorithm's step, repeated in halves from the saved system state when a unit
        discards it without asking to terminate (``on_discard: retry``); the next step
        is tried at the full size again."""
        snap = self.snapshot = Snapshot(self.system)
        step = self.algorithm.step

        def retrying(k, t, h):
            snap.save()
            try:
                step(k, t, h)
            except FmiCallError as exc:
                if not self._may_retry(exc):
                    raise
                self._halves(k, t, h, exc, 1)
        return retrying

    def _may_retry(self, exc: FmiCallError) -> bool:
        return (exc.status == 2 and exc.function in DO_STEP_FUNCTIONS
                and self.system.unit(exc.unit).inst.asks_to_terminate() is False)

    def _halves(self, k: int, t: float, h: float, exc: FmiCallError, depth: int) -> None:
        """[t, t + h] again as two steps of h / 2 from the state saved at t (recursively)."""
        if depth > MAX_HALVINGS:
            self.halved_to = h  # the smallest step tried, for the message of :meth:`failed`
            raise exc
        self.snapshot.restore()
        self.result.discarded_steps.append({"time": t, "step": h, "unit": exc.unit})
        half = 0.5 * h
        for j in (0, 1):
            start = t + j * half
            if j:
                self.snapshot.save()  # at t + h/2, for a discard of the second half
            try:
                self.algorithm.step(k, start, half)
            except FmiCallError as inner:
                if not self._may_retry(inner):
                    raise
                self._halves(k, start, half, inner, depth + 1)

    def _non_finite(self, t: float) -> Failure:
        """The record of the non-finite exchanged outputs at t (the first one named)."""
        bad = []
        for u in self.system.units:
            for var, (kind, i) in u.outputs.items():
                if kind == "real" and not math.isfinite(self.system.out_real[i]):
                    bad.append((u.name, var, float(self.system.out_real[i])))
        return non_finite_failure(bad, t, "exchanged outputs", f"the last row recorded before t = {t:.9g} s "
                                  "(every recorded row is screened, the outputs read only for it too)")

    def ended(self, inside: Optional[float] = None) -> None:
        """A unit completed a step asking to end the run (FMI 3.0 terminateSimulation with
        the step done, or a Discard whose last successful time is the step's end): results
        up to and including the last communication point t; ``inside``: the unit ended at
        that time within the next communication step (an algorithm's sub-step), after t.
        Status 'terminated', or 'error' for a completed Discard without a terminate request."""
        t = self.scenario.time(self.result.steps_taken)
        unit = self.control.terminate_requests[0]
        inst = self.system.unit(unit).inst
        at = t if inside is None else inside
        where = ("results end there, that point included" if inside is None
                 else f"inside a communication step: results end at the last communication point, t = {t:.9g} s")
        if inst.completed_discard is None:
            self.result.end(RunStatus.UNIT_ENDED, Failure(
                FailureKind.TERMINATE_REQUEST,
                f"unit '{unit}' asked to terminate at t = {at:.9g} s (terminateSimulation after a completed step); "
                f"{where}", "stepping", unit, inst.DO_STEP, time=t, last_successful_time=at))
            return
        done = f"{inst.DO_STEP} returned Discard at t = {at:.9g} s with its step completed (lastSuccessfulTime at its end)"
        if inst.asks_to_terminate():
            self.result.end(RunStatus.UNIT_ENDED, Failure(
                FailureKind.TERMINATE_REQUEST, f"unit '{unit}' asked to terminate: {done}; {where}", "stepping",
                unit, inst.DO_STEP, status="Discard", time=t, last_successful_time=at))
        else:
            self.result.end(RunStatus.ERROR, Failure(
                FailureKind.FMI, f"unit '{unit}': {done} and did not ask to terminate; {where}", "stepping", unit,
                inst.DO_STEP, status="Discard", time=t, last_successful_time=at, log_messages=tuple(inst.log)))

    def failed(self, exc: Exception) -> None:
        """An FMI failure ends the run as an error; after fmi2Discard from fmi2DoStep (FMI
        2.0 sec. 4.2.3) the unit is asked whether it wants to terminate. If so the run ends
        cleanly (status 'terminated') at the last communication point every unit
        completed; otherwise it stays an error, with the unit's last successful time."""
        failure = failure_of(exc)
        if not (isinstance(exc, FmiCallError) and exc.status == 2 and exc.function in DO_STEP_FUNCTIONS):
            self.result.end(RunStatus.ERROR, failure)
            return
        inst = self.system.unit(exc.unit).inst
        ends, last = inst.asks_to_terminate(), inst.last_successful_time()
        if ends:
            how = ("fmi2Discard with fmi2Terminated" if exc.function == "fmi2DoStep"
                   else "fmi3DoStep with terminateSimulation")
            message = (f"unit '{exc.unit}' asked to terminate at t = {last:.9g} s ({how}); results end at the "
                       f"last communication point, t = {self.scenario.time(self.result.steps_taken):.9g} s")
            self.result.end(RunStatus.UNIT_ENDED, failure.but(kind=FailureKind.TERMINATE_REQUEST, message=message,
                                                              last_successful_time=last))
        else:
            why = "it did not ask to terminate" if ends is False else "it cannot say whether it asks to terminate"
            message = (f"{failure.message}; {why}" + (f" (last successful time {last:.9g} s)" if last is not None
                                                      else "") + self._repeats())
            self.result.end(RunStatus.ERROR, failure.but(message=message, last_successful_time=last))

    def _repeats(self) -> str:
        """How often a discarded step was repeated before the run gave up (on_discard)."""
        if self.halved_to is None:
            return "; the step was not repeated"
        return (f"; the step was repeated in halves {MAX_HALVINGS} times (on_discard: retry) down to "
                f"{self.halved_to:.9g} s = step / {2 ** MAX_HALVINGS} and still discarded")

    def finalise(self, result: RunResult) -> None:
        """The measured numbers of ``result``, on every exit path (the normal one and the
        abort from the watcher thread): time reached, stepping and wall time, the time
        inside each unit's doStep and exchange."""
        now = time.perf_counter()
        result.time_reached = self.scenario.time(result.steps_taken)
        if self.loop0 is not None and not result.stepping_time:
            result.stepping_time = now - self.loop0
        if self.system is not None:
            result.dostep_ns = {u.name: u.step_ns for u in self.system.units}
            result.io_ns = {u.name: u.io_ns for u in self.system.units}
        result.wall_time = now - self.wall0

    def close(self) -> None:
        """Step 10 and the observers' finish, on every exit path."""
        result, system = self.result, self.system
        self.finalise(result)
        if self.control.stop_requested and result.status is RunStatus.ERROR:  # the FMU saw the signal first
            result.end(RunStatus.INTERRUPTED,
                       result.failure.but(signal=signal.Signals(self.control.stop_signals[0]).name))
        if self.between_steps:
            for obs in self.started:  # between two steps: every unit holds t_k and can be read
                obs.stopped(result.steps_taken, result.time_reached)
        if self.algorithm is not None:
            try:
                result.algorithm_stats = self.algorithm.stats()
            finally:
                self.algorithm.finish()
        if self.snapshot is not None:
            self.snapshot.free()
        if self.core is not None:
            self.core.release()
        if system is not None:
            result.fmu_warnings = {u.name: u.inst.warnings for u in system.units if u.inst.warnings}
            errors = shutdown(system)
            result.terminate_called = [u.name for u in system.units if u.inst.terminated]
            if errors and result.status is RunStatus.OK:
                result.end(RunStatus.ERROR, Failure(FailureKind.SHUTDOWN, "; ".join(str(e) for e in errors),
                                                    "fmi2Terminate"))
            elif errors:  # the run's own error comes first; these are reported beside it
                result.warnings += [f"while shutting down: {e}" for e in errors]
        result.wall_time = time.perf_counter() - self.wall0
        for obs in self.started + [o for o in self.observers if o not in self.started]:
            obs.finish(result)

    def abandon(self, signum: int) -> str:
        """A second stop signal while a unit is inside an FMU call (called by the watcher
        thread of :mod:`master.engine.interrupts`): a copy of the result, status
        interrupted, handed to every observer's ``abort``; no FMI call is made (one unit is
        inside one). Returns the message."""
        result = copy.copy(self.result)  # the main thread may still write into its own
        name = signal.Signals(signum).name
        t = self.scenario.time(result.steps_taken)
        result.end(RunStatus.INTERRUPTED, Failure(
            FailureKind.ABORTED,
            f"aborted by a second {'Ctrl-C' if name == 'SIGINT' else name} inside an FMU call after t = {t:.9g} s; "
            f"results end at t = {t:.9g} s; the units were neither terminated nor freed (one was inside a call)",
            "stepping" if self.loop0 is not None else "initialisation", time=t, signal=name))
        self.finalise(result)
        for obs in self.started + [o for o in self.observers if o not in self.started]:
            try:
                obs.abort(result)
            except Exception as exc:  # noqa: BLE001 - the others still write theirs
                print(f"while aborting: {type(obs).__name__}: {exc}", file=sys.stderr)
        return result.failure.message

    def interrupted(self) -> None:
        """A stop signal between two steps (or a second one in Python code)."""
        stops = self.control.stop_signals
        name = signal.Signals(stops[0]).name if stops else "SIGINT"
        self.result.end(RunStatus.INTERRUPTED, Failure(
            FailureKind.INTERRUPTED, f"interrupted ({'Ctrl-C' if name == 'SIGINT' else name})",
            time=self.scenario.time(self.result.steps_taken), signal=name))

    def unwritable(self, exc: OutputWriteError) -> None:
        """A results file could not be written (disk full, file size limit): the run ends
        there, the file cut back to its last whole row."""
        t = self.scenario.time(self.result.steps_taken)
        kept = f"the run stopped at t = {t:.9g} s; the file holds every row written before, to its last whole row"
        self.result.end(RunStatus.ERROR, output_failure(exc, kept, t, "stepping" if self.loop0 is not None
                                                        else "start"))

    def stuck(self, exc: AlgorithmError) -> None:
        """The algorithm cannot advance the system."""
        sc = self.scenario
        self.result.end(RunStatus.ERROR, Failure(
            FailureKind.ALGORITHM, f"{type(exc).__name__}: {exc}", "stepping",
            time=sc.time(self.result.steps_taken), algorithm=sc.algorithm.name))


def run(scenario: Scenario, observers: Sequence = (), logging_on: bool = True) -> RunResult:
    """Run a checked scenario. Never raises for FMU failures or Ctrl-C: the returned
    :class:`RunResult` has its status (error, interrupted, terminated) and failure record;
    observers have been finished (results flushed)."""
    state = _Run(scenario, observers, logging_on)
    previous = _catch_signals(state.control)
    # the first signal reaches the compiled core at once; a second one inside a long call ends the run
    watch = AbortWatch(_ender(state), on_first=state.control.flag_stop)
    try:
        state.prepare()
        state.loop()
    except UnitEnded as exc:
        state.ended(exc.time)
    except KeyboardInterrupt:
        state.interrupted()
    except (RunError, FmiError) as exc:  # gathered failures, one FMI call, loading
        state.failed(exc)
    except NonFiniteOutput as exc:
        state.result.end(RunStatus.ERROR, exc.failure)
    except AlgorithmError as exc:
        state.stuck(exc)
    except OutputWriteError as exc:
        state.unwritable(exc)
    finally:
        with watch.closing():
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            state.close()
    return state.result


def _ender(state: _Run):
    """What the abort watch does on a second signal inside an FMU call: write out what the
    observers hold, remove the output locks, end the process with 128 + signal."""
    def end(signum: int) -> None:
        message = state.abandon(signum)
        release_locks()
        print(message, file=sys.stderr, flush=True)
        os._exit(128 + signum)
    return end


#: the signals that end a run with its results kept: Ctrl-C, and what a batch scheduler or
#: `timeout` sends
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _catch_signals(control: RunControl) -> Dict[int, Any]:
    """Handlers for STOP_SIGNALS (main thread only); returns the previous handlers.

    The first signal is the run control's stop request, checked between steps, so the step
    in progress ends and everything is flushed: a KeyboardInterrupt raised inside a pythonfmu unit's
    Python code would come back as an fmi2Fatal status. A second signal raises
    KeyboardInterrupt at once (what was recorded is still written out); inside a long
    C call, :mod:`master.engine.interrupts` ends the run instead.
    """
    if threading.current_thread() is not threading.main_thread():
        return {}

    def handler(signum, _frame):
        if control.stop_requested:
            raise KeyboardInterrupt
        control.request_stop(signum)
    return {signum: signal.signal(signum, handler) for signum in STOP_SIGNALS}
