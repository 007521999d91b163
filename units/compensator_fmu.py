"""FMU adapter of the wrist compensator: copies values in and out of ``units.compensator``.

It sits between the path and the arm: the path's theta8/theta9 commands and rates come in
as the desired angles (``theta8_des``, ``theta8_dot_des``, ...), the corrected commands and
their rates go out to the arm (``theta8_cmd``, ``theta8_dot_cmd``, ...). Alone with its
defaults it sees the path's start angles and the instrument at rest (0 Pa), so its commands
are the desired angles.

Like the coupling, it computes its outputs from the inputs held over the step, in
fmi2DoStep (and at initialisation), never on fmi2SetReal: no direct feedthrough.
"""
from typing import Dict, Tuple


from fmukit.slave import Port
from units.compensator import (COMPENSATOR, PressureEstimate, feedforward_command, feedforward_rate,
                               parameters_from_ports, reached_angle)
from units.coupling import bend_bracket
from units.extruder import START_OUTPUTS
from units.adapter_base import EndoAmUnit
from units.path import START_COMMAND

_START = {8: START_COMMAND[7], 9: START_COMMAND[8]}
_JOINTS = (8, 9)


def _ports():
    c = COMPENSATOR
    ports = []
    for j in _JOINTS:
        ports += [Port(f"theta{j}_des", "input", "rad", f"desired theta{j} (the path's command)", _START[j]),
                  Port(f"theta{j}_dot_des", "input", "rad/s", f"rate of the desired theta{j}", 0.0),
                  Port(f"theta{j}_meas", "input", "rad", f"measured theta{j} (used with feedback_gain > 0)",
                       _START[j])]
    ports += [
        Port("P_meas", "input", "Pa", "measured channel pressure (a sensor unit)", START_OUTPUTS["P_2"]),
        Port("R_hat", "parameter", "m", "estimated fluid channel radius R", c.radius),
        Port("L_hat", "parameter", "m", "estimated bent channel length L", c.length),
        Port("K_hat", "parameter", "N.m/rad", "estimated wrist spring constant K", c.stiffness),
        Port("pressure_scale", "parameter", "1", "P_hat = pressure_scale * P_meas", c.pressure_scale),
        Port("feedforward", "parameter", "1", "apply the feedforward correction", c.feedforward),
        Port("pressure_filter", "parameter", "s", "low-pass time constant of P_meas (0 = none)", c.pressure_filter),
        Port("feedback_gain", "parameter", "1/s", "integral gain on theta_des - theta_meas (0 = off)",
             c.feedback_gain),
        Port("feedback_limit", "parameter", "rad", "bound of the integral correction", c.feedback_limit),
    ]
    for j in _JOINTS:
        ports += [Port(f"theta{j}_cmd", "output", "rad", f"corrected theta{j} command", _START[j]),
                  Port(f"theta{j}_dot_cmd", "output", "rad/s", f"rate of the corrected theta{j} command", 0.0),
                  Port(f"theta{j}_pred", "output", "rad", f"theta{j} the model predicts for the command", _START[j]),
                  Port(f"tau_hat{j}", "output", "N.m", f"predicted disturbance torque on theta{j}", 0.0)]
    ports += [Port("P_hat", "output", "Pa", "pressure estimate the correction uses", START_OUTPUTS["P_2"])]
    return tuple(ports)


class CompensatorUnit(EndoAmUnit):
    """Feedforward (and optional integral feedback) correction of the wrist commands."""

    description = ("Endo AM wrist compensator: theta_cmd = theta_des - tau_hat(theta_des, P_hat) / K_hat "
                   "(+ optional integral feedback of a measured angle), with consistent rates")
    PORTS = _ports()
    #: outputs change in fmi2DoStep only
    FEEDTHROUGH: Dict[str, Tuple[str, ...]] = {}

    def initialize(self):
        self._params = parameters_from_ports(self.parameter_values())
        self._pressure = PressureEstimate(self._params, self.P_meas)
        self._integral = {j: 0.0 for j in _JOINTS}
        self._publish()

    def advance(self, t, h):
        self._pressure.update(self.P_meas, h)
        p = self._params
        if p.feedback_gain > 0.0:
            for j in _JOINTS:
                z = self._integral[j] + p.feedback_gain * h * self._error(j)
                self._integral[j] = min(max(z, -p.feedback_limit), p.feedback_limit)
        self._publish()

    def _error(self, j):
        return getattr(self, f"theta{j}_des") - getattr(self, f"theta{j}_meas")

    def _publish(self):
        p, pressure = self._params, self._pressure
        for j in _JOINTS:
            theta_d, rate_d = getattr(self, f"theta{j}_des"), getattr(self, f"theta{j}_dot_des")
            if p.feedforward:
                cmd = feedforward_command(theta_d, pressure.value, p)
                rate = feedforward_rate(theta_d, rate_d, pressure.value, pressure.rate, p)
            else:
                cmd, rate = theta_d, rate_d
            z = self._integral[j]
            if p.feedback_gain > 0.0:
                cmd += z
                if abs(z) < p.feedback_limit:
                    rate += p.feedback_gain * self._error(j)
            setattr(self, f"theta{j}_cmd", cmd)
            setattr(self, f"theta{j}_dot_cmd", rate)
            pred = reached_angle(cmd, pressure.value, p)
            setattr(self, f"theta{j}_pred", pred)
            setattr(self, f"tau_hat{j}", p.torque_factor * pressure.value * bend_bracket(pred))
        self.P_hat = pressure.value
