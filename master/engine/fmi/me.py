"""Model-exchange units: the master integrates an FMU's model-exchange interface between
communication points, so that to the algorithms the unit is one more co-simulation unit
(``do_step(t, h)`` advances it from t to t + h).

One communication step (:meth:`MeStepping.do_step`):

1. The inputs were set by the system at t (held constant over the step, as a
   co-simulation unit sees them). When they changed since the end of the previous step
   (a jump for the integrator), when the FMU state was restored (rollback) or the step
   does not start where the previous one ended, the integrator is re-initialised at t
   from the FMU's states; otherwise it runs on with its history (a unit whose inputs do
   not change integrates as if the communication points were not there).
2. CVODE (SUNDIALS, shipped with fmpy: ``fmpy.sundials.CVodeSolver``, BDF with a dense
   linear solver) integrates towards the earlier of t + h and the FMU's next time event,
   with root finding on the event indicators (state events).
3. After every integrator return: fmi2CompletedIntegratorStep / fmi3CompletedIntegratorStep
   (step events, terminate requests); on a time, state or step event the FMU goes to event
   mode and its discrete states are updated until it needs no further iteration (event
   iteration), then back to continuous-time mode and the integrator is re-initialised
   when the FMU changed its continuous states.
4. A terminate request at t + h completes the step (the unit's name goes to the run
   control, the run ends there, status terminated); one before t + h is a Discard that
   asks to terminate with lastSuccessfulTime the event time (the run ends at t, as for a
   co-simulation FMU returning early).

Tolerances and solver. The relative tolerance is the unit's ``tolerance`` (unit, scenario
or the FMU's DefaultExperiment, :mod:`master.engine.scenario`), else :data:`DEFAULT_RTOL`;
the absolute tolerance of each state is ``atol`` (unit or scenario) times the state's
nominal value (fmi2GetNominalsOfContinuousStates), without ``atol`` the relative
tolerance times it, as fmpy's CVodeSolver sets it. ``solver`` (unit or scenario):
``cvode`` (the default) or ``rk45``, the explicit Dormand-Prince 5(4) of
:mod:`master.engine.fmi.rk45` with the same events.

State get/set (rollback) is the FMU's own (canGetAndSetFMUstate) plus the one thing the
master keeps between steps, the FMU's next time event; the integrator needs nothing
because it is re-initialised at the start of every step.
"""
from __future__ import annotations

import ctypes
import math
import struct
from typing import Optional, Tuple

import numpy as np

#: relative tolerance when neither the unit, the scenario nor the FMU give one: fmpy's
#: simulate_fmu default, well below the coupling errors a communication step makes
DEFAULT_RTOL = 1e-6
#: CVODE's limit of internal steps within one call (one communication step, or up to the
#: next event): generous so that long communication steps at tight tolerance pass; a stiff
#: or chattering model that needs more fails with CVODE's message instead of hanging
MAX_INTERNAL_STEPS = 100_000
#: event iterations (newDiscreteStates) at one event before the master gives up: a model
#: that keeps asking is not converging
MAX_EVENT_ITERATIONS = 1000
#: two times closer than this relative distance are the same instant (time event at a
#: communication point, the end of a step)
TIME_EPS = 1e-12
#: the integrators a model-exchange unit, group or monolithic system can be given (``solver``)
SOLVERS = ("cvode", "rk45")
DEFAULT_SOLVER = "cvode"


def same_time(a: float, b: float) -> bool:
    return abs(a - b) <= TIME_EPS * max(1.0, abs(a), abs(b))


def integrator_options(members):
    """(atol, solver) of one integration over ``members``: the smallest absolute tolerance
    given (None: none) and the members' solver (the scenario check makes them agree)."""
    atols = [m.atol for m in members if getattr(m, "atol", None) is not None]
    solvers = {getattr(m, "solver", DEFAULT_SOLVER) for m in members}
    return (min(atols) if atols else None), (solvers.pop() if len(solvers) == 1 else DEFAULT_SOLVER)


class MeState:
    """A saved model-exchange unit: the FMU's state handle and the next time event the
    master had from it (None: none)."""

    __slots__ = ("handle", "next_event")

    def __init__(self, handle, next_event: Optional[float]):
        self.handle = handle
        self.next_event = next_event


