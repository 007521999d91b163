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
   units do); finally every connected input is set once more from the outputs at t0;
8. observers ``start`` (they record t0), the algorithm's ``initialize``;
9. for k = 0 .. n-1: ``algorithm.step(k, t0 + k h, h)`` then each observer's
   ``observe(k + 1, t0 + (k + 1) h)``;
10. ``fmi2Terminate`` (units that have not failed), ``fmi2FreeInstance`` (all, except
    instances of an FMU that returned fmi2Fatal: FMI 2.0 forbids any further call); the
    fmi3 functions for FMI 3.0 units.

The FMI 2.0 names stand for both versions (phases in the report keep them); each error
names the version's own function.

Failures of several units in one phase (instantiate, setup, initialisation, terminate)
are gathered and raised once as :class:`RunError`. Observers always get ``finish``
(also on Ctrl-C and errors), so results computed so far are flushed.
"""
from __future__ import annotations

import math
import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from master.engine.algorithms.base import AlgorithmError, Capability, UnitEnded
from master.engine.fmi import DO_STEP_FUNCTIONS, FmiCallError, FmiError
from master.engine.interrupts import AbortWatch
from master.engine.run_control import RunControl
from master.engine.scenario import Scenario, dependency_order
from master.engine.snapshot import Snapshot
from master.engine.system import System

INIT_RTOL = 1e-12
INIT_MAX_SWEEPS = 100
#: ``on_discard: retry``: a discarded step is split in halves at most this often, so the
#: smallest step taken is the scenario's step / 2**MAX_HALVINGS (1/1024 of it)
MAX_HALVINGS = 10


class NonFiniteOutput(Exception):
    """An exchanged output became NaN or inf; ``record`` is the report's error entry."""

    def __init__(self, record: dict):
        self.record = record
        super().__init__(record["message"])


class RunError(Exception):
    """One or more FMI failures; ``errors`` holds the :class:`FmiCallError` (or FmiError)."""

    def __init__(self, phase: str, errors: Sequence[Exception]):
        self.phase = phase
        self.errors = list(errors)
        super().__init__(f"{phase} failed: " + "; ".join(str(e) for e in self.errors))


@dataclass
class RunResult:
    """What a run did. status: ok | error | interrupted."""

    scenario: Scenario
    status: str = "ok"
    steps_taken: int = 0
    time_reached: float = 0.0
    wall_time: float = 0.0
    init_time: float = 0.0
    stepping_time: float = 0.0   # wall time of the stepping loop alone [s]
    dostep_ns: Dict[str, int] = field(default_factory=dict)
    io_ns: Dict[str, int] = field(default_factory=dict)   # inside fmi2Get/Set of the exchange
    error: Optional[dict] = None
    warnings: List[str] = field(default_factory=list)
    algorithm_stats: Dict[str, Any] = field(default_factory=dict)
    fmu_warnings: Dict[str, int] = field(default_factory=dict)
    init_sweeps: Dict[str, int] = field(default_factory=dict)
    terminated: List[str] = field(default_factory=list)   # units that got fmi2Terminate
    discarded_steps: List[dict] = field(default_factory=list)   # steps repeated in halves

    @property
    def realtime_factor(self) -> Optional[float]:
        """Simulated time over the wall time of the stepping loop (None before any step)."""
        if self.stepping_time <= 0:
            return None
        return (self.time_reached - self.scenario.start) / self.stepping_time


def _fatal_fmus(units) -> set:
    """FMU files one of whose instances returned fmi2Fatal. FMI 2.0 (2.1.3): then "it is
    not possible to call any other function for any of the FMU instances"."""
    return {u.info.path for u in units if u.inst.fatal}


def _each(units, phase: str, fn):
    """fn(u) for every unit; FmiErrors of all units gathered into one RunError."""
    errors = []
    for u in units:
        if u.info.path in _fatal_fmus(units):
            continue
        try:
            fn(u)
        except FmiError as exc:
            errors.append(exc)
    if errors:
        raise RunError(phase, errors)


#: the FMI function of each initialisation phase, by FMI major version (FMI 3.0 has no
#: set-up call: start, stop and tolerance go to fmi3EnterInitializationMode)
PHASES = {
    "instantiate": {2: "fmi2Instantiate", 3: "fmi3InstantiateCoSimulation"},
    "setup": {2: "fmi2SetupExperiment", 3: "experiment set-up"},
    "enter": {2: "fmi2EnterInitializationMode", 3: "fmi3EnterInitializationMode"},
    "exit": {2: "fmi2ExitInitializationMode", 3: "fmi3ExitInitializationMode"},
}


