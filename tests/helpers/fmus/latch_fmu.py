"""Test unit: latches its input at initialisation, y = u(t0) forever (master init-order test)."""
from fmukit.slave import Port, UnitSlave


class Latch(UnitSlave):
    """y = the value of u when fmi2ExitInitializationMode was called."""

    description = "master test unit: y = u at the end of initialisation"
    PORTS = (
        Port("u", "input", "m/s", "input latched at initialisation", 0.0),
        Port("y", "output", "m/s", "latched value", 0.0),
    )

    def initialize(self):
        self.y = self.u

    def advance(self, t, h):
        pass