class Integration:
    """One integrator over the concatenated continuous states of ``members`` (model-exchange
    instances of :class:`MeStepping`; one for a single unit, several for a group), and the
    event handling of one communication step (module doc). ``exchange()``, called after
    the states are set and before derivatives or event indicators are read, resolves the
    connections between the members (a group; none for a single unit)."""

    def __init__(self, members, exchange=None, tolerance: Optional[float] = None, atol: Optional[float] = None,
                 solver: str = DEFAULT_SOLVER):
        self.members = list(members)
        self.exchange = exchange if exchange is not None else _nothing
        self.tolerance = tolerance
        #: absolute tolerance relative to the states' nominals (None: the relative tolerance)
        self.atol = atol
        #: one of SOLVERS
        self.solver_name = solver
        self.nx = sum(m.nx for m in self.members)
        self.nz = sum(m.nz for m in self.members)
        self._x_at, self._z_at = _offsets(m.nx for m in self.members), _offsets(m.nz for m in self.members)
        self.solver = None
        self.next_event: Optional[float] = None
        self._last_event: Optional[float] = None
        #: the first failed FMI call inside an integrator callback: (function, status, t)
        self.callback_error: Optional[Tuple[str, int, float]] = None
        #: who asked to terminate in the latest step (instance names)
        self.terminating: list = []
        self.stats = {"integrator_returns": 0, "events": 0, "state_events": 0, "time_events": 0,
                      "step_events": 0, "reinits": 0}
        for m in self.members:  # the members report callback failures to the integration that runs them
            m.active_integration = self

    # -- the integrator's callbacks: (pointer, length) over the concatenated vectors ------
    def _split(self, pointer, offsets, sizes):
        if len(self.members) == 1:
            yield self.members[0], pointer, sizes[0]
            return
        base = ctypes.addressof(pointer.contents)
        for m, at, n in zip(self.members, offsets, sizes):
            if n:
                yield m, ctypes.cast(base + 8 * at, _DOUBLE_P), n

    def _cb_set_time(self, t):
        for m in self.members:
            m._cb_set_time(t)

    def _cb_get_x(self, x, n):
        for m, p, k in self._split(x, self._x_at, [m.nx for m in self.members]):
            m._cb_get_x(p, k)

    def _cb_set_x(self, x, n):
        for m, p, k in self._split(x, self._x_at, [m.nx for m in self.members]):
            m._cb_set_x(p, k)

    def _cb_get_nominals(self, x, n):
        for m, p, k in self._split(x, self._x_at, [m.nx for m in self.members]):
            m._cb_get_nominals(p, k)

    def _cb_get_dx(self, dx, n):
        self._exchange()
        for m, p, k in self._split(dx, self._x_at, [m.nx for m in self.members]):
            m._cb_get_dx(p, k)

    def _cb_get_z(self, z, n):
        self._exchange()
        for m, p, k in self._split(z, self._z_at, [m.nz for m in self.members]):
            m._cb_get_z(p, k)

    def _exchange(self):
        try:
            self.exchange()
        except Exception as exc:  # noqa: BLE001 - never across the C boundary; reported after the call
            if self.callback_error is None:
                self.callback_error = ("the exchange between the units", -1, self.members[0]._t_cb, exc)

    def _make_solver(self, t: float):
        rtol = self.tolerance if self.tolerance is not None else DEFAULT_RTOL
        callbacks = dict(nx=self.nx, nz=self.nz, get_x=self._cb_get_x, set_x=self._cb_set_x, get_dx=self._cb_get_dx,
                         get_z=self._cb_get_z, get_nominals=self._cb_get_nominals, set_time=self._cb_set_time,
                         startTime=t, relativeTolerance=rtol, maxNumSteps=MAX_INTERNAL_STEPS)
        if self.solver_name == "rk45":
            from master.engine.fmi.rk45 import DormandPrinceSolver

            return DormandPrinceSolver(absoluteTolerance=self.atol, **callbacks)
        if self.solver_name != "cvode":
            raise ValueError(f"solver '{self.solver_name}' is not one of {', '.join(SOLVERS)}")
        from fmpy.sundials import CVodeSolver  # loads the SUNDIALS libraries on first use

        solver = CVodeSolver(input=_HELD, **callbacks)
        if self.atol is not None and self.nx:
            _absolute_tolerance(solver, rtol, self.atol)
        return solver

    def reinit(self, t: float) -> None:
        self.stats["reinits"] += 1
        if self.solver is None:
            self.solver = self._make_solver(t)
        else:
            self.solver.reset(t)

    # -- initialisation: consistent discrete states, continuous-time mode -----------------
    def start(self, t: float) -> bool:
        """After every member left initialisation mode (in event mode): event iteration,
        then continuous-time mode; True when a member asks to terminate."""
        terminate = self._event_iteration(t)
        for m in self.members:
            m._me_enter_continuous_time_mode()
        return terminate

    # -- one communication step -----------------------------------------------------------
    def step(self, t: float, h: float, no_prior_state: bool, restart: bool = True) -> Tuple[int, float]:
        """Integrate from t to t + h: (0, t + h); (2, time) when a member asks to terminate
        at ``time`` (:attr:`terminating` names them); (3, time) after a failure, logged
        into the first member's log. ``restart``: re-initialise the integrator at t (always
        for a unit whose inputs the system sets at t; a whole system continues where the
        integrator stopped unless it was restored)."""
        end = t + h
        self.terminating = []
        for m in self.members:
            m._me_set_time(t)
        self.exchange()
        if restart or self.solver is None:
            self.reinit(t)
        time, at_once = t, 0
        while True:
            target = end
            if self.next_event is not None and self.next_event < end and not same_time(self.next_event, end):
                target = max(self.next_event, time)
            state_event = False
            if not same_time(time, target):
                state_event, time = self._integrate(time, target)
                if state_event is None:
                    return 3, time
            for m in self.members:
                m._me_set_time(time)
            self.exchange()
            step_event, terminate = False, False
            for m in self.members:
                enter, term = m._me_completed_step(no_prior_state)
                step_event, terminate = step_event or enter, terminate or term
                if term:
                    self.terminating.append(m.name)
            time_event = self.next_event is not None and (time >= self.next_event or same_time(time, self.next_event))
            if state_event or time_event or step_event:
                at_once = self._events_at(time, at_once)
                self._count(state_event, time_event, step_event)
                for m in self.members:
                    m._me_enter_event_mode()
                terminate = self._event_iteration(time) or terminate
                for m in self.members:
                    m._me_enter_continuous_time_mode()
                self.reinit(time)
            if terminate:
                return 2, time
            if same_time(time, end) or time > end:
                return 0, end

    def _integrate(self, time: float, target: float):
        """CVODE from time towards target: (state event found, time reached); (None, time)
        after a failure, logged for the error the step raises."""
        self.callback_error = None
        log = self.members[0].log
        try:
            state_event, _roots, reached = self.solver.step(time, target)
        except RuntimeError as exc:  # CVODE's own failure (too much work, convergence ...)
            log.append(f"Error [master] CVODE failed integrating from t = {time:.9g} s: {exc}")
            return None, time
        self.stats["integrator_returns"] += 1
        if self.callback_error is not None:
            function, status, at, *why = self.callback_error
            log.append(f"Error [master] {function} " + (f"failed: {why[0]}" if why else f"returned status {status}")
                       + f" at t = {at:.9g} s during the integration")
            return None, time
        return bool(state_event), float(reached)

    def _events_at(self, time: float, count: int) -> int:
        """Count the events handled without the integration advancing (a time event the
        FMU keeps scheduling at the present instant); too many fail the step."""
        count = count + 1 if self._last_event is not None and same_time(time, self._last_event) else 1
        self._last_event = time
        if count > MAX_EVENT_ITERATIONS:
            first = self.members[0]
            first.log.append(f"Error [master] {count - 1} events at t = {time:.9g} s without the time advancing")
            first.check(first._NEW_DISCRETE_STATES, 3, time)  # raises
        return count

    def _count(self, state_event, time_event, step_event) -> None:
        self.stats["events"] += 1
        for flag, key in ((state_event, "state_events"), (time_event, "time_events"), (step_event, "step_events")):
            if flag:
                self.stats[key] += 1

    def _event_iteration(self, time: float) -> bool:
        """Update the members' discrete states, with the exchange between them, until none
        needs a further iteration; the next time event is the earliest member's; True when
        a member asks to terminate."""
        for _ in range(MAX_EVENT_ITERATIONS):
            again, terminate, events = False, False, []
            for m in self.members:
                needed, term, _nominals, _values, next_defined, next_time = m._me_new_discrete_states()
                m.next_event = float(next_time) if next_defined else None
                if m.next_event is not None:
                    events.append(m.next_event)
                again, terminate = again or needed, terminate or term
                if term:
                    self.terminating.append(m.name)
            self.next_event = min(events) if events else None
            if terminate:
                return True
            if not (again or self._exchange_changed()):
                return False
        first = self.members[0]
        first.check(first._NEW_DISCRETE_STATES, 3, time)  # raises
        return True

    def _exchange_changed(self) -> bool:
        """Exchange once more; True when an exchanged value changed (a member's inputs then
        changed at the event: another round of discrete updates). A single unit: False."""
        changed = getattr(self.exchange, "changed", None)
        if changed is None:
            return False
        return changed()