def phase(units, name: str) -> str:
    """The label of an initialisation phase: its FMI function for the versions present
    (``fmi2ExitInitializationMode / fmi3ExitInitializationMode`` in a mixed system)."""
    return " / ".join(PHASES[name][m] for m in sorted({u.info.fmi_major for u in units}))


def initialize(system: System, scenario: Scenario) -> Dict[str, int]:
    """Steps 2-7 of the call order; returns the number of sweeps per loop component."""
    units = system.units
    _each(units, phase(units, "instantiate"), lambda u: u.inst.instantiate())
    system.bind()
    _each(units, phase(units, "setup"),
          lambda u: u.inst.setup_experiment(scenario.start, scenario.stop, scenario.unit(u.name).tolerance))

    def set_values(u):
        spec = scenario.unit(u.name)
        for section in (spec.parameters, spec.start):
            for var, value in section.items():
                v = u.info.variables[var]
                u.inst.set(v.fmi_type, [v.vr], [value])
    _each(units, "setting parameters and start values", set_values)
    _each(units, phase(units, "enter"), lambda u: u.inst.enter_initialization_mode())

    sweeps = {}
    t0 = scenario.start
    try:
        comps = dependency_order([u.name for u in units],
                                 [(c.src_unit, c.dst_unit) for c in scenario.connections])
        for comp in comps:
            members = [system.unit(n) for n in comp]
            loop = len(comp) > 1 or any(c.src_unit == c.dst_unit == comp[0] for c in scenario.connections)
            for sweep in range(1, (INIT_MAX_SWEEPS if loop else 1) + 1):
                before = [system.out_bank[k].copy() for k in ("real", "int", "bool")] if loop else None
                for u in members:
                    system.gather_unit(u)
                    system.set_inputs(u, t0)
                    system.get_outputs(u, t0)
                if not loop:
                    break
                after = [system.out_bank[k] for k in ("real", "int", "bool")]
                if all(np.allclose(a, b, rtol=INIT_RTOL, atol=0.0) for a, b in zip(after, before)):
                    break
            if loop:
                sweeps["+".join(comp)] = sweep
    except FmiError as exc:
        raise RunError("initialisation (propagating outputs to inputs)", [exc])
    _exit_initialization(system, comps, t0)
    # loop members that exited before their upstream units see the final values too
    system.gather()
    _each(units, "setting inputs after initialisation", lambda u: system.set_inputs(u, t0))
    return sweeps


def _exit_initialization(system: System, comps, t0: float) -> None:
    """Step 7: exit in dependency order, each unit's inputs taken from the outputs of the
    units that exited before it: FMUs that compute outputs on exit (our pythonfmu units
    do) then hand consistent values downstream (e.g. the arm starts on the path's first
    command). Failures are gathered and raised together."""
    units = system.units
    errors = []
    for comp in comps:
        for u in (system.unit(n) for n in comp):
            if u.info.path in _fatal_fmus(units):
                continue
            try:
                system.gather_unit(u)
                system.set_inputs(u, t0)
                u.inst.exit_initialization_mode()
                system.get_outputs(u, t0)
            except FmiError as exc:
                errors.append(exc)
    if errors:
        raise RunError(phase(units, "exit"), errors)


def shutdown(system: System, terminate: bool = True) -> List[Exception]:
    """fmi2Terminate every initialised unit that has not failed (also after another unit's
    error or an interrupt: FMI 2.0 allows it in every state after initialisation but
    Error and Fatal), then fmi2FreeInstance; errors returned. Instances of an FMU that
    returned fmi2Fatal get no call at all."""
    errors: List[Exception] = []
    dead = _fatal_fmus(system.units)
    for u in system.units:
        if (terminate and u.inst.component is not None and u.inst.initialized and not u.inst.failed
                and u.info.path not in dead):
            try:
                u.inst.terminate()
            except FmiError as exc:
                errors.append(exc)
    for u in system.units:
        if u.info.path in dead:
            continue  # freeing an instance after fmi2Fatal is not allowed (and crashed pythonfmu)
        try:
            u.inst.free()
        except Exception as exc:  # a crashing free must not hide the run's own error
            errors.append(exc)
    return errors


