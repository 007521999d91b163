"""Jacobi with an error-controlled communication step (step doubling, with rollback).

The scenario's ``step`` H stays the grid on which results are recorded; inside each
interval [t_k, t_k + H] the algorithm chooses its own communication steps h (at most H,
at least ``min_step``). One attempt from the system state saved at s (fmi2GetFMUstate):

1. one Jacobi step of h: the exchanged Real outputs y1 at s + h;
2. back to the saved state (fmi2SetFMUstate), two Jacobi steps of h/2: y2 at s + h.

For zero-order-hold coupling the local coupling error is O(h^2), so y2 - y1 ~ the local
error of y2 (Richardson: e(h) - e(h/2) = C h^2 (1 - 1/2) = e(h/2)). The scaled error

    err = max_i |y2_i - y1_i| / (atol + rtol * scale_i),

with scale_i the largest |y_i| seen so far in the run (values that pass through zero keep
a meaningful scale), accepts the attempt (the system keeps y2) when err <= 1 and rejects
it otherwise (back to the saved state). Either way the next h is
h * min(GROW, max(SHRINK, SAFETY / sqrt(err))), clipped to [min_step, H]. A step a unit
discards (fmi2Discard) is rejected and halved. At min_step an attempt is accepted whatever
its error (counted in the stats). Every unit must save and restore its state and handle a
variable communication step (checked before anything is instantiated).
"""
from __future__ import annotations

import math
from typing import List

import numpy as np

from master.engine.algorithms.base import Algorithm, AlgorithmError, Option
from master.engine.fmi import FmiCallError
from master.engine.snapshot import Snapshot

SAFETY, GROW, SHRINK = 0.9, 2.0, 0.2


class AdaptiveJacobi(Algorithm):
    """Jacobi with the communication step chosen per step from a step-doubling error
    estimate (see the module doc)."""

    NAME = "adaptive"
    ALIASES = ("jacobi-adaptive",)
    OPTIONS = {
        "rtol": Option(1e-4, "relative tolerance on the exchanged Real outputs [1]"),
        "atol": Option(0.0, "absolute tolerance [SI, for every exchanged output]"),
        "min_step": Option(None, "smallest communication step [s]; default: the scenario's step / 1024"),
    }

    @classmethod
    def check_options(cls, options, context):
        normalized, problems = super().check_options(options, context)
        for key in ("rtol", "atol"):
            value = normalized[key]
            if not (isinstance(value, (int, float)) and not isinstance(value, bool) and value >= 0):
                problems.append((key, f"must be a number >= 0, got {value!r}"))
        if normalized["rtol"] == 0 and normalized["atol"] == 0:
            problems.append(("rtol", "rtol and atol cannot both be zero"))
        low = normalized["min_step"]
        if low is not None and not (isinstance(low, (int, float)) and not isinstance(low, bool) and low > 0):
            problems.append(("min_step", f"must be a step > 0 s, got {low!r}"))
        for name in context.units:
            info = context.infos.get(name)
            if info is None:
                continue
            if not info.can_get_set_state:
                problems.append(("name", f"the adaptive step repeats rejected steps from a saved state, but unit "
                                         f"'{name}' ({info.path.name}) declares canGetAndSetFMUstate=false"))
            if not info.variable_step:
                problems.append(("name", f"the adaptive step varies the communication step, but unit '{name}' "
                                         f"({info.path.name}) declares canHandleVariableCommunicationStepSize=false"))
        return normalized, problems

    def __init__(self, system, options):
        super().__init__(system, options)
        self.rtol, self.atol = float(self.options["rtol"]), float(self.options["atol"])
        system.may_roll_back = True
        self.snapshot = Snapshot(system)
        bank = system.out_real
        self.y1, self.diff, self.scale = np.zeros_like(bank), np.zeros_like(bank), np.zeros_like(bank)
        self.h = 0.0
        self.accepted = self.rejected = self.at_min = 0
        self.steps: List[float] = []

    def initialize(self, t0, h):
        self.H, self.h = h, h
        self.min_step = float(self.options["min_step"] or h / 1024)
        np.abs(self.system.out_real, out=self.scale)

    def _jacobi(self, s: float, h: float) -> None:
        self.system.gather()
        self.system.step_all_in_parallel(s, h)

    def _error(self) -> float:
        """Scaled max |y2 - y1| (the banks hold y2)."""
        bank = self.system.out_real
        np.maximum(self.scale, np.abs(bank), out=self.scale)
        np.subtract(bank, self.y1, out=self.diff)
        np.abs(self.diff, out=self.diff)
        return float(np.max(self.diff / (self.atol + self.rtol * self.scale + 1e-300)))

    def _attempt(self, s: float, h: float) -> float:
        """One step-doubling attempt from the saved state; its scaled error (inf: discarded)."""
        try:
            self._jacobi(s, h)
            np.copyto(self.y1, self.system.out_real)
            self.snapshot.restore()
            self._jacobi(s, 0.5 * h)
            self._jacobi(s + 0.5 * h, 0.5 * h)
        except FmiCallError as exc:
            if exc.status != 2 or exc.function != "fmi2DoStep":
                raise
            return math.inf
        return self._error()

    def step(self, k, t, H):
        end, s = t + H, t
        while end - s > 1e-12 * H:
            h = min(self.h, end - s)
            if end - s - h < 0.01 * h:
                h = end - s  # no sliver of a step before the grid point
            self.snapshot.save()
            err = self._attempt(s, h)
            at_min = h <= self.min_step * (1 + 1e-12)
            if err <= 1.0 or (at_min and math.isfinite(err)):
                self.accepted += 1
                self.at_min += err > 1.0
                self.steps.append(h)
                s += h
            else:
                self.rejected += 1
                self.snapshot.restore()
                if at_min:
                    raise AlgorithmError(f"adaptive step: a unit discards even the smallest step "
                                         f"{self.min_step:g} s at t = {s:.9g} s")
            factor = GROW if err == 0 else SAFETY / math.sqrt(err) if math.isfinite(err) else 0.5
            self.h = min(H, max(self.min_step, h * min(GROW, max(SHRINK, factor))))

    def finish(self):
        self.snapshot.free()

    def stats(self):
        steps = np.array(self.steps) if self.steps else np.zeros(1)
        return {"accepted_steps": self.accepted, "rejected_steps": self.rejected,
                "accepted_at_min_step": self.at_min, "step_min": float(steps.min()),
                "step_max": float(steps.max()), "step_mean": float(steps.mean()),
                "rtol": self.rtol, "atol": self.atol}
