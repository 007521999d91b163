"""An algebraic loop swept by the propagation (master.engine.algorithms.propagation) that
reaches its fixed point to rounding: its outputs then alternate between two values in
their last digits (an output computed as a small difference of large terms, as the
coupling's torque, flips with its input's last bit). Such a two-cycle within 1e-9
relative is converged; a wider one is still an unconverged loop."""
from __future__ import annotations

import numpy as np
import pytest

from master.engine.algorithms import propagation as prop
from master.engine.algorithms.base import AlgorithmError


class AlternatingLoop:
    """The few system calls a propagation makes; the one output alternates between 1 and
    1 + amplitude at every read."""

    def __init__(self, amplitude: float):
        self.amplitude, self.reads = amplitude, 0
        self.out_bank = {"real": np.array([1.0]), "int": np.zeros(0, dtype=np.int32), "bool": np.zeros(0, dtype=bool)}

    def unit(self, name):
        return name

    def gather_unit(self, unit):
        pass

    def set_inputs(self, unit, t):
        pass

    def get_outputs(self, unit, t):
        self.reads += 1
        self.out_bank["real"][0] = 1.0 + (self.amplitude if self.reads % 2 else 0.0)


def _run(system):
    plan = prop.Plan(visits=(prop.Visit(("a",), loop=True),), final_sets=())  # a unit feeding itself
    propagation = prop.Propagation(system, plan)
    propagation.run(0.0)
    return propagation


def test_a_two_cycle_at_rounding_level_is_converged():
    system = AlternatingLoop(1e-11)  # above LOOP_RTOL, below LOOP_CYCLE_RTOL
    assert _run(system).sweeps["a"] == 3   # the third sweep repeats the first's outputs


def test_a_wider_two_cycle_is_not_converged():
    with pytest.raises(AlgorithmError, match="did not converge"):
        _run(AlternatingLoop(1e-6))