def _error_record(exc: Exception) -> dict:
    """The report's ``error`` entry for a failure (phase, unit, function, time, FMU log)."""
    if isinstance(exc, RunError):
        error = {"message": str(exc), "phase": exc.phase,
                 "errors": [e.to_dict() if isinstance(e, FmiCallError) else {"message": str(e)} for e in exc.errors]}
        if len(exc.errors) == 1 and isinstance(exc.errors[0], FmiCallError):
            error.update({k: v for k, v in exc.errors[0].to_dict().items() if k != "message"})
        return error
    if isinstance(exc, FmiCallError):
        return {**exc.to_dict(), "phase": "stepping"}
    return {"message": str(exc), "phase": "loading"}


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
        self.between_steps = False  # stopped by the flag between two steps: the units hold t_k
        self.snapshot: Optional[Snapshot] = None
        self.wall0 = time.perf_counter()

    def prepare(self) -> None:
        """Steps 1-8 of the call order."""
        sc, result = self.scenario, self.result
        self.system = System(sc, logging_on=self.logging_on, control=self.control)
        result.init_sweeps = initialize(self.system, sc)
        self.algorithm = sc.algorithm.cls(self.system, sc.algorithm.options)
        self.algorithm.initialize(sc.start, sc.step)
        for obs in self.observers:
            obs.start(self.system, sc)
            self.started.append(obs)
        result.init_time = time.perf_counter() - self.wall0

    def loop(self) -> None:
        """Step 9: the stepping loop (no allocation, no I/O but the observers'). After every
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
        for u in self.system.units:  # the timers cover the stepping loop only
            u.step_ns = u.io_ns = 0
        self.loop0 = time.perf_counter()
        with np.errstate(invalid="ignore"):  # inf * 0 in the screen is the point, not a warning
            for k in range(n):
                if stops:
                    self.between_steps = True
                    raise KeyboardInterrupt
                step(k, t0 + k * h, h)
                t = t0 + (k + 1) * h
                if screen and not isfinite(dot(bank, zeros)):
                    raise NonFiniteOutput(self._non_finite(t))
                result.steps_taken = k + 1
                for fn in observe:
                    fn(k + 1, t)
                if ending:
                    self.between_steps = True  # the units hold t_{k+1}: the recorder keeps it
                    raise UnitEnded
        result.stepping_time = time.perf_counter() - self.loop0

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

    def _non_finite(self, t: float) -> dict:
        """The report's error entry for the first non-finite exchanged output at t."""
        bad = []
        for u in self.system.units:
            for var, (kind, i) in u.outputs.items():
                if kind == "real" and not math.isfinite(self.system.out_real[i]):
                    bad.append((u.name, var, float(self.system.out_real[i])))
        unit, var, value = bad[0]
        more = f" ({len(bad)} exchanged outputs in all)" if len(bad) > 1 else ""
        return {"message": f"unit '{unit}': output '{var}' is {value} at t = {t:.9g} s{more}; results are kept "
                           "to the last finite step (set allow_non_finite: true in the scenario to record it)",
                "phase": "stepping", "unit": unit, "variable": var, "time": t,
                "non_finite": [f"{a}.{b}" for a, b, _ in bad]}

    def ended(self, inside: Optional[float] = None) -> None:
        """A unit completed a step asking to end the run (FMI 3.0 terminateSimulation with
        the step done): status 'terminated', results up to and including the last
        communication point t; ``inside``: the unit ended at that time within the next
        communication step (an algorithm's sub-step), after t."""
        t = self.scenario.time(self.result.steps_taken)
        unit = self.control.terminate_requests[0]
        at = t if inside is None else inside
        where = ("results end there" if inside is None
                 else f"inside a communication step: results end at the last communication point, t = {t:.9g} s")
        self.result.status = "terminated"
        self.result.error = {"message": f"unit '{unit}' asked to terminate at t = {at:.9g} s (terminateSimulation "
                                        f"after a completed step); {where}",
                             "phase": "stepping", "unit": unit, "function": self.system.unit(unit).inst.DO_STEP,
                             "time": t, "last_successful_time": at}

    def discarded(self, exc: Exception) -> None:
        """After fmi2Discard from fmi2DoStep (FMI 2.0 sec. 4.2.3): ask the unit whether it
        wants to terminate. If so the run ends cleanly (status 'terminated') at the last
        communication point every unit completed; otherwise it stays an error, with the
        unit's last successful time in the report."""
        if not (isinstance(exc, FmiCallError) and exc.status == 2 and exc.function in DO_STEP_FUNCTIONS):
            return
        inst = self.system.unit(exc.unit).inst
        ends, last = inst.asks_to_terminate(), inst.last_successful_time()
        error = self.result.error
        error["last_successful_time"] = last
        if ends:
            self.result.status = "terminated"
            how = ("fmi2Discard with fmi2Terminated" if exc.function == "fmi2DoStep"
                   else "fmi3DoStep with terminateSimulation")
            error["message"] = (f"unit '{exc.unit}' asked to terminate at t = {last:.9g} s ({how}); "
                                f"results end at the last communication point, "
                                f"t = {self.scenario.time(self.result.steps_taken):.9g} s")
        else:
            why = "it did not ask to terminate" if ends is False else "it cannot say whether it asks to terminate"
            error["message"] = (f"{error['message']}; {why}"
                                + (f" (last successful time {last:.9g} s)" if last is not None else "")
                                + "; the step was not repeated")

    def close(self) -> None:
        """Step 10 and the observers' finish, on every exit path."""
        result, system = self.result, self.system
        if self.loop0 is not None and not result.stepping_time:
            result.stepping_time = time.perf_counter() - self.loop0
        if self.control.stop_requested and result.status == "error":  # the FMU saw the signal first
            result.status = "interrupted"
            result.error["signal"] = signal.Signals(self.control.stop_signals[0]).name
        result.time_reached = self.scenario.time(result.steps_taken)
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
        if system is not None:
            result.dostep_ns = {u.name: u.step_ns for u in system.units}
            result.io_ns = {u.name: u.io_ns for u in system.units}
            result.fmu_warnings = {u.name: u.inst.warnings for u in system.units if u.inst.warnings}
            errors = shutdown(system)
            result.terminated = [u.name for u in system.units if u.inst.terminated]
            if errors and result.status == "ok":
                result.status = "error"
                result.error = {"message": "; ".join(str(e) for e in errors), "phase": "fmi2Terminate"}
            elif errors:  # the run's own error comes first; these are reported beside it
                result.warnings += [f"while shutting down: {e}" for e in errors]
        result.wall_time = time.perf_counter() - self.wall0
        for obs in self.started:
            obs.finish(result)
        for obs in self.observers:
            if obs not in self.started:
                obs.finish(result)


