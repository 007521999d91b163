"""Consistent communication points: after every unit has stepped to t_{k+1}, the new
outputs are propagated through the units with direct feedthrough, so that every exchanged
and recorded value at t_{k+1} satisfies the connections (OMSimulator's fixed-step master
does the same after its parallel step).

The order comes from the variable graph, not the unit graph: its nodes are the outputs
that depend directly on a connected input of their unit (the model description's
``ModelStructure/Outputs`` ``dependencies``; an output declared without them depends on
every input, as FMI 2.0 and 3.0 say), its edges run from such an output through a
connection into an input and on to the outputs of that unit that depend on it. Two units
that feed each other (a mass and a spring) are no loop when the outputs that feed back do
not depend on the inputs fed forward. :func:`plan` orders the graph's strongly connected
components topologically and turns them into :class:`Visit` s: set a unit's inputs from the
current outputs, read its outputs. A component with more than one node (or a node that
feeds itself) is an algebraic loop: its units are swept until no output changes by more
than ``rtol`` relative (or the sweeps alternate between two sets of outputs within
:data:`LOOP_CYCLE_RTOL`: the fixed point reached to rounding), at most ``max_sweeps``
times, else the step fails with a message naming the loop. Last, every visited unit whose inputs changed after its last visit gets
them set once more, so that its recorded outputs are consistent too.

:func:`plan` is pure (names in, visits out); :class:`Propagation` runs a plan on a
prepared :class:`master.engine.system.System` with no allocation outside loop sweeps.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Mapping, Sequence, Tuple

import numpy as np

from master.engine.algorithms.base import AlgorithmError
from master.engine.graph import dependency_order

#: an algebraic loop of feedthrough units converged: no output changed by more than this, relative
LOOP_RTOL = 1e-12
LOOP_MAX_SWEEPS = 100
#: ... or the sweeps alternate between two sets of outputs this close (relative): the
#: fixed point reached to rounding, where an output computed with cancellation (a small
#: difference of large terms) flips in its last digits with its inputs' last bit
LOOP_CYCLE_RTOL = 1e-9

Node = Tuple[str, str]   # (unit, output)


@dataclass(frozen=True)
class Visit:
    """Set the inputs of ``units`` and read their outputs, in that order; swept until the
    outputs stop changing when ``loop``."""

    units: Tuple[str, ...]
    loop: bool = False


@dataclass(frozen=True)
class Plan:
    visits: Tuple[Visit, ...]
    #: units whose inputs are set once more after the visits (a source changed after their last visit)
    final_sets: Tuple[str, ...]


def feedthrough_nodes(units: Sequence[str], connections, feedthrough: Mapping[str, Mapping[str, Sequence[str]]]
                      ) -> Dict[Node, Tuple[str, ...]]:
    """(unit, output) -> the connected inputs of that unit it depends on, for every output
    that depends on at least one (scenario order of units, model order of outputs)."""
    fed: Dict[str, set] = {u: set() for u in units}
    for c in connections:
        fed[c.dst_unit].add(c.dst_var)
    nodes: Dict[Node, Tuple[str, ...]] = {}
    for u in units:
        for out, deps in feedthrough.get(u, {}).items():
            used = tuple(d for d in deps if d in fed[u])
            if used:
                nodes[(u, out)] = used
    return nodes


def plan(units: Sequence[str], connections, feedthrough: Mapping[str, Mapping[str, Sequence[str]]]) -> Plan:
    """The propagation plan of a system (module doc). ``feedthrough``: unit -> output ->
    the inputs it depends on directly."""
    nodes = feedthrough_nodes(units, connections, feedthrough)
    edges = []
    for c in connections:
        for (u, out), deps in nodes.items():
            if u == c.dst_unit and c.dst_var in deps and (c.src_unit, c.src_var) in nodes:
                edges.append(((c.src_unit, c.src_var), (u, out)))
    components = dependency_order(list(nodes), edges)
    feeds = set(edges)
    visits: List[Visit] = []
    members: List[List[Node]] = []
    for comp in components:
        loop = len(comp) > 1 or (comp[0], comp[0]) in feeds
        if loop:
            visits.append(Visit(tuple(dict.fromkeys(u for u, _ in comp)), True))
            members.append(list(comp))
            continue
        node = comp[0]
        last = visits[-1] if visits else None
        if (last is not None and not last.loop and last.units == (node[0],)
                and not any((m, node) in feeds for m in members[-1])):
            members[-1].append(node)
            continue
        visits.append(Visit((node[0],)))
        members.append([node])
    return Plan(tuple(visits), _final_sets(visits, members, connections))


def _final_sets(visits: Sequence[Visit], members: Sequence[Sequence[Node]], connections) -> Tuple[str, ...]:
    """The visited units one of whose inputs comes from an output re-read after the unit's
    last visit."""
    done_at: Dict[Node, int] = {n: i for i, group in enumerate(members) for n in group}
    last_visit: Dict[str, int] = {}
    for i, visit in enumerate(visits):
        for u in visit.units:
            last_visit[u] = i
    late = []
    for u, i in last_visit.items():
        if any(c.dst_unit == u and done_at.get((c.src_unit, c.src_var), -1) > i for c in connections):
            late.append(u)
    return tuple(late)


class Propagation:
    """A :class:`Plan` bound to a system's units and banks; :meth:`run` after a step."""

    def __init__(self, system, the_plan: Plan):
        self.system = system
        self.plan = the_plan
        unit = system.unit
        self._visits = tuple((tuple(unit(n) for n in v.units), v.loop, "+".join(v.units)) for v in the_plan.visits)
        self._final = tuple(unit(n) for n in the_plan.final_sets)
        self._before = {k: np.empty_like(b) for k, b in system.out_bank.items()}
        self._before2 = {k: np.empty_like(b) for k, b in system.out_bank.items()}
        #: loop label -> sweeps of its latest propagation, and the most any step needed
        self.sweeps: Dict[str, int] = {}
        self.max_sweeps: Dict[str, int] = {}

    @classmethod
    def of(cls, system) -> "Propagation":
        names = [u.name for u in system.units]
        feed = {u.name: u.info.feedthrough for u in system.units}
        return cls(system, plan(names, system.scenario.connections, feed))

    @property
    def empty(self) -> bool:
        return not self._visits

    def run(self, t: float) -> None:
        """Propagate the outputs of t through the feedthrough units (module doc)."""
        s = self.system
        for units, loop, label in self._visits:
            if loop:
                self._sweep(units, label, t)
                continue
            u = units[0]
            s.gather_unit(u)
            s.set_inputs(u, t)
            s.get_outputs(u, t)
        for u in self._final:
            s.gather_unit(u)
            s.set_inputs(u, t)

    def _sweep(self, units, label: str, t: float) -> None:
        s, before, before2 = self.system, self._before, self._before2
        for sweep in range(1, LOOP_MAX_SWEEPS + 1):
            for kind, bank in s.out_bank.items():
                np.copyto(before2[kind], before[kind])
                np.copyto(before[kind], bank)
            for u in units:
                s.gather_unit(u)
                s.set_inputs(u, t)
                s.get_outputs(u, t)
            if (all(np.allclose(s.out_bank[k], before[k], rtol=LOOP_RTOL, atol=0.0) for k in before)
                    or (sweep > 2 and all(np.array_equal(s.out_bank[k], before2[k]) for k in before)
                        and all(np.allclose(s.out_bank[k], before[k], rtol=LOOP_CYCLE_RTOL, atol=0.0)
                                for k in before))):
                self.sweeps[label] = sweep
                self.max_sweeps[label] = max(sweep, self.max_sweeps.get(label, 0))
                return
        raise loop_error(label, t)

    def loop_labels(self) -> Tuple[str, ...]:
        """The label of each visit (its units joined by '+'), in plan order."""
        return tuple(label for _, _, label in self._visits)


def loop_error(label: str, t: float) -> AlgorithmError:
    """The algebraic loop ``label`` did not converge in the propagation at t."""
    return AlgorithmError(f"the algebraic loop of direct-feedthrough units {label} did not converge in "
                          f"{LOOP_MAX_SWEEPS} sweeps at t = {t:.9g} s (relative tolerance {LOOP_RTOL:g}); "
                          "break it with a unit without feedthrough, or use algorithm strong")
