"""Strong (iterative) coupling: solvers for the interface equation u = Y(u) of one step.

Within a communication step [t_k, t_k + h] every FMU is rolled back to its saved state
(fmi2SetFMUstate), given the interface values u, stepped, and its outputs read: that is
Y(u). The step is accepted when the exchanged values agree, ``residual(u) = Y(u) - u``
~ 0. The solvers here only see the callable ``residual(u, out) -> out`` on float
vectors; the master supplies it (see :mod:`master.engine.algorithms.strong_coupling`).

Contract with the caller: the LAST call of ``residual`` made by a solver is at the
accepted u, so the FMUs are left in the state that belongs to the returned solution
(no extra roll-back and re-step is needed after convergence).

Convergence test, per entry i (interface values differ by orders of magnitude: Pa,
rad, N m): |r_i| <= atol_i + rtol |u_i|; ``scaled_norm`` returns the max of the ratio.

* :func:`fixed_point`: u <- u + omega r, with constant omega (0 < omega <= 1; omega = 1
  is plain Jacobi iteration) or Aitken's dynamic relaxation (Irons and Tuck; Kuettler
  and Wall 2008): omega_{m+1} = -omega_m r_m.(r_{m+1} - r_m) / |r_{m+1} - r_m|^2.
  Converges when the spectral radius of (1 - omega) I + omega dY/du is below 1.
* :func:`newton`: Newton on r(u) = 0 with a forward-difference Jacobian (one residual
  evaluation per unknown). The Jacobian may be handed in from the previous step and is
  only recomputed when an iteration fails to halve the scaled residual, so in a smooth
  run most steps cost two or three evaluations instead of n + 2.

A solver raises :class:`NotConverged` naming the worst interface entry when max_iter is
reached or the iteration produces non-finite values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence, Union

import numpy as np

from master.engine.algorithms.base import AlgorithmError

Residual = Callable[[np.ndarray, np.ndarray], np.ndarray]
METHODS = ("fixed_point", "newton")


class NotConverged(AlgorithmError):
    """Strong coupling did not reach the tolerance within max_iter iterations."""


class OptionError(ValueError):
    """A bad solver option; ``option`` names it, ``reason`` says what is wrong."""

    def __init__(self, option: str, reason: str):
        self.option, self.reason = option, reason
        super().__init__(f"strong coupling: {reason}")


@dataclass(frozen=True)
class StrongOptions:
    """Options of the strong-coupling solver (the scenario's ``algorithm`` section).

    method: "fixed_point" or "newton". rtol [1], atol [SI unit of each interface value,
    scalar or per entry]: convergence |r_i| <= atol_i + rtol |u_i|. max_iter: residual
    evaluations allowed per step for fixed_point, Newton iterations for newton.
    relaxation: omega in (0, 1], or "aitken" (dynamic, starting from omega0).
    fd_rel [1]: relative finite-difference increment of the Newton Jacobian
    (sqrt(machine eps) ~ 1.5e-8 balances truncation and round-off).
    reuse_jacobian: keep the Newton Jacobian across steps until convergence slows.
    """

    method: str = "newton"
    rtol: float = 1e-8
    atol: Union[float, Sequence[float]] = 1e-12
    max_iter: int = 50
    relaxation: Union[float, str] = "aitken"
    omega0: float = 1.0
    fd_rel: float = math.sqrt(np.finfo(float).eps)
    reuse_jacobian: bool = True

    def __post_init__(self):
        if self.method not in METHODS:
            raise OptionError("method", f"method must be one of {METHODS}, got {self.method!r}")
        if not (self.rtol >= 0 and np.all(np.asarray(self.atol) >= 0)):
            raise OptionError("rtol", f"rtol [1] and atol must be >= 0, got {self.rtol}, {self.atol}")
        if not np.any(np.asarray(self.atol) > 0) and self.rtol == 0:
            raise OptionError("atol", "rtol and atol cannot both be zero")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise OptionError("max_iter", f"max_iter must be an integer >= 1, got {self.max_iter!r}")
        if isinstance(self.relaxation, str):
            if self.relaxation != "aitken":
                raise OptionError("relaxation", f"relaxation must be a number in (0, 1] or 'aitken', "
                                 f"got {self.relaxation!r}")
        elif not (0 < float(self.relaxation) <= 1):
            raise OptionError("relaxation", f"relaxation must be in (0, 1], got {self.relaxation}")
        if not (0 < self.omega0 <= 1):
            raise OptionError("omega0", f"omega0 must be in (0, 1], got {self.omega0}")
        if not (0 < self.fd_rel < 1e-2):
            raise OptionError("fd_rel", f"fd_rel [1] must be in (0, 1e-2), got {self.fd_rel}")


@dataclass
class SolveResult:
    """u: accepted interface values; iterations: solver iterations; evaluations: calls
    of residual (each one rolls back and steps every FMU); norm: final scaled residual."""

    u: np.ndarray
    iterations: int
    evaluations: int
    norm: float
    jacobian: Optional[np.ndarray] = None


def scaled_norm(r: np.ndarray, u: np.ndarray, rtol: float, atol) -> float:
    """max_i |r_i| / (atol_i + rtol |u_i|) [1]; <= 1 means converged."""
    return float(np.max(np.abs(r) / (atol + rtol * np.abs(u)))) if r.size else 0.0


def _worst(r, u, rtol, atol, names) -> str:
    if not r.size:
        return ""
    ratio = np.abs(r) / (atol + rtol * np.abs(u))
    i = int(np.nanargmax(np.where(np.isfinite(ratio), ratio, np.inf)))
    name = names[i] if names is not None else f"entry {i}"
    return f"; worst: {name} u = {u[i]:.6g}, Y(u) - u = {r[i]:.3g}"


def _fail(what, iterations, norm, r, u, opts, names, where):
    raise NotConverged(
        f"strong coupling ({what}) did not converge{where} in {iterations} iterations: "
        f"scaled residual {norm:.3g} > 1 (rtol {opts.rtol:g}, atol {opts.atol}){_worst(r, u, opts.rtol, opts.atol, names)}. "
        f"Reduce the step, raise max_iter, or use method newton.")


def fixed_point(residual: Residual, u0: np.ndarray, opts: StrongOptions,
                names: Optional[Sequence[str]] = None, where: str = "") -> SolveResult:
    """Relaxed fixed-point iteration u <- u + omega r(u) from u0 (not modified)."""
    u = np.array(u0, dtype=float)
    r = np.empty_like(u)
    r_old = np.empty_like(u)
    aitken = opts.relaxation == "aitken"
    omega = opts.omega0 if aitken else float(opts.relaxation)
    norm = math.inf
    for m in range(1, opts.max_iter + 1):
        residual(u, r)
        norm = scaled_norm(r, u, opts.rtol, opts.atol)
        if not math.isfinite(norm):
            _fail("fixed point", m, norm, r, u, opts, names, where)
        if norm <= 1.0:
            return SolveResult(u, m, m, norm)
        if m == opts.max_iter:
            break
        if aitken and m > 1:
            dr = r - r_old
            denom = float(dr @ dr)
            if denom > 0.0:
                omega = -omega * float(r_old @ dr) / denom
        r_old[:] = r
        u += omega * r
    _fail("fixed point", opts.max_iter, norm, r, u, opts, names, where)


def fd_jacobian(residual: Residual, u: np.ndarray, r: np.ndarray, opts: StrongOptions) -> np.ndarray:
    """Forward-difference Jacobian dr/du at u, with r = residual(u) already known.

    The increment of entry j is fd_rel * max(|u_j|, atol_j / rtol): scaled to the entry's
    own magnitude, never below what the tolerance resolves. An entry that is still exactly
    0 (e.g. a velocity at rest at t0) takes its scale from its residual |r_j| (how much it
    changes over the step), and only if that is 0 too from 1 (absolute increment fd_rel).
    """
    n = u.size
    jac = np.empty((n, n))
    floor = np.broadcast_to(np.asarray(opts.atol, dtype=float) / max(opts.rtol, 1e-300), (n,))
    up = u.copy()
    rp = np.empty_like(r)
    for j in range(n):
        size = max(abs(u[j]), floor[j])
        if size < 1e-250:  # no magnitude known (atol = 0 and u_j = 0)
            size = abs(r[j]) if r[j] != 0.0 else 1.0
        step = opts.fd_rel * size
        up[j] = u[j] + step
        residual(up, rp)
        jac[:, j] = (rp - r) / (up[j] - u[j])
        up[j] = u[j]
    return jac


def newton(residual: Residual, u0: np.ndarray, opts: StrongOptions,
           jacobian: Optional[np.ndarray] = None, names: Optional[Sequence[str]] = None,
           where: str = "") -> SolveResult:
    """Newton on r(u) = 0 from u0 with a finite-difference Jacobian.

    jacobian: a Jacobian to start from (e.g. the previous step's, returned in the result),
    refreshed when an iteration fails to halve the scaled residual or gives non-finite
    values. max_iter counts Newton updates.
    """
    u = np.array(u0, dtype=float)
    n = u.size
    r = np.empty_like(u)
    evaluations = 1
    residual(u, r)
    norm = scaled_norm(r, u, opts.rtol, opts.atol)
    if norm <= 1.0:
        return SolveResult(u, 0, evaluations, norm, jacobian)
    jac = jacobian if (jacobian is not None and opts.reuse_jacobian and jacobian.shape == (n, n)) else None
    fresh = False
    r_new = np.empty_like(r)
    for m in range(1, opts.max_iter + 1):
        if not math.isfinite(norm):
            _fail("newton", m, norm, r, u, opts, names, where)
        if jac is None:
            jac = fd_jacobian(residual, u, r, opts)
            evaluations += n
            fresh = True
        try:
            du = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            if fresh:
                raise NotConverged(f"strong coupling (newton){where}: singular interface Jacobian "
                                   f"(an interface value has no effect on the residual)") from None
            jac = None
            continue
        u_new = u + du
        residual(u_new, r_new)
        evaluations += 1
        norm_new = scaled_norm(r_new, u_new, opts.rtol, opts.atol)
        if not fresh and not (norm_new <= 0.5 * norm):
            # stale Jacobian: refresh at the current point. The FMUs were last stepped
            # with u_new, so re-evaluate u before the finite differences.
            jac = None
            residual(u, r)
            evaluations += 1
            continue
        u, r, r_new = u_new, r_new, r
        norm = norm_new
        if norm <= 1.0:
            return SolveResult(u, m, evaluations, norm, jac)
        fresh = False
        if not opts.reuse_jacobian:
            jac = None
    _fail("newton", opts.max_iter, norm, r, u, opts, names, where)


def solve(residual: Residual, u0: np.ndarray, opts: StrongOptions, jacobian=None,
          names=None, where: str = "") -> SolveResult:
    """Dispatch on opts.method."""
    if opts.method == "newton":
        return newton(residual, u0, opts, jacobian, names, where)
    return fixed_point(residual, u0, opts, names, where)