def run(scenario: Scenario, observers: Sequence = (), logging_on: bool = True) -> RunResult:
    """Run a checked scenario. Never raises for FMU failures or Ctrl-C: the returned
    :class:`RunResult` has status error/interrupted and the error details; observers have
    been finished (results flushed)."""
    state = _Run(scenario, observers, logging_on)
    previous = _catch_signals(state.control)
    watch = AbortWatch(state)  # a second signal while a unit is inside a long call
    try:
        state.prepare()
        state.loop()
    except UnitEnded as exc:
        state.ended(exc.time)
    except KeyboardInterrupt:
        stops = state.control.stop_signals
        name = signal.Signals(stops[0]).name if stops else "SIGINT"
        state.result.status = "interrupted"
        state.result.error = {"message": f"interrupted ({'Ctrl-C' if name == 'SIGINT' else name})", "signal": name,
                              "time": scenario.time(state.result.steps_taken)}
    except (RunError, FmiError) as exc:  # gathered failures, one FMI call, loading
        state.result.status = "error"
        state.result.error = _error_record(exc)
        state.discarded(exc)
    except NonFiniteOutput as exc:
        state.result.status = "error"
        state.result.error = exc.record
    except AlgorithmError as exc:
        state.result.status = "error"
        state.result.error = {"message": f"{type(exc).__name__}: {exc}", "phase": "stepping",
                              "algorithm": scenario.algorithm.name, "time": scenario.time(state.result.steps_taken)}
    finally:
        with watch.closing():
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            state.close()
    return state.result


#: the signals that end a run with its results kept: Ctrl-C, and what a batch scheduler or
#: `timeout` sends
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _catch_signals(control: RunControl) -> Dict[int, Any]:
    """Handlers for STOP_SIGNALS (main thread only); returns the previous handlers.

    The first signal is the run control's stop request, checked between steps, so the step in progress ends
    and everything is flushed: a KeyboardInterrupt raised inside a pythonfmu unit's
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
