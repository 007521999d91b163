"""FMU adapter of the sensor unit: copies values in and out of ``units.sensor``.

Three channels: the pressure chosen by ``pressure_source`` (input ``P_2`` or ``P_r``) and
the wrist angles ``theta8``, ``theta9`` (read them or leave them unconnected). Alone with
its defaults it sees the instrument at rest (0 Pa) and the wrist at the path's start angles,
and outputs them (an ideal sensor: 1 ms lag, no noise, no quantisation).

No direct feedthrough: the outputs change only in fmi2DoStep (a sample at the end of the
step), never on fmi2SetReal, so a sensor in a feedback loop breaks any algebraic loop.
"""
from typing import Dict, Tuple


from fmukit.slave import Port
from units.extruder import START_OUTPUTS, START_STATE
from units.adapter_base import EndoAmUnit
from units.path import START_COMMAND
from units.sensor import SENSOR, Sensor, parameters_from_ports

_THETA8, _THETA9 = START_COMMAND[7], START_COMMAND[8]


class SensorUnit(EndoAmUnit):
    """Pressure and wrist-angle sensor: lag, sample and hold, Gaussian noise, quantisation."""

    description = ("Endo AM sensor: a pressure (P_2 or P_r) and the wrist angles theta8, theta9 through a "
                   "first-order lag, sample and hold, seeded Gaussian noise and quantisation")
    PORTS = (
        Port("P_2", "input", "Pa", "channel gauge pressure at the nozzle 1 / nozzle 2 junction", START_OUTPUTS["P_2"]),
        Port("P_r", "input", "Pa", "reservoir gauge pressure", START_STATE["P_r"]),
        Port("theta8", "input", "rad", "wrist joint 8 angle", _THETA8),
        Port("theta9", "input", "rad", "wrist joint 9 angle", _THETA9),
        Port("pressure_source", "parameter", "1", "which pressure is measured: 'P_2' (channel) or 'P_r' "
             "(reservoir)", SENSOR.pressure_source),
        Port("pressure_lag", "parameter", "s", "pressure transducer time constant (0 = none)", SENSOR.pressure.lag),
        Port("pressure_noise", "parameter", "Pa", "standard deviation of the pressure noise", SENSOR.pressure.noise),
        Port("pressure_quantum", "parameter", "Pa", "pressure quantisation step (0 = none)", SENSOR.pressure.quantum),
        Port("angle_lag", "parameter", "s", "joint angle sensor time constant (0 = none)", SENSOR.angle.lag),
        Port("angle_noise", "parameter", "rad", "standard deviation of the angle noise", SENSOR.angle.noise),
        Port("angle_quantum", "parameter", "rad", "angle quantisation step (0 = none)", SENSOR.angle.quantum),
        Port("sample_period", "parameter", "s", "sample period (0 = every communication step)",
             SENSOR.sample_period),
        Port("seed", "parameter", "1", "seed of the noise generators", SENSOR.seed),
        Port("P_meas", "output", "Pa", "measured pressure", 0.0),
        Port("theta8_meas", "output", "rad", "measured wrist joint 8 angle", _THETA8),
        Port("theta9_meas", "output", "rad", "measured wrist joint 9 angle", _THETA9),
    )
    #: outputs change in fmi2DoStep only
    FEEDTHROUGH: Dict[str, Tuple[str, ...]] = {}

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        super().setup_experiment(start_time, stop_time, tolerance)
        self._t0 = start_time

    def initialize(self):
        params = parameters_from_ports(self.parameter_values())
        self._source = params.pressure_source
        self._sensor = Sensor((params.pressure, params.angle, params.angle), self._inputs(),
                              t0=getattr(self, "_t0", 0.0), sample_period=params.sample_period, seed=params.seed)
        self._publish()

    def _inputs(self):
        return (self.P_2 if self._source == "P_2" else self.P_r, self.theta8, self.theta9)

    def advance(self, t, h):
        self._sensor.step(t, h, self._inputs())
        self._publish()

    def _publish(self):
        self.P_meas, self.theta8_meas, self.theta9_meas = self._sensor.outputs
