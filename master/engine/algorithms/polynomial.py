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
