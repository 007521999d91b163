"""A group of model-exchange units integrated together inside a co-simulation system
(scenario key ``model_exchange_groups``): one integrator over the members' concatenated
states, the connections between members resolved inside every derivative evaluation,
the inputs from outside the group held over the step as every unit's are; the smallest
relative and absolute tolerances of the members and their solver (one for all), unless the
group gives its own ``atol`` and ``solver``. The integrator
runs on across a communication point unless those inputs changed there, a member's state
was restored or the step starts elsewhere.

To the algorithm the members stay separate units (their own names, outputs, recording).
Their steps are collected: when the last member of the group is stepped from t to t + h
the whole group is integrated (:class:`master.engine.fmi.me.Integration`); the members
stepped before it return at once. That is sound under the Jacobi pattern (every unit's
inputs of t are set before any output of t + h is read: ``jacobi``,
``jacobi-extrapolated``), which the scenario check requires.

The exchange at an evaluation: the members' outputs read, the connections between
members applied to the input bank (the inputs from outside keep what the algorithm set),
the members' inputs set; swept until the exchanged outputs stop changing when a member's
output depends directly on an input fed from inside the group (at most
:data:`LOOP_MAX_SWEEPS`, else the step fails naming the group).
"""
from __future__ import annotations

from typing import Dict, List, Tuple

import numpy as np

from master.engine.fmi.me import Integration, integrator_options, same_time

LOOP_RTOL = 1e-12
LOOP_MAX_SWEEPS = 100


class GroupExchange:
    """The connections between a group's members (module doc)."""

    def __init__(self, system, members):
        self.system = system
        self.members = list(members)
        names = {u.name for u in self.members}
        self.time = system.scenario.start
        self.slots = [s for s in system.connections
                      if s.connection.src_unit in names and s.connection.dst_unit in names]
        fed = {(s.connection.dst_unit, s.connection.dst_var) for s in self.slots}
        self.loop = any(set(deps) & {v for (u, v) in fed if u == m.name}
                        for m in self.members for out, deps in m.info.feedthrough.items())
        self.label = "+".join(m.name for m in self.members)

    def _apply(self) -> None:
        out, inp = self.system.out_bank, self.system.in_bank
        for s in self.slots:
            inp[s.kind][s.dst] = s.scale * out[s.kind][s.src] + s.offset

    def __call__(self) -> None:
        s, t = self.system, self.time
        before = None
        for _ in range(LOOP_MAX_SWEEPS if self.loop else 1):
            for u in self.members:
                s.get_outputs(u, t)
            if self.loop:
                now = [s.out_bank[k].copy() for k in ("real", "int", "bool")]
                if before is not None and all(np.allclose(a, b, rtol=LOOP_RTOL, atol=0.0) for a, b in zip(now, before)):
                    return
                before = now
            self._apply()
            for u in self.members:
                s.set_inputs(u, t)
        if self.loop:
            raise RuntimeError(f"the algebraic loop inside model-exchange group {self.label} did not converge in "
                               f"{LOOP_MAX_SWEEPS} sweeps at t = {t:.9g} s")

    def changed(self) -> bool:
        before = [self.system.out_bank[k].copy() for k in ("real", "int", "bool")]
        self()
        return not all(np.array_equal(self.system.out_bank[k], b) for k, b in zip(("real", "int", "bool"), before))


class MeGroup:
    """One group: collects its members' steps and integrates them together."""

    def __init__(self, system, members, options=(None, None)):
        self.units = list(members)
        #: the group's own (atol, solver); None: its members'
        self.options = tuple(options)
        self.exchange = GroupExchange(system, self.units)
        insts = [u.inst for u in self.units]
        tolerances = [m.tolerance for m in insts if m.tolerance is not None]
        self.integration = Integration(insts, self.exchange, min(tolerances) if tolerances else None)
        self._pending: Tuple[float, float] = (float("nan"), float("nan"))
        self._arrived: List[str] = []
        for m in insts:
            m.group = self
        # the members' inputs fed from outside the group: a change restarts the integrator
        inside = {(s.kind, s.dst) for s in self.exchange.slots}
        self._outside = [(kind, i) for u in self.units for kind, (a, b) in u.in_range.items()
                         for i in range(a, b) if (kind, i) not in inside]
        self._bank = system.in_bank
        self._inputs_then = None
        self._reached = None

    def _restart(self, t: float) -> bool:
        """Re-initialise the integrator at t: the outside inputs changed, a member's state
        was restored, or the step does not start where the previous one ended."""
        now = [self._bank[kind][i] for kind, i in self._outside]
        restored = [m._restored for m in self.integration.members]
        for m in self.integration.members:
            m._restored = False
        restart = (any(restored) or self._reached is None or not same_time(t, self._reached)
                   or now != self._inputs_then)
        self._inputs_then = now
        return restart

    def step_member(self, inst, t: float, h: float, no_prior_state: bool) -> int:
        if (t, h) != self._pending:
            self._pending, self._arrived = (t, h), []
        self._arrived.append(inst.name)
        if len(self._arrived) < len(self.units):
            return 0  # integrated with the group's last member
        insts = self.integration.members
        self.integration.tolerance = min([m.tolerance for m in insts if m.tolerance is not None], default=None)
        atol, solver = integrator_options(insts)
        own_atol, own_solver = self.options
        self.integration.atol = own_atol if own_atol is not None else atol
        self.integration.solver_name = own_solver or solver
        events = [m.next_event for m in insts if m.next_event is not None]
        self.integration.next_event = min(events) if events else None
        self.exchange.time = t
        try:
            status, time = self.integration.step(t, h, no_prior_state, self._restart(t))
        except RuntimeError as exc:
            inst.log.append(f"Error [master] {exc}")
            return 3
        self.exchange.time = time
        self._reached = time if status == 0 else None
        if status == 2:
            for name in dict.fromkeys(self.integration.terminating):
                member = next(m for m in insts if m.name == name)
                code = member._terminate_request(time, t, t + h)
            return code
        return status


def make_groups(system) -> Dict[str, MeGroup]:
    """The scenario's groups on a system: group label -> MeGroup."""
    out = {}
    options = system.scenario.model_exchange_group_options
    for k, names in enumerate(system.scenario.model_exchange_groups):
        group = MeGroup(system, [system.unit(n) for n in names], options[k] if k < len(options) else (None, None))
        out[group.exchange.label] = group
    return out
