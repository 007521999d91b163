"""Test-only FMU adapter: one mass of :mod:`two_mass`, integrated exactly per step.

Inputs x_other, v_other (the other mass, held over the step); outputs its own x, v (states:
no direct feedthrough). The step matrices are cached per step size as plain attributes,
so UnitSlave's whole-instance state save covers them.
"""
import numpy as np

from two_mass import held_step, mass_matrices
from fmukit.slave import Port, UnitSlave

# spring and damper rates are not among the Endo AM units: the ports declare them
N_PER_M = {"kg": 1, "s": -2}
N_S_PER_M = {"kg": 1, "s": -1}


class Mass(UnitSlave):
    description = "test mass on a spring to ground, coupled to another mass by spring and damper"
    PORTS = (
        Port("x_other", "input", "m", "position of the other mass", 0.0),
        Port("v_other", "input", "m/s", "velocity of the other mass", 0.0),
        Port("m", "parameter", "kg", "mass", 1.0),
        Port("k", "parameter", "N/m", "spring to ground", 1.0, N_PER_M),
        Port("c", "parameter", "N.s/m", "damper to ground", 0.0, N_S_PER_M),
        Port("kc", "parameter", "N/m", "coupling spring", 1.0, N_PER_M),
        Port("dc", "parameter", "N.s/m", "coupling damper", 0.0, N_S_PER_M),
        Port("x0", "parameter", "m", "initial position", 0.0),
        Port("v0", "parameter", "m/s", "initial velocity", 0.0),
        Port("x", "output", "m", "position", 0.0),
        Port("v", "output", "m/s", "velocity", 0.0),
    )

    def initialize(self):
        self.a, self.b = mass_matrices(self.m, self.k, self.c, self.kc, self.dc)
        self.z = np.array([self.x0, self.v0])
        self.cached_h = None
        self.x, self.v = float(self.z[0]), float(self.z[1])

    def advance(self, t, h):
        if h != self.cached_h:
            self.phi, self.gamma = held_step(self.a, self.b, h)
            self.cached_h = h
        self.z = self.phi @ self.z + self.gamma @ np.array([self.x_other, self.v_other])
        self.x, self.v = float(self.z[0]), float(self.z[1])
