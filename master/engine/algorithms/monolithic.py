"""Monolithic integration: every unit a model-exchange unit, all of them in one
integrator over one concatenated state vector, their connections resolved inside every
evaluation of the derivatives and event indicators. No coupling error: the communication
step is only where results are taken (and where the integrator restarts). This is the
generic monolithic reference of a system whose FMUs offer model exchange
(``master reference``), and what an SSP system of ``implementation="ModelExchange"``
components asks for.

The exchange at an evaluation (:class:`Exchange`): the states are set, every unit's outputs
read, the outputs propagated through the units with direct feedthrough in dependency
order (:mod:`.propagation`: an algebraic loop is swept to convergence or refused with a
message naming it), then every unit's inputs set. The integration and its events are
:class:`master.engine.fmi.me.Integration`'s; the relative tolerance is the smallest of the
units' tolerances, the absolute one the smallest ``atol`` given, the solver theirs
(``solver``, one for all). The integrator runs on across communication points (nothing from
outside changes there) and restarts after an event and when a step starts where it did
not stop (a repeated step).
"""
from __future__ import annotations

import numpy as np

from master.engine.algorithms.base import Algorithm, UnitEnded
from master.engine.algorithms.propagation import Propagation
from master.engine.fmi.common import ME_STEP
from master.engine.fmi.me import Integration, integrator_options, same_time


class Exchange:
    """The connections of a system resolved at the current states (module doc)."""

    def __init__(self, system):
        self.system = system
        self.propagation = Propagation.of(system)
        self.time = system.scenario.start
        self._before = {k: np.empty_like(b) for k, b in system.out_bank.items()}

    def __call__(self) -> None:
        s, t = self.system, self.time
        for u in s.units:
            s.get_outputs(u, t)
        self.propagation.run(t)
        s.gather()
        for u in s.units:
            s.set_inputs(u, t)

    def changed(self) -> bool:
        """Exchange again; True when an exchanged output changed (at an event)."""
        for kind, bank in self.system.out_bank.items():
            np.copyto(self._before[kind], bank)
        self()
        return not all(np.array_equal(self.system.out_bank[k], self._before[k]) for k in self._before)


class Monolithic(Algorithm):
    """All units in one integrator (module doc)."""

    NAME = "monolithic"
    ALIASES = ("model-exchange",)
    ANY_STEP = True

    @classmethod
    def check_options(cls, options, context):
        normalized, problems = super().check_options(options, context)
        for name in context.units:
            info = context.infos.get(name)
            if info is None:
                continue
            if not getattr(info, "model_exchange", False):
                offers = info.md.modelExchange is not None if hasattr(info, "md") else False
                fix = ("; give it interface: model-exchange (its FMU offers it)" if offers
                       else "; its FMU has no model-exchange interface")
                problems.append(("units", f"algorithm monolithic integrates model-exchange units only, but unit "
                                          f"'{name}' ({info.path.name}) runs as co-simulation{fix}"))
        return normalized, problems

    def __init__(self, system, options):
        super().__init__(system, options)
        self.exchange = Exchange(system)
        members = [u.inst for u in system.units]
        tolerances = [m.tolerance for m in members if m.tolerance is not None]
        self.integration = Integration(members, self.exchange, min(tolerances) if tolerances else None)
        self._reached = None  # where the integrator stopped: a step from elsewhere restarts it

    def initialize(self, t0, h):
        members = self.integration.members
        events = [m.next_event for m in members if m.next_event is not None]
        self.integration.next_event = min(events) if events else None
        self.integration.atol, self.integration.solver_name = integrator_options(members)

    def step(self, k, t, h):
        end = t + h
        self.exchange.time = t
        no_prior = all(u.no_prior_state for u in self.system.units)
        restart = self._reached is None or not same_time(t, self._reached)
        status, time = self.integration.step(t, h, no_prior, restart)
        self._reached = time
        self.exchange.time = time
        self.exchange()
        if status == 3:
            self.integration.members[0].check(ME_STEP, 3, t)
        if status == 2:
            self._terminate(time, end)

    def _terminate(self, time: float, end: float) -> None:
        for name in dict.fromkeys(self.integration.terminating):
            self.system.unit(name).inst.on_terminate_request(name)
        if not same_time(time, end):
            raise UnitEnded(time)

    def stats(self):
        return {"integration": dict(self.integration.stats), "states": self.integration.nx,
                "event_indicators": self.integration.nz}

