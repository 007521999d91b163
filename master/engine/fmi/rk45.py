"""An explicit integrator for model-exchange units (``solver: rk45``): the adaptive
Runge-Kutta pair of Dormand and Prince, order 5 with an embedded order 4 for the error
estimate (the coefficients of Hairer, Norsett and Wanner, Solving ODEs I, Table II.5.2, as
scipy's RK45), first same as last, with its continuous extension of order 4 for locating
state events.

It offers what :class:`master.engine.fmi.me.Integration` uses of fmpy's CVodeSolver: the
same callbacks over (pointer, length) of the concatenated states, derivatives and event
indicators; :meth:`step` towards a target time, returning at the first zero crossing of an
event indicator; :meth:`reset` after an event or a restart.

* Error control: a step is accepted when the RMS norm of the embedded error, each state
  scaled by ``atol_i + rtol max(|y_i|, |y_new,i|)``, is at most 1; the next step is
  h 0.9 norm^(-1/5), within 0.2 h and 10 h. The first step is Hairer's estimate
  (II.4, from the derivatives at the start and one Euler step).
* The integration never steps past the target (the last step is shortened to end on it),
  so the model is never evaluated beyond a time event the master integrates towards.
* State events: the indicators are evaluated after every accepted step; a sign change
  (or a zero reached from a non-zero value) is located on the continuous extension by
  bisection to within :data:`ROOT_TIME_EPS` relative, and the
  integration stops on the side of the crossing where the sign has changed (the model
  in event mode sees its indicator crossed), with the states of the continuous
  extension there.

No Jacobian: a stiff system needs many small steps (the step is bounded by stability,
not accuracy); CVODE (BDF) is the choice there.
"""
from __future__ import annotations

import ctypes
from typing import Callable, Optional, Tuple

import numpy as np

# Dormand-Prince 5(4): nodes, stage matrix, weights of order 5, error weights (b5 - b4)
C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])
#: the continuous extension: y(t + theta h) = y + h K^T P [theta, theta^2, theta^3, theta^4]
P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
#: a state event's time is located to this relative width of its bracket
ROOT_TIME_EPS = 1e-13
#: a step below this relative size of the time cannot advance it: the integration fails
MIN_STEP_EPS = 1e-14

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def _pointer(a: np.ndarray):
    return a.ctypes.data_as(_DOUBLE_P)


