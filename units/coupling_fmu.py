"""FMU adapter of the coupling unit: copies values in and out of ``units.coupling``.

Alone with its defaults it sees what it sees at the start of the paper's cases: the wrist
at the path's start angles and the channel at the extruder's start pressure (at rest, 0 Pa),
so its torques are 0 until a pressure is set.
"""

from fmukit.slave import Port
from units.coupling import COUPLING, disturbance_torque
from units.extruder import START_OUTPUTS
from units.adapter_base import EndoAmUnit
from units.path import START_COMMAND

_THETA8, _THETA9 = START_COMMAND[7], START_COMMAND[8]  # chain order theta1..theta5, d6, theta7..theta9


class CouplingUnit(EndoAmUnit):
    """Disturbance torques on theta8 and theta9 from the pressurised fluid channel."""

    description = "Endo AM coupling: tau_dis on theta8, theta9 from channel pressure (Sec. II-C)"
    PORTS = (
        Port("theta8", "input", "rad", "wrist joint 8 angle", _THETA8),
        Port("theta9", "input", "rad", "wrist joint 9 angle", _THETA9),
        Port("p8", "input", "Pa", "channel gauge pressure at joint 8 (default P_2)", START_OUTPUTS["P_2"]),
        Port("p9", "input", "Pa", "channel gauge pressure at joint 9 (default P_2)", START_OUTPUTS["P_2"]),
        Port("R8", "parameter", "m", "fluid channel radius at joint 8", COUPLING.radius8),
        Port("L8", "parameter", "m", "bent fluid channel length at joint 8", COUPLING.length8),
        Port("R9", "parameter", "m", "fluid channel radius at joint 9", COUPLING.radius9),
        Port("L9", "parameter", "m", "bent fluid channel length at joint 9", COUPLING.length9),
        Port("tau_dis8", "output", "N.m", "disturbance torque on joint 8 (opposes the bend)", 0.0),
        Port("tau_dis9", "output", "N.m", "disturbance torque on joint 9 (opposes the bend)", 0.0),
    )

    def initialize(self):
        self._update()

    def advance(self, t, h):
        # algebraic: the torque at the end of the step from the inputs held over it
        self._update()

    def _update(self):
        self.tau_dis8 = disturbance_torque(self.theta8, self.p8, self.R8, self.L8)
        self.tau_dis9 = disturbance_torque(self.theta9, self.p9, self.R9, self.L9)