def _nothing() -> None:
    return None


def _absolute_tolerance(solver, rtol: float, atol: float) -> None:
    """CVODE's absolute tolerances: atol times the nominals (fmpy set rtol times them)."""
    from fmpy.sundials import CVodeSVtolerances

    solver.npabstol *= atol / rtol
    code = CVodeSVtolerances(solver.cvode_mem, rtol, solver.abstol)
    if code < 0:
        raise RuntimeError(f"CVodeSVtolerances failed (code {code}) for atol {atol:g}")


class _Held:
    """The inputs are held over the step: the system set them at t."""

    @staticmethod
    def apply(_t):
        return None


_HELD = _Held()
_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def _offsets(sizes) -> list:
    out, at = [], 0
    for n in sizes:
        out.append(at)
        at += n
    return out


class MeStepping:
    """The stepping of a model-exchange instance (module doc). The FMI-version class
    provides the ``_me_*`` calls (each checks its status) and the pointer callbacks
    ``_cb_*`` for the integrator."""

    DO_STEP = "model-exchange step"

    def _me_init(self) -> None:
        info = self.info
        self.nx, self.nz = info.n_states, info.n_event_indicators
        self.next_event: Optional[float] = None
        self._asks_to_terminate: Optional[bool] = False
        self._last_time: Optional[float] = None
        self.integration = Integration([self])
        #: the group it is integrated with (None: alone)
        self.group = None
        self._t_cb = 0.0
        # the inputs at the end of the latest step: the integrator runs on over the next
        # one when they are unchanged (and the state was not restored)
        inputs = info.by_causality("input")
        self._held_inputs = [v.vr for v in inputs if v.type == "Real"]
        self._other_inputs = any(v.type != "Real" for v in inputs)
        self._inputs_now = np.zeros(len(self._held_inputs))
        self._inputs_then = np.full(len(self._held_inputs), np.nan)
        self._restored = True
        self._reached: Optional[float] = None
        #: the integrator options of the scenario (set_integrator); a group's or a monolithic
        #: system's integration takes them from its members
        self.atol: Optional[float] = None
        self.solver: str = DEFAULT_SOLVER

    def set_integrator(self, atol: Optional[float], solver: Optional[str]) -> None:
        """The scenario's absolute tolerance (relative to the nominals; None: the relative
        tolerance) and solver (None: :data:`DEFAULT_SOLVER`) of this unit."""
        self.atol = atol
        self.solver = solver or DEFAULT_SOLVER
        self.integration.atol, self.integration.solver_name = self.atol, self.solver

    @property
    def stats(self) -> dict:
        """Integrator returns, events (state, time, step) and re-initialisations so far."""
        return self.integration.stats

    def exit_initialization_mode(self):
        super().exit_initialization_mode()
        self.integration.tolerance = self.tolerance
        if self.integration.start(self.time):
            self.log.append(f"OK [master] terminateSimulation at initialisation (t = {self.time:.9g} s)")
            self.on_terminate_request(self.name)

    def _callback_failed(self, function: str, status: int, t: float) -> None:
        active = self.active_integration
        if status > 1 and active.callback_error is None:
            active.callback_error = (function, status, t)

    def do_step(self, t: float, h: float, no_prior_state: bool) -> int:
        if self.group is not None:  # integrated together with the other members (master.engine.me_group)
            return self.group.step_member(self, t, h, no_prior_state)
        self.integration.next_event = self.next_event
        if self._held_inputs:
            self._me_real_inputs(self._held_inputs, self._inputs_now)
        restart = (self._restored or self._other_inputs or self._reached is None or not same_time(t, self._reached)
                   or not np.array_equal(self._inputs_now, self._inputs_then))
        self._restored = False
        status, time = self.integration.step(t, h, no_prior_state, restart)
        self._reached = time if status == 0 else None
        np.copyto(self._inputs_then, self._inputs_now)
        if status == 2:
            return self._terminate_request(time, t, t + h)
        return status

    def _terminate_request(self, time: float, t: float, end: float) -> int:
        self._asks_to_terminate, self._last_time = True, time
        if same_time(time, end):
            self.log.append(f"OK [master] terminateSimulation at t = {end:.9g} s, the end of a step")
            self.on_terminate_request(self.name)
            return 0
        self.log.append(f"Discard [master] terminateSimulation at t = {time:.9g} s within the step "
                        f"{t:.9g} -> {end:.9g} s")
        return 2

    def asks_to_terminate(self) -> Optional[bool]:
        return self._asks_to_terminate

    def last_successful_time(self) -> Optional[float]:
        return self._last_time

    # -- state (rollback) ----------------------------------------------------------------
    def get_state(self) -> MeState:
        return MeState(super().get_state(), self.next_event)

    def set_state(self, state: MeState) -> None:
        super().set_state(state.handle)
        self.next_event = state.next_event
        self._restored = True

    def free_state(self, state: MeState) -> None:
        super().free_state(state.handle)

    def serialize_state(self, state: MeState) -> bytes:
        event = math.nan if state.next_event is None else state.next_event
        return struct.pack("<d", event) + super().serialize_state(state.handle)

    def deserialize_state(self, data: bytes) -> MeState:
        (event,) = struct.unpack("<d", data[:8])
        return MeState(super().deserialize_state(data[8:]), None if math.isnan(event) else event)
