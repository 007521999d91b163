"""Weak coupling with polynomial input extrapolation: Jacobi and Gauss-Seidel.

The maths (weights, the ring buffer) is in :mod:`master.engine.algorithms.polynomial`;
this module hands the FMUs the extrapolated inputs, per connection with its own order and
hold (``mean`` of the polynomial over the step, its value at the step ``end``, or the
exchanged value at the step ``start``).
"""
from __future__ import annotations

import numpy as np

from master.engine.algorithms.base import (Algorithm, Option, check_order, connection_overrides,
                                           known_options, per_connection)
from master.engine.algorithms.polynomial import MAX_ORDER, WHERE, Extrapolator

_EXTRAPOLATION_OPTIONS = {
    "extrapolation": Option(1, "polynomial order 0, 1 or 2 for every Real connection "
                               "(0 = zero-order hold, the plain algorithm)"),
    "hold": Option("mean", "value held over the step: 'mean' of the polynomial over the step "
                           "(inputs that are integrated), its value at the step 'end' (inputs "
                           "with direct feedthrough, e.g. an algebraic unit) or the exchanged "
                           "value at the step 'start' (inputs the FMU itself extrapolates, e.g. "
                           "commands given with their rates)"),
    "connections": Option({}, "per-connection overrides keyed by the input 'unit.variable' "
                              "(glob patterns allowed, later keys win): {extrapolation: 0..2, "
                              "hold: mean|end|start}"),
}


def _check_entry(key, entry):
    problems = []
    if "extrapolation" in entry:
        order = entry["extrapolation"]
        if not (isinstance(order, int) and not isinstance(order, bool) and 0 <= order <= MAX_ORDER):
            problems.append((f"{key}extrapolation", f"must be an integer 0..{MAX_ORDER}, got {order!r}"))
    if "hold" in entry and entry["hold"] not in WHERE:
        problems.append((f"{key}hold", f"must be one of {', '.join(WHERE)}, got {entry['hold']!r}"))
    return problems


def check_extrapolation_options(cls, options, context):
    """Shared check of extrapolation / hold / connections (errors name the option key)."""
    normalized, problems = known_options(cls, options)
    problems += _check_entry("", normalized)
    clean, more = connection_overrides(normalized.get("connections") or {}, context.connections,
                                       ("extrapolation", "hold"), _check_entry)
    normalized["connections"] = clean
    return normalized, problems + more


class _Extrapolated(Algorithm):
    OPTIONS = _EXTRAPOLATION_OPTIONS

    @classmethod
    def check_options(cls, options, context):
        return check_extrapolation_options(cls, options, context)

    def __init__(self, system, options):
        super().__init__(system, options)
        n, values = per_connection(system, self.options, ("extrapolation", "hold"))
        self.n = n
        holds = np.array(values["hold"], dtype=object).reshape(n)
        orders = np.array(values["extrapolation"], dtype=int).reshape(n)
        orders[holds == "start"] = 0  # the t_k value itself
        self.orders, self.holds = orders, holds
        # one extrapolator per hold kind; each entry takes its value from the one of its hold
        self.mean = Extrapolator(n, orders, "mean")
        self.end = Extrapolator(n, orders, "end")
        self.end_idx = np.flatnonzero(holds == "end").astype(np.intp)
        self.pred = np.zeros(n)
        self.pred_end = np.zeros(n)
        self.tmp = np.zeros(self.end_idx.size)
        self.inputs = system.in_real[:n]

    def initialize(self, t0, h):
        self.mean.reset()
        self.end.reset()

    def _predict(self):
        """Push the gathered t_k inputs, write the extrapolated inputs into self.pred
        ('start' entries have order 0, so both extrapolators give y_k for them)."""
        self.mean.push(self.inputs)
        self.end.push(self.inputs)
        self.mean.predict(self.pred)
        if self.end_idx.size:
            self.end.predict(self.pred_end)
            np.take(self.pred_end, self.end_idx, out=self.tmp)
            np.put(self.pred, self.end_idx, self.tmp)

    def stats(self):
        return {"extrapolation": self.options["extrapolation"], "hold": self.options["hold"],
                "per_connection": dict(self.options["connections"])}