class DormandPrinceSolver:
    """Dormand-Prince 5(4) over a model's callbacks (module doc). The absolute tolerance
    of state i is ``absoluteTolerance`` times its nominal (None: ``relativeTolerance``
    times it), as the master's CVODE has it."""

    def __init__(self, nx: int, nz: int, get_x: Callable, set_x: Callable, get_dx: Callable, get_z: Callable,
                 get_nominals: Callable, set_time: Callable, startTime: float, relativeTolerance: float,
                 absoluteTolerance: Optional[float] = None, maxNumSteps: int = 100_000):
        self.nx, self.nz = nx, nz
        self.get_x, self.set_x, self.get_dx, self.get_z = get_x, set_x, get_dx, get_z
        self.get_nominals, self.set_time = get_nominals, set_time
        self.rtol, self.max_steps = float(relativeTolerance), int(maxNumSteps)
        n = max(nx, 1)
        self.y, self.y_new, self.y_err = np.zeros(n), np.zeros(n), np.zeros(n)
        self.K = np.zeros((7, n))
        self.z, self.z_new = np.zeros(max(nz, 1)), np.zeros(max(nz, 1))
        self.atol = np.empty(n)
        self.atol_factor = self.rtol if absoluteTolerance is None else float(absoluteTolerance)
        self.t = float(startTime)
        self.h: Optional[float] = None
        #: accepted and rejected steps, derivative evaluations (what a benchmark compares)
        self.stats = {"steps": 0, "rejected": 0, "evaluations": 0}
        self.reset(startTime)

    # -- the model ------------------------------------------------------------------------
    def _f(self, t: float, y: np.ndarray, out: np.ndarray) -> None:
        self.set_time(t)
        if self.nx:
            self.set_x(_pointer(y), self.nx)
            self.get_dx(_pointer(out), self.nx)
        else:
            out[:] = 0.0
        self.stats["evaluations"] += 1

    def _indicators(self, t: float, y: np.ndarray, out: np.ndarray) -> None:
        self.set_time(t)
        if self.nx:
            self.set_x(_pointer(y), self.nx)
        self.get_z(_pointer(out), self.nz)

    def reset(self, time: float) -> None:
        """Start again at ``time`` from the model's current states (after an event)."""
        self.t = float(time)
        if self.nx:
            self.get_x(_pointer(self.y), self.nx)
        if self.nx:
            self.get_nominals(_pointer(self.atol), self.nx)
            self.atol *= self.atol_factor
        else:
            self.atol[:] = 1.0
        self._f(self.t, self.y, self.K[0])
        if self.nz:
            self._indicators(self.t, self.y, self.z)
        self.h = None

    def _scale(self, y0, y1):
        return self.atol + self.rtol * np.maximum(np.abs(y0), np.abs(y1))

    def _initial_step(self, direction_end: float) -> float:
        """Hairer's starting step (Solving ODEs I, II.4)."""
        f0, y0 = self.K[0], self.y
        scale = self._scale(y0, y0)
        d0, d1 = np.sqrt(np.mean((y0 / scale) ** 2)), np.sqrt(np.mean((f0 / scale) ** 2))
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, direction_end - self.t)
        f1 = np.empty_like(f0)
        self._f(self.t + h0, y0 + h0 * f0, f1)
        d2 = np.sqrt(np.mean(((f1 - f0) / scale) ** 2)) / h0
        h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** (1 / 5)
        return min(100 * h0, h1, direction_end - self.t)

    # -- one try of a step ---------------------------------------------------------------------
    def _try(self, h: float) -> float:
        """Stages over h from (t, y): y_new, K[1..6]; returns the error norm."""
        K, y, t = self.K, self.y, self.t
        for s in range(1, 6):
            self._f(t + C[s] * h, y + h * (A[s, :s] @ K[:s]), K[s])
        np.copyto(self.y_new, y + h * (B @ K[:6]))
        self._f(t + h, self.y_new, K[6])
        np.copyto(self.y_err, h * (E @ K))
        scale = self._scale(y, self.y_new)
        return float(np.sqrt(np.mean((self.y_err / scale) ** 2))) if self.nx else 0.0

    def _dense(self, h: float, theta: float) -> np.ndarray:
        powers = np.array([theta, theta ** 2, theta ** 3, theta ** 4])
        return self.y + h * (self.K.T @ (P @ powers))

    # -- the master's call --------------------------------------------------------------------
    def step(self, t: float, tNext: float) -> Tuple[bool, np.ndarray, float]:
        """Integrate from the current time towards tNext: (state event found, indicators
        that crossed, time reached); the model is left at the time reached."""
        if self.h is None:
            self.h = self._initial_step(tNext)
        roots = np.zeros(self.nz, dtype=np.int32)
        for _ in range(self.max_steps):
            if self.t >= tNext:
                break
            h = min(self.h, tNext - self.t)
            if h <= MIN_STEP_EPS * max(1.0, abs(self.t)):
                raise RuntimeError(f"Dormand-Prince step {h:.3g} s too small at t = {self.t:.9g} s")
            norm = self._try(h)
            factor = MAX_FACTOR if norm == 0.0 else min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * norm ** -0.2))
            if norm > 1.0:
                self.stats["rejected"] += 1
                self.h = h * min(1.0, factor)
                continue
            self.stats["steps"] += 1
            end = tNext if h == tNext - self.t else self.t + h
            if self.nz:
                found = self._state_event(h, end, roots)
                if found is not None:
                    return True, roots, found
            self.t = end
            np.copyto(self.y, self.y_new)
            self.K[0] = self.K[6]
            if h < self.h:  # shortened to end on the target: keep the proposal unless the error asks less
                self.h = min(self.h, h * factor)
            else:
                self.h = h * factor
        else:
            raise RuntimeError(f"Dormand-Prince: more than {self.max_steps} steps towards t = {tNext:.9g} s "
                               f"(at t = {self.t:.9g} s)")
        self._leave(self.t, self.y)
        return False, roots, self.t

    def _leave(self, t: float, y: np.ndarray) -> None:
        self.set_time(t)
        if self.nx:
            self.set_x(_pointer(y), self.nx)

    def _state_event(self, h: float, end: float, roots: np.ndarray) -> Optional[float]:
        """After an accepted step to ``end``: the time of the first indicator crossing in
        it (the model left there, on the crossed side, the integrator restarted), or None."""
        z0 = self.z.copy()
        self._indicators(end, self.y_new, self.z_new)
        crossed = _crossed(z0, self.z_new)
        if not crossed.any():
            np.copyto(self.z, self.z_new)
            return None
        lo, hi, z_lo, z_hi = 0.0, 1.0, z0, self.z_new.copy()
        y_at = self.y_new.copy()
        width = ROOT_TIME_EPS * max(1.0, abs(end)) / h
        z_mid = np.empty_like(self.z)
        while hi - lo > width:  # bisection on the continuous extension: the first crossing in [lo, hi]
            theta = 0.5 * (lo + hi)
            y_mid = self._dense(h, theta)
            self._indicators(self.t + theta * h, y_mid, z_mid)
            first = _crossed(z_lo, z_mid)
            if first.any():
                hi, z_hi, y_at, crossed = theta, z_mid.copy(), y_mid, first
            else:
                lo, z_lo = theta, z_mid.copy()
        roots[:] = crossed.astype(np.int32)
        t_event = self.t + hi * h if hi < 1.0 else end
        self._leave(t_event, y_at)
        self.t = t_event
        np.copyto(self.y, y_at)
        np.copyto(self.z, z_hi)
        return t_event


def _crossed(z0: np.ndarray, z1: np.ndarray) -> np.ndarray:
    """Indicators that changed sign from z0 to z1, or reached 0 from a non-zero value."""
    return ((z0 > 0) & (z1 <= 0)) | ((z0 < 0) & (z1 >= 0))
