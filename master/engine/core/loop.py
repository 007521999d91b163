"""The stepping loop on the compiled core: blocks of steps in C, Python between them.

A block runs from the current step to the next communication point at which an observer
needs :meth:`master.engine.observers.Observer.observe` (its ``next_observe``), or until
:data:`BLOCK_SECONDS` have passed, whichever comes first; between blocks Python checks
the stop signals and calls the observers that are due. A first stop signal sets the run
control's ``stop_flag`` (from the abort watch's thread), which the core reads after every
step: the block returns after the step in progress and the run ends there.

When the core stops inside a block (core.h: the stop reasons), Python acts exactly as the
Python loop does at that call: a status of a get or set raises the same
:class:`master.engine.fmi.FmiCallError` (``Instance.check``); a doStep's status goes
through the instance's ``step_outcome`` (the one implementation of the FMI layer's outcome
rules: a Discard with the step completed, FMI 3.0 terminateSimulation ...) and then
``check``, and when the step goes on the core continues it right after that doStep; a
non-finite output raises :class:`master.engine.outcome.NonFiniteOutput`, a value that does
not fit a staged type the transfer's own :class:`master.engine.fmi.FmiValueError`, an
unconverged algebraic loop the propagation's :class:`AlgorithmError`.
"""
from __future__ import annotations

import ctypes

from master.engine.algorithms.base import UnitEnded
from master.engine.algorithms.propagation import loop_error
from master.engine.core.binding import (CALL_SET, CALL_STEP, GAUSS_SEIDEL, JACOBI, STOP_LOOP, STOP_NON_FINITE,
                                        STOP_RANGE, STOP_STATUS, Bound, Stop)
from master.engine.outcome import NonFiniteOutput

#: the longest a block of steps runs before Python looks at signals and observers [s]
BLOCK_SECONDS = 0.1


class CompiledLoop:
    """The core bound to one prepared system and its Jacobi or Gauss-Seidel algorithm."""

    def __init__(self, lib, system, algorithm, scenario, gauss_seidel: bool):
        self.lib, self.python = lib, system
        propagation = None if gauss_seidel else algorithm.propagation
        self.propagation = propagation
        self.labels = propagation.loop_labels() if propagation is not None else ()
        self.bound = Bound(system, GAUSS_SEIDEL if gauss_seidel else JACOBI,
                             order=algorithm.ordered if gauss_seidel else (), propagation=propagation,
                             screen=not scenario.allow_non_finite)
        self.stop = Stop()

    def run(self, state) -> None:
        """Step 9 of the run (:mod:`master.engine.execution`) on the core; ``state`` is the
        run (scenario, result, control, observers, between_steps)."""
        sc, result, control = state.scenario, state.result, state.control
        t0, h, n = sc.start, sc.step, sc.n_steps
        observers = state.observers
        due = [max(obs.next_observe(0), 1) for obs in observers]
        stops, ending = control.stop_signals, control.terminate_requests
        system, stop = ctypes.byref(self.bound.system), ctypes.byref(self.stop)
        run_block, budget = self.lib.core_run_block, int(BLOCK_SECONDS * 1e9)
        k = resume = 0
        try:
            while k < n:
                if stops and not resume:
                    state.between_steps = True
                    raise KeyboardInterrupt
                k_end = k + 1 if ending else min(min(due, default=n), n)
                k = run_block(system, t0, h, k, k_end, resume, budget, stop)
                result.steps_taken = k
                if self.stop.reason >= STOP_STATUS:
                    resume = self._stopped(state, h)
                    continue
                resume = 0
                t = t0 + k * h
                for i, obs in enumerate(observers):
                    if due[i] == k:
                        obs.observe(k, t)
                        due[i] = max(obs.next_observe(k), k + 1)
                if ending:
                    state.between_steps = True  # the units hold t_k: the recorder keeps it
                    raise UnitEnded
        finally:
            self.collect()

    def _stopped(self, state, h: float) -> int:
        """Python's answer to a stop inside a block (module doc): raises, or returns where
        the core continues the step."""
        stop, system = self.stop, state.system
        if stop.reason == STOP_NON_FINITE:
            raise NonFiniteOutput(state._non_finite(state.scenario.start + (stop.k + 1) * state.scenario.step))
        if stop.reason == STOP_LOOP:
            raise loop_error(self.labels[stop.visit], stop.time)
        if stop.reason not in (STOP_STATUS, STOP_RANGE):
            raise RuntimeError(f"the compiled core cannot run this system (stop reason {stop.reason})")
        u = system.units[stop.unit]
        inst = u.inst
        if stop.call == CALL_STEP:
            st = inst.step_outcome(stop.status, stop.time, h)
            if st:
                inst.check(inst.DO_STEP, st, stop.time)
            return stop.resume
        tr = (u.set_calls if stop.call == CALL_SET else u.get_calls)[stop.transfer]
        if stop.reason == STOP_RANGE:
            (tr.put if stop.call == CALL_SET else tr.get)(stop.time)  # raises the transfer's own error
        else:
            inst.check(tr.name, stop.status, stop.time)
        raise RuntimeError(f"unit '{u.name}': the compiled core stopped at {tr.name} (status {stop.status}) "
                           "where the Python loop goes on")

    def collect(self) -> None:
        """The core's timers, Warning counts and loop sweeps into the system's units and
        the propagation (they then count from zero again): once, when the loop ends (only
        the report reads them). The core times one step in CORE_TIME_EVERY: its timers are
        scaled by the steps entered over the steps timed."""
        s = self.bound.system
        scale = s.steps_entered / s.steps_timed if s.steps_timed else 1.0
        s.steps_entered = s.steps_timed = 0
        for cu, u in zip(self.bound.units, self.python.units):
            u.step_ns += round(cu.step_ns * scale)
            u.io_ns += round(cu.io_ns * scale)
            u.inst.warnings += cu.warnings
            cu.step_ns = cu.io_ns = cu.warnings = 0
        if self.propagation is None:
            return
        for i, label in enumerate(self.labels):
            v = self.bound.visits[i]
            if v.loop and v.sweeps:
                self.propagation.sweeps[label] = v.sweeps
                self.propagation.max_sweeps[label] = max(v.max_sweeps, self.propagation.max_sweeps.get(label, 0))

    def release(self) -> None:
        self.bound.release()
