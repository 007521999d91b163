"""Test unit: y(t) = c + s t, with an optional deliberate failure (master tests)."""
from fmukit.slave import Port, UnitSlave


class Ramp(UnitSlave):
    """y = c + s t at every communication point; raises on exit from initialisation if
    fail_init, and in the doStep that starts at
    t >= fail_time when fail_time >= 0 (to test error reporting mid-run)."""

    description = "master test unit: ramp y = c + s t"
    PORTS = (
        Port("c", "parameter", "m/s", "value at t = 0", 1.0),
        Port("s", "parameter", "m/s2", "slope", 0.0),
        Port("fail_time", "parameter", "s", "doStep from t >= fail_time raises (< 0: never)", -1.0),
        Port("fail_init", "parameter", "1", "raise in fmi2ExitInitializationMode", False),
        Port("y", "output", "m/s", "ramp output", 0.0),
    )

    def initialize(self):
        if self.fail_init:
            raise RuntimeError(f"{self.instance_name}: deliberate failure in initialisation")
        self.y = self.c + self.s * self.time_zero

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.time_zero = start_time

    def advance(self, t, h):
        if self.fail_time >= 0.0 and t >= self.fail_time - 1e-9:
            raise RuntimeError(f"ramp: deliberate failure in the step from t = {t:.6g} s")
        self.y = self.c + self.s * (t + h)
