"""Strong (iterative) coupling: solvers for the interface equation u = Y(u) of one step.

Within a communication step [t_k, t_k + h] every FMU is rolled back to its saved state
(fmi2SetFMUstate), given the interface values u, stepped, and its outputs read: that is
Y(u). The step is accepted when the exchanged values agree, ``residual(u) = Y(u) - u``
~ 0. The solvers here only see the callable ``residual(u, out) -> out`` on float
vectors; the master supplies it (see ``master.algorithms``).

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
from typing import Callable, List, Optional, Sequence, Union

import numpy as np

Residual = Callable[[np.ndarray, np.ndarray], np.ndarray]
METHODS = ("fixed_point", "newton")


class NotConverged(RuntimeError):
    """Strong coupling did not reach the tolerance within max_iter iterations."""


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
            raise ValueError(f"strong coupling: method must be one of {METHODS}, got {self.method!r}")
        if not (self.rtol >= 0 and np.all(np.asarray(self.atol) >= 0)):
            raise ValueError(f"strong coupling: rtol [1] and atol must be >= 0, got {self.rtol}, {self.atol}")
        if not np.any(np.asarray(self.atol) > 0) and self.rtol == 0:
            raise ValueError("strong coupling: rtol and atol cannot both be zero")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ValueError(f"strong coupling: max_iter must be an integer >= 1, got {self.max_iter!r}")
        if isinstance(self.relaxation, str):
            if self.relaxation != "aitken":
                raise ValueError(f"strong coupling: relaxation must be a number in (0, 1] or 'aitken', "
                                 f"got {self.relaxation!r}")
        elif not (0 < float(self.relaxation) <= 1):
            raise ValueError(f"strong coupling: relaxation must be in (0, 1], got {self.relaxation}")
        if not (0 < self.omega0 <= 1):
            raise ValueError(f"strong coupling: omega0 must be in (0, 1], got {self.omega0}")
        if not (0 < self.fd_rel < 1e-2):
            raise ValueError(f"strong coupling: fd_rel [1] must be in (0, 1e-2), got {self.fd_rel}")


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


# =========================================================================================
# The strong-coupling master algorithm (registered in master.algorithms.REGISTRY)
# =========================================================================================
from master.algorithms import Algorithm, Option, register  # noqa: E402  (after the pure part)
from master.extrapolation import Extrapolator  # noqa: E402

INPUT_MODES = ("interpolated", "end", "start")


@register
class StrongCoupling(Algorithm):
    """Iterative coupling with rollback: each step is repeated until the exchanged values agree.

    Units with no connected input (sources, e.g. the path) step once per macro step and
    need no state handling. Every other unit's state is saved at t_k (fmi2GetFMUstate);
    the unknowns are those units' connected Real outputs at t_{k+1}, v. One evaluation of
    Y(v): restore every such unit (fmi2SetFMUstate), set its inputs from v, doStep, read
    its outputs. The solver (fixed point or Newton, see module doc) drives Y(v) - v to 0.

    Inputs over the step (``inputs``, per connection overridable in ``connections``):

    * ``interpolated`` (default): the input is linear between its value at t_k and the
      iterated value at t_{k+1}. Our FMUs hold inputs constant (canInterpolateInputs
      false), so the master holds the mean of that line, (u_k + u_{k+1}) / 2: this equals
      the integral of the linear input over the step, so for an input that is integrated
      the coupling is second order (trapezoidal-like), O(h^3) per step.
    * ``end``: the input is held at its t_{k+1} value (implicit, first order for
      integrated inputs). This is what an input with DIRECT FEEDTHROUGH needs: the FMU's
      output at t_{k+1} is then computed from the input at t_{k+1}, so an algebraic loop
      (the wrist spring against tau_dis) is solved exactly at every communication point.
      A mean-held feedthrough input would make that output lag by h/2 (first order).
    * ``start``: the input keeps its exchanged t_k value (not iterated): for inputs the
      FMU extrapolates itself from the step start (the arm's commands with their rates).

    Only Real connections are iterated; Integer/Boolean ones follow the last evaluation.
    """

    NAME = "strong"
    ALIASES = ("strong-coupling", "iterative")
    OPTIONS = {
        "method": Option("newton", "fixed_point | newton"),
        "rtol": Option(1e-8, "relative tolerance on every exchanged value [1]"),
        "atol": Option(0.0, "absolute tolerance [SI]; the effective one per value is "
                            "atol + rtol * (largest |value| seen so far)"),
        "max_iter": Option(50, "iterations allowed per step before the run fails"),
        "relaxation": Option("aitken", "fixed_point only: omega in (0, 1] or 'aitken'"),
        "inputs": Option("interpolated", "interpolated | end | start (see the class doc)"),
        "connections": Option({}, "per-connection override keyed by the input 'unit.variable' "
                                  "(glob patterns allowed, later keys win): {inputs: interpolated|end|start}"),
        "predictor": Option(1, "order 0..2 of the extrapolation that gives the first guess "
                               "of the t_{k+1} values"),
        "reuse_jacobian": Option(True, "newton only: keep the finite-difference Jacobian "
                                       "across steps until convergence slows"),
    }

    @classmethod
    def check_options(cls, options, context):
        normalized, problems = super().check_options(options, context)
        try:
            StrongOptions(method=normalized["method"], rtol=float(normalized["rtol"]),
                          atol=max(float(normalized["atol"]), 1e-300), max_iter=normalized["max_iter"],
                          relaxation=normalized["relaxation"], reuse_jacobian=bool(normalized["reuse_jacobian"]))
        except (ValueError, TypeError) as exc:
            text = str(exc)
            key = next((k for k in ("method", "rtol", "atol", "max_iter", "relaxation") if k in text), "method")
            problems.append((key, text.replace("strong coupling: ", "")))
        if normalized["inputs"] not in INPUT_MODES:
            problems.append(("inputs", f"must be one of {INPUT_MODES}, got {normalized['inputs']!r}"))
        p = normalized["predictor"]
        if not (isinstance(p, int) and not isinstance(p, bool) and 0 <= p <= 2):
            problems.append(("predictor", f"must be an integer 0..2, got {p!r}"))
        from master.extrapolation import connection_overrides

        def check_entry(key, entry):
            return [] if entry.get("inputs") in INPUT_MODES else [
                (f"{key}inputs", f"must be one of {', '.join(INPUT_MODES)}, got {entry.get('inputs')!r}")]
        clean, more = connection_overrides(normalized.get("connections") or {}, context.connections,
                                           ("inputs",), check_entry)
        normalized["connections"] = clean
        problems += more
        # rollback needs fmi2GetFMUstate/fmi2SetFMUstate in every unit that is iterated
        fed = {c.dst_unit for c in context.connections}
        for name in context.units:
            info = context.infos.get(name)
            if name in fed and info is not None and not info.can_get_set_state:
                problems.append(("name", f"strong coupling repeats steps from a saved state, but unit "
                                         f"'{name}' ({info.path.name}) declares canGetAndSetFMUstate=false "
                                         f"(no fmi2GetFMUstate/fmi2SetFMUstate); use jacobi or gauss-seidel"))
        return normalized, problems

    def __init__(self, system, options):
        super().__init__(system, options)
        o = self.options
        self.opts = StrongOptions(method=o["method"], rtol=float(o["rtol"]),
                                  atol=max(float(o["atol"]), 1e-300), max_iter=int(o["max_iter"]),
                                  relaxation=o["relaxation"], reuse_jacobian=bool(o["reuse_jacobian"]))
        fed = {s.connection.dst_unit for s in system.connections}
        self.sources = [u for u in system.units if u.name not in fed]
        self.iterated = [u for u in system.units if u.name in fed]
        # unknowns: connected Real outputs of the iterated units (contiguous per unit)
        idx = []
        for u in self.iterated:
            if "real" in u.out_range:
                a, b = u.out_range["real"]
                idx.extend(range(a, b))
        self.v_idx = np.array(idx, dtype=np.intp)
        self.names = [f"{u.name}.{var}" for u in self.iterated for var, (kind, _) in u.outputs.items()
                      if kind == "real"]
        n_in = len([s for s in system.connections if s.kind == "real"])
        self.inputs = system.in_real[:n_in]
        self.start_inputs = np.zeros(n_in)
        from master.extrapolation import per_connection
        _, values = per_connection(system, o, ("inputs",))
        modes = np.array(values["inputs"], dtype=object).reshape(n_in)
        self.interp_idx = np.flatnonzero(modes == "interpolated").astype(np.intp)
        self.start_idx = np.flatnonzero(modes == "start").astype(np.intp)
        self.buf_s = np.zeros(self.start_idx.size)
        self.buf_a = np.zeros(self.interp_idx.size)
        self.buf_b = np.zeros(self.interp_idx.size)
        self.scale = np.zeros(self.v_idx.size)
        self.atol = np.zeros(self.v_idx.size)
        self.v_now = np.zeros(self.v_idx.size)
        self.guess = np.zeros(self.v_idx.size)
        self.predictor = Extrapolator(self.v_idx.size, int(o["predictor"]), "end")
        self.states = [None] * len(self.iterated)
        self.jacobian = None
        self.t = 0.0
        self.h = 0.0
        self.iterations: List[int] = []
        self.evaluations = 0

    def initialize(self, t0, h):
        self.predictor.reset()
        np.abs(np.take(self.system.out_real, self.v_idx), out=self.scale)

    def _residual(self, v, r):
        """Y(v) - v: roll back, set inputs from v, step, read (see the class doc)."""
        system, t, h = self.system, self.t, self.h
        out = system.out_real
        np.put(out, self.v_idx, v)
        system.gather()
        if self.interp_idx.size:
            np.take(self.inputs, self.interp_idx, out=self.buf_a)
            np.take(self.start_inputs, self.interp_idx, out=self.buf_b)
            np.add(self.buf_a, self.buf_b, out=self.buf_a)
            np.multiply(self.buf_a, 0.5, out=self.buf_a)
            np.put(self.inputs, self.interp_idx, self.buf_a)
        if self.start_idx.size:
            np.take(self.start_inputs, self.start_idx, out=self.buf_s)
            np.put(self.inputs, self.start_idx, self.buf_s)
        for u, state in zip(self.iterated, self.states):
            u.inst.set_state(state)
            system.set_inputs(u, t)
            system.step_unit(u, t, h, no_prior_state=False)
            system.get_outputs(u, t + h)
        np.take(out, self.v_idx, out=r)
        np.subtract(r, v, out=r)
        self.evaluations += 1
        return r

    def step(self, k, t, h):
        system = self.system
        self.t, self.h = t, h
        system.gather()  # inputs at t_k (y_k), the start of the interpolation line
        np.copyto(self.start_inputs, self.inputs)
        np.take(system.out_real, self.v_idx, out=self.v_now)
        np.maximum(self.scale, np.abs(self.v_now), out=self.scale)
        self.predictor.push(self.v_now)
        self.predictor.predict(self.guess)
        for i, u in enumerate(self.iterated):
            if self.states[i] is not None:
                u.inst.free_state(self.states[i])
            self.states[i] = u.inst.get_state()
        for u in self.sources:  # no inputs: their t_{k+1} outputs do not depend on v
            system.step_unit(u, t, h)
            system.get_outputs(u, t + h)
        np.multiply(self.scale, self.opts.rtol, out=self.atol)
        self.atol += self.opts.atol
        opts = self.opts if self.v_idx.size == 0 else _with_atol(self.opts, self.atol)
        if self.v_idx.size == 0:
            self.iterations.append(0)
            return
        where = f" at t = {t:.9g} s (step {k}, h = {h:g} s)"
        result = solve(self._residual, self.guess, opts, self.jacobian, self.names, where)
        self.jacobian = result.jacobian
        self.iterations.append(result.iterations)
        # the solver's last evaluation was at the accepted v: banks and FMUs hold t_{k+1}

    def finish(self):
        for u, state in zip(self.iterated, self.states):
            if state is not None and u.inst.component is not None:
                try:
                    u.inst.free_state(state)
                except Exception:  # freeing must not hide the run's own outcome
                    pass
        self.states = [None] * len(self.iterated)

    def stats(self):
        it = np.array(self.iterations) if self.iterations else np.zeros(1)
        return {"method": self.opts.method, "inputs": self.options["inputs"],
                "iterated_units": [u.name for u in self.iterated],
                "unknowns": len(self.names),
                "iterations_per_step_mean": float(it.mean()), "iterations_per_step_max": int(it.max()),
                "residual_evaluations": self.evaluations,
                "evaluations_per_step_mean": self.evaluations / max(len(self.iterations), 1)}


def _with_atol(opts: StrongOptions, atol: np.ndarray) -> StrongOptions:
    """opts with a per-entry absolute tolerance (validated once in __init__, so bypass checks)."""
    new = object.__new__(StrongOptions)
    new.__dict__.update(opts.__dict__)
    object.__setattr__(new, "atol", atol)
    return new