class ExtrapolatedJacobi(_Extrapolated):
    """Jacobi with polynomial input extrapolation from the last exchanged values.

    Every unit gets, for [t_k, t_k + h], the polynomial through its inputs at t_k, t_{k-1},
    t_{k-2} (order 0..2) held at its step mean or end value, or the t_k value ('start')
    (see the module doc). Order 0 is exactly master's plain Jacobi.
    """

    NAME = "jacobi-extrapolated"
    ALIASES = ("jacobi_extrapolated", "jacobi-x")

    def step(self, k, t, h):
        self.system.gather()
        self._predict()
        np.copyto(self.inputs, self.pred)
        self.system.step_all_in_parallel(t, h)


class ExtrapolatedGaussSeidel(_Extrapolated):
    """Gauss-Seidel with extrapolation of the values not yet advanced.

    Units step in ``order``. An input whose source has not stepped yet in this macro step
    gets the extrapolated value (as in Jacobi). An input whose source has already stepped
    knows its value at t_{k+1}: hold 'end', or 'mean' with order 0, gives that value
    (classic Gauss-Seidel); 'mean' with order >= 1 gives the mean of the linear
    interpolation between t_k and t_{k+1}, (y_k + y_{k+1}) / 2 (second order); 'start'
    gives y_k (for inputs the FMU extrapolates itself from the step start).
    """

    NAME = "gauss-seidel-extrapolated"
    ALIASES = ("gauss_seidel_extrapolated", "gs-x")
    OPTIONS = {**_EXTRAPOLATION_OPTIONS,
               "order": Option(None, "unit names in stepping order (default: dependency order)")}

    @classmethod
    def check_options(cls, options, context):
        normalized, problems = check_extrapolation_options(cls, options, context)
        normalized["order"], more = check_order(normalized.get("order"), context)
        return normalized, problems + more

    def __init__(self, system, options):
        super().__init__(system, options)
        self.ordered = [system.unit(name) for name in self.options["order"]]
        position = {u.name: i for i, u in enumerate(self.ordered)}
        self.start_values = np.zeros(self.n)
        self.plan = []
        for u in self.ordered:
            mean, start, behind = [], [], []
            for slot in system.connections:
                if slot.kind != "real" or slot.connection.dst_unit != u.name:
                    continue
                i = slot.dst
                if position[slot.connection.src_unit] >= position[u.name]:
                    behind.append(i)
                elif self.holds[i] == "start":
                    start.append(i)
                elif self.holds[i] == "mean" and self.orders[i] >= 1:
                    mean.append(i)
                # else: 'end' or order 0 -> the gathered y_{k+1} as it is
            idx = [np.array(x, dtype=np.intp) for x in (mean, start, behind)]
            self.plan.append((u, idx[0], np.zeros(idx[0].size), np.zeros(idx[0].size),
                              idx[1], np.zeros(idx[1].size), idx[2], np.zeros(idx[2].size)))

    def step(self, k, t, h):
        system = self.system
        system.gather()
        np.copyto(self.start_values, self.inputs)
        self._predict()
        system.step_in_order(self.ordered, t, h, self._hold)

    def _hold(self, i, u):
        """The gathered inputs of the i-th unit in the order (sources ahead of it: y_{k+1};
        behind: y_k) made what each one holds over the step (see the class doc)."""
        _, mean_idx, a, b, start_idx, c, behind_idx, d = self.plan[i]
        if mean_idx.size:
            np.take(self.inputs, mean_idx, out=a)
            np.take(self.start_values, mean_idx, out=b)
            np.add(a, b, out=a)
            np.multiply(a, 0.5, out=a)
            np.put(self.inputs, mean_idx, a)
        if start_idx.size:
            np.take(self.start_values, start_idx, out=c)
            np.put(self.inputs, start_idx, c)
        if behind_idx.size:
            np.take(self.pred, behind_idx, out=d)
            np.put(self.inputs, behind_idx, d)
