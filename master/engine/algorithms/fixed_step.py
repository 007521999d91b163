"""Fixed-step weak coupling: Jacobi and Gauss-Seidel (zero-order hold of the exchanged values)."""
from __future__ import annotations

from master.engine.algorithms.base import Algorithm, Option, check_order


class Jacobi(Algorithm):
    """Fixed-step Jacobi: every unit gets the outputs of t_k, all step in parallel.

    u_k = y_k (zero-order hold); so a unit sees another's output with one step of delay
    relative to Gauss-Seidel.
    """

    NAME = "jacobi"
    ALIASES = ("parallel",)
    ANY_STEP = True

    def step(self, k, t, h):
        self.system.gather()
        self.system.step_all_in_parallel(t, h)


class GaussSeidel(Algorithm):
    """Fixed-step Gauss-Seidel: units step one after another in ``order``; each takes the
    outputs already advanced to t_{k+1} by the units before it (no delay along the order),
    and the t_k outputs of the units after it.
    """

    NAME = "gauss-seidel"
    ALIASES = ("gauss_seidel", "gs", "sequential")
    ANY_STEP = True
    OPTIONS = {"order": Option(None, "unit names in stepping order; default: the dependency "
                                     "(topological) order of the connections, loops broken in "
                                     "scenario order")}

    @classmethod
    def check_options(cls, options, context):
        normalized, problems = super().check_options(options, context)
        normalized["order"], more = check_order(normalized.get("order"), context)
        return normalized, problems + more

    def __init__(self, system, options):
        super().__init__(system, options)
        self.ordered = [system.unit(name) for name in self.options["order"]]

    def step(self, k, t, h):
        self.system.step_in_order(self.ordered, t, h)
