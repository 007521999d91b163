"""Benchmark unit: three inputs, three outputs, trivial algebra (cost = the FMI plumbing)."""
from fmukit.slave import Port, UnitSlave


class RingNode(UnitSlave):
    """y_i = a * u_i + b after each step (a, b parameters)."""

    description = "master benchmark unit: 3 in, 3 out"
    PORTS = (
        Port("a", "parameter", "1", "gain", 0.5),
        Port("b", "parameter", "1", "offset", 1.0),
        Port("u1", "input", "1", "input 1", 0.0),
        Port("u2", "input", "1", "input 2", 0.0),
        Port("u3", "input", "1", "input 3", 0.0),
        Port("y1", "output", "1", "output 1", 0.0),
        Port("y2", "output", "1", "output 2", 0.0),
        Port("y3", "output", "1", "output 3", 0.0),
    )

    def initialize(self):
        self.advance(0.0, 0.0)

    def advance(self, t, h):
        a, b = self.a, self.b
        self.y1 = a * self.u1 + b
        self.y2 = a * self.u2 + b
        self.y3 = a * self.u3 + b
