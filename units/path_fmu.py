"""FMU adapter of the path unit: desired nozzle path, joint commands and Q_ref (units.path).

It has no inputs: alone with its defaults it runs the paper's raster (the dwell at the
start pose, then the rows), over the whole path in its DefaultExperiment.
"""

from fmukit.slave import Port
from units.arm_parameters import JOINT_NAMES
from units.adapter_base import EndoAmUnit
from units.path import (PATH_PARAMETERS, FLOW_CONSTANT, flow_schedule, parameters_from_ports,
                        planned_path)

_CMD = [f"{name}_cmd" for name in JOINT_NAMES]
_DOT = [f"{name}_dot_cmd" for name in JOINT_NAMES]
_DDOT = [f"{name}_ddot_cmd" for name in JOINT_NAMES[:6]]
_ROT = [f"R{i}{j}_des" for i in (1, 2, 3) for j in (1, 2, 3)]


def _unit(name: str, order: int) -> str:
    linear = name == "d6"
    return ("m", "m/s", "m/s2")[order] if linear else ("rad", "rad/s", "rad/s2")[order]


class PathUnit(EndoAmUnit):
    """Raster over the dome: joint commands (IK spline), desired tip pose, normal, Q_ref."""

    description = "Endo AM path: 50 mm raster over a 5 mm dome, joint commands by IK, flow reference"
    PORTS = (
        Port("pitch", "parameter", "m", "raster pitch (must divide the 50 mm side)", PATH_PARAMETERS.pitch),
        Port("speed", "parameter", "m/s", "nozzle speed along the projected path", PATH_PARAMETERS.speed),
        Port("standoff", "parameter", "m", "tip stand-off along the dome normal", PATH_PARAMETERS.standoff),
        Port("dwell", "parameter", "s", "wait at the start point before moving", PATH_PARAMETERS.dwell),
        Port("flow_pattern", "parameter", "1", "0 constant Q_ref, 1 pulsed (none in the centre square)",
             FLOW_CONSTANT),
        Port("centre_square", "parameter", "m", "side of the unprinted centre square (pulsed)",
             PATH_PARAMETERS.centre_square),
        Port("Q_nominal", "parameter", "m3/s", "nominal flow reference", PATH_PARAMETERS.q_nominal),
    ) + tuple(
        Port(c, "output", _unit(n, 0), f"commanded {n}", 0.0) for c, n in zip(_CMD, JOINT_NAMES)
    ) + tuple(
        Port(c, "output", _unit(n, 1), f"commanded rate of {n}", 0.0) for c, n in zip(_DOT, JOINT_NAMES)
    ) + tuple(
        Port(c, "output", _unit(n, 2), f"commanded acceleration of {n}", 0.0) for c, n in zip(_DDOT, JOINT_NAMES)
    ) + (
        Port("x_des", "output", "m", "desired tip position x0", 0.0),
        Port("y_des", "output", "m", "desired tip position y0", 0.0),
        Port("z_des", "output", "m", "desired tip position z0", 0.0),
    ) + tuple(
        Port(name, "output", "1", f"desired tip rotation matrix entry {name[1:3]}", 0.0) for name in _ROT
    ) + (
        Port("n_x", "output", "1", "outward dome normal at the desired point, x0", 0.0),
        Port("n_y", "output", "1", "outward dome normal at the desired point, y0", 0.0),
        Port("n_z", "output", "1", "outward dome normal at the desired point, z0", 0.0),
        Port("Q_ref", "output", "m3/s", "flow reference", 0.0),
        Port("path_duration", "output", "s", "time at which the path ends (parameter-derived)", 0.0),
        Port("path_done", "output", "1", "1 once the path has ended, else 0", 0),
    )

    # the precomputed plan derives from the (frozen) parameters, which are state; keeping it
    # out of the FMU state keeps save/restore cheap, and holding it here spares the hot path
    # two lru_cache lookups (hashing the parameters, ~7 us each) per step
    _NOT_STATE = EndoAmUnit._NOT_STATE | {"_plan"}

    def initialize(self):
        self._path_params = parameters_from_ports(self.parameter_values())
        self._plan = planned_path(self._path_params) + (flow_schedule(self._path_params),)
        self._update(0.0)

    def advance(self, t, h):
        self._update(t + h)

    def _update(self, t: float):
        path, trajectory, flow_reference = self._plan
        value, rate, accel = trajectory.evaluate(t)   # q (9), p (3), R row-major (9), n (3)
        value, rate, accel = value.tolist(), rate.tolist(), accel.tolist()
        for i, name in enumerate(_CMD):
            setattr(self, name, value[i])
        for i, name in enumerate(_DOT):  # all 9: the arm feeds the wrist rates forward
            setattr(self, name, rate[i])
        for i, name in enumerate(_DDOT):
            setattr(self, name, accel[i])
        self.x_des, self.y_des, self.z_des = value[9:12]
        for k, name in enumerate(_ROT):
            setattr(self, name, value[12 + k])
        self.n_x, self.n_y, self.n_z = value[21:24]
        self.Q_ref = flow_reference(t)
        self.path_duration = float(path.duration)
        self.path_done = int(t >= path.duration)
