"""Input extrapolation for weak (non-iterative) coupling: order 0, 1, 2.

Our FMUs hold every input constant over a communication step (``canInterpolateInputs``
false), so the master has to choose ONE value per input and step [t_k, t_k + h]. From
the outputs exchanged at the uniform grid points t_k, t_{k-1} = t_k - h, t_{k-2}
(newest first) we build the polynomial of degree p (p = 0, 1, 2) through the last p + 1
samples and hand the FMU, by default, its **mean over the coming step** ("mean").

Why the mean: the effect of a held input on a linear subsystem x' = A x + B u over a
step is int_0^h e^{A(h-s)} B u(s) ds; holding the mean of u changes it only by O(h^3)
per step, so the coupling error is then set by how well the polynomial predicts u,
not by the hold. The mean weights are the Adams-Bashforth coefficients:

    order 0: u = y_k
    order 1: u = 3/2 y_k - 1/2 y_{k-1}                    (= linear value at t_k + h/2)
    order 2: u = 23/12 y_k - 16/12 y_{k-1} + 5/12 y_{k-2}

Order 1 and 2 give a global coupling error O(h^2) (order 2 cannot do better because
the FMU itself holds the input: the residual O(h^3) per step of the hold remains).
``where="end"`` evaluates the polynomial at t_k + h instead (the value an algebraic
unit with direct feedthrough needs at the step end; weights 2, -1 and 3, -3, 1), and
``where="start"`` gives plain zero-order hold whatever the order.

During the first steps fewer samples exist and the order falls back to what they
support (samples - 1). The step must be uniform (the master's t = t0 + k h).

:class:`Extrapolator` keeps the last three samples of an interface vector in a
preallocated ring buffer; :meth:`Extrapolator.push` and :meth:`Extrapolator.predict`
do not allocate, so they can sit in the master's hot loop.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Sequence, Union

import numpy as np

MAX_ORDER = 2
WHERE = ("mean", "end", "start")


@lru_cache(maxsize=None)
def _weights(order: int, where: str) -> tuple:
    nodes = -np.arange(order + 1, dtype=float)  # s = (t - t_k)/h of y_k, y_{k-1}, ...
    weights = []
    for j in range(order + 1):
        others = np.delete(nodes, j)
        basis = np.polynomial.Polynomial([1.0])
        for root in others:  # Lagrange basis polynomial of node j
            basis = basis * np.polynomial.Polynomial([-root, 1.0]) / (nodes[j] - root)
        if where == "mean":
            integral = basis.integ()
            weights.append(float(integral(1.0) - integral(0.0)))
        elif where == "end":
            weights.append(float(basis(1.0)))
        else:  # start
            weights.append(float(basis(0.0)))
    return tuple(weights)


def extrapolation_weights(order: int, samples: int = MAX_ORDER + 1, where: str = "mean") -> np.ndarray:
    """Weights of y_k, y_{k-1}, y_{k-2} (newest first) for one input over [t_k, t_k + h].

    order: polynomial degree 0, 1 or 2 [1]; samples: how many past samples exist (>= 1);
    the order actually used is min(order, samples - 1). where: "mean" (mean over the
    step), "end" (value at t_k + h) or "start" (value at t_k). Returns an array of
    length MAX_ORDER + 1, zero-padded; the weights sum to 1 (constants are reproduced).
    """
    if not (isinstance(order, (int, np.integer)) and 0 <= order <= MAX_ORDER):
        raise ValueError(f"extrapolation order must be an integer 0..{MAX_ORDER}, got {order!r}")
    if samples < 1:
        raise ValueError(f"extrapolation needs at least one sample, got samples={samples}")
    if where not in WHERE:
        raise ValueError(f"extrapolation 'where' must be one of {WHERE}, got {where!r}")
    used = min(int(order), samples - 1)
    out = np.zeros(MAX_ORDER + 1)
    out[: used + 1] = _weights(used, where)
    return out


class Extrapolator:
    """Extrapolates an interface vector of n entries, each with its own order.

    orders: one int for all entries or a sequence of n ints in 0..2 (per connection).
    where: see :func:`extrapolation_weights`. Usage per step: ``push(y_k)`` with the
    outputs exchanged at t_k, then ``predict(out)`` writes the inputs for [t_k, t_k+h].
    """

    def __init__(self, n: int, orders: Union[int, Sequence[int]] = 0, where: str = "mean"):
        if n < 0:
            raise ValueError(f"Extrapolator size n must be >= 0, got {n}")
        orders_arr = np.full(n, orders, dtype=int) if np.isscalar(orders) else np.asarray(orders, dtype=int)
        if orders_arr.shape != (n,):
            raise ValueError(f"Extrapolator orders: need one order or {n}, got {len(orders_arr)}")
        self.n = n
        self.orders = orders_arr
        self.where = where
        # _table[c, j, i]: weight of the j-th newest sample for entry i when c + 1 samples exist
        self._table = np.zeros((MAX_ORDER + 1, MAX_ORDER + 1, n))
        for c in range(MAX_ORDER + 1):
            for i, order in enumerate(orders_arr):
                self._table[c, :, i] = extrapolation_weights(int(order), c + 1, where)
        self._history = np.zeros((MAX_ORDER + 1, n))
        self._tmp = np.zeros(n)
        self._head = -1  # ring index of the newest sample
        self._count = 0
        self.max_order = int(orders_arr.max()) if n else 0

    def reset(self) -> None:
        """Forget all samples (e.g. after a restart or a step-size change)."""
        self._head = -1
        self._count = 0

    @property
    def samples(self) -> int:
        return self._count

    def push(self, y: np.ndarray) -> None:
        """Record the outputs y exchanged at the newest grid point (copied, no allocation)."""
        self._head = (self._head + 1) % (MAX_ORDER + 1)
        np.copyto(self._history[self._head], y)
        if self._count <= MAX_ORDER:
            self._count += 1

    def newest(self) -> np.ndarray:
        """View of the newest sample (y_k)."""
        if self._count == 0:
            raise RuntimeError("Extrapolator.newest() before any push()")
        return self._history[self._head]

    def predict(self, out: np.ndarray) -> np.ndarray:
        """Write the extrapolated inputs for the coming step into out and return it."""
        if self._count == 0:
            raise RuntimeError("Extrapolator.predict() before any push(): no exchanged values yet")
        table = self._table[self._count - 1]
        np.multiply(table[0], self._history[self._head], out=out)
        for j in range(1, min(self._count, self.max_order + 1)):
            row = (self._head - j) % (MAX_ORDER + 1)
            np.multiply(table[j], self._history[row], out=self._tmp)
            np.add(out, self._tmp, out=out)
        return out


# =========================================================================================
# Master algorithms with input extrapolation (registered in master.algorithms.REGISTRY)
# =========================================================================================
import fnmatch  # noqa: E402

from master.algorithms import Algorithm, Option, register  # noqa: E402  (after the pure part)

HOLDS = ("mean", "end", "start")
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


def connection_overrides(per, context_connections, allowed_keys, check_entry):
    """Validate per-connection overrides {pattern: {...}}; returns (clean, problems)."""
    import difflib
    problems = []
    if not isinstance(per, dict):
        return {}, [("connections", f"must be a mapping 'unit.variable' -> options, got {per!r}")]
    reals = sorted({f"{c.dst_unit}.{c.dst_var}" for c in context_connections if c.type == "Real"})
    clean = {}
    for target, entry in per.items():
        target = str(target)
        key = f"connections.{target}"
        if not fnmatch.filter(reals, target):
            close = difflib.get_close_matches(target, reals, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            problems.append((key, f"'{target}' matches no connected Real input{hint}"))
            continue
        if not isinstance(entry, dict) or not entry or not set(entry) <= set(allowed_keys):
            problems.append((key, f"must be a mapping with keys {', '.join(allowed_keys)}; got {entry!r}"))
            continue
        problems += check_entry(key + ".", entry)
        clean[target] = dict(entry)
    return clean, problems


def per_connection(system, options, names):
    """For every Real input-bank entry, the option values after the per-connection overrides."""
    n = len([s for s in system.connections if s.kind == "real"])
    values = {name: [options[name]] * n for name in names}
    for slot in system.connections:
        if slot.kind != "real":
            continue
        target = f"{slot.connection.dst_unit}.{slot.connection.dst_var}"
        for pattern, entry in options["connections"].items():
            if fnmatch.fnmatchcase(target, pattern):
                for name, value in entry.items():
                    values[name][slot.dst] = value
    return n, values


def _check_entry(key, entry):
    problems = []
    if "extrapolation" in entry:
        order = entry["extrapolation"]
        if not (isinstance(order, int) and not isinstance(order, bool) and 0 <= order <= MAX_ORDER):
            problems.append((f"{key}extrapolation", f"must be an integer 0..{MAX_ORDER}, got {order!r}"))
    if "hold" in entry and entry["hold"] not in HOLDS:
        problems.append((f"{key}hold", f"must be one of {', '.join(HOLDS)}, got {entry['hold']!r}"))
    return problems


def check_extrapolation_options(cls, options, context):
    """Shared check of extrapolation / hold / connections (errors name the option key)."""
    normalized, problems = Algorithm.check_options.__func__(cls, options, context)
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


@register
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


@register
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
        from master.algorithms import GaussSeidel
        rest = {k: v for k, v in options.items() if k != "order"}
        normalized, problems = check_extrapolation_options(cls, rest, context)
        gs_norm, gs_problems = GaussSeidel.check_options(
            {"order": options["order"]} if "order" in options else {}, context)
        normalized["order"] = gs_norm["order"]
        return normalized, problems + gs_problems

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
        for u, mean_idx, a, b, start_idx, c, behind_idx, d in self.plan:
            system.gather_unit(u)  # sources ahead in the order: y_{k+1}; behind: y_k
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
            system.set_inputs(u, t)
            system.step_unit(u, t, h)
            system.get_outputs(u, t + h)
