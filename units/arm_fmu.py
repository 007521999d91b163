"""FMU adapter of the arm unit: joint commands and wrist disturbances in, joints and tip pose out.

Physics in ``units.arm_dynamics`` (extracorporeal joints under the computed-torque
controller, wrist springs) and ``units.arm_kinematics`` (chain, tip frame). At
initialisation the arm stands at rest at the commanded pose (the inputs' start values).

Alone with its defaults the arm holds the start pose of the default path
(``units.path.START_COMMAND``): the command inputs start there, at rest (rates and
accelerations 0), and the wrist torques at 0 (the channel at rest). A command the
controller cannot follow within the joints' effort limits (a pose it cannot hold against
gravity, too large a jump) shows in the outputs ``saturated`` and ``saturated_joints``,
and each onset of saturation is logged as a warning naming the joints and the time.
"""
from operator import attrgetter

import numpy as np
from pythonfmu.enums import Fmi2Status

from fmukit.slave import Port
from units import arm_dynamics as dyn
from units.arm_kinematics import dh_table, forward_kinematics, link_transforms
from units.arm_parameters import ARM_DYNAMICS, ARM_GEOMETRY, JOINT_NAMES, dynamics_from_ports, wrist_stiffness
from units.adapter_base import EndoAmUnit
from units.path import START_COMMAND

_RIGID = JOINT_NAMES[:dyn.N_RIGID]            # theta1..theta5, d6
_WRIST = JOINT_NAMES[dyn.N_RIGID:]            # theta7..theta9
_POS_UNIT = {name: ("m" if name == "d6" else "rad") for name in JOINT_NAMES}
_VEL_UNIT = {"m": "m/s", "rad": "rad/s"}
_ACC_UNIT = {"m": "m/s2", "rad": "rad/s2"}
_R_NAMES = tuple(f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
_OUTPUTS = JOINT_NAMES + ("x_tip", "y_tip", "z_tip") + _R_NAMES
_START = dict(zip(JOINT_NAMES, START_COMMAND))
_EFFORT_UNIT = {"m": "N", "rad": "N.m"}
#: saturation onsets logged per instance; later ones only show in the outputs
MAX_SATURATION_WARNINGS = 10


def tool_frame(geometry):
    """(R (3,3), p (3,) [m]) of the nozzle tip in frame 9, from the kinematics' public FK."""
    q = np.zeros(len(JOINT_NAMES))
    t9 = link_transforms(q, geometry)[-1]
    p_tip, r_tip = forward_kinematics(q, geometry)
    return t9[:3, :3].T @ r_tip, t9[:3, :3].T @ (p_tip - t9[:3, 3])


def _ports():
    ports = [Port(f"{n}_cmd", "input", _POS_UNIT[n], f"commanded {n} (start: the path's start pose)", _START[n])
             for n in JOINT_NAMES]
    ports += [Port(f"{n}_dot_cmd", "input", _VEL_UNIT[_POS_UNIT[n]], f"commanded rate of {n}") for n in _RIGID]
    ports += [Port(f"{n}_dot_cmd", "input", "rad/s", f"commanded rate of {n} (optional; 0 = command held over the step)")
              for n in _WRIST]
    ports += [Port(f"{n}_ddot_cmd", "input", _ACC_UNIT[_POS_UNIT[n]], f"commanded acceleration of {n}")
              for n in _RIGID]
    ports += [Port(f"tau_dis{j}", "input", "N.m", f"disturbance torque on theta{j} (coupling unit; start 0: "
                   "the channel at rest)", 0.0) for j in (8, 9)]
    d = ARM_DYNAMICS
    ports += [
        Port("K", "parameter", "N.m/rad", "wrist cable spring constant K7 = K8 = K9 (Table IV)", d.spring_K),
        Port("K7", "parameter", "N.m/rad", "spring constant of theta7; 0 = use K", 0.0),
        Port("K8", "parameter", "N.m/rad", "spring constant of theta8; 0 = use K", 0.0),
        Port("K9", "parameter", "N.m/rad", "spring constant of theta9; 0 = use K", 0.0),
        Port("ctrl_omega", "parameter", "1/s", "computed-torque bandwidth omega (K_p = omega^2)", d.ctrl_omega),
        Port("ctrl_zeta", "parameter", "1", "computed-torque damping ratio (K_d = 2 zeta omega)", d.ctrl_zeta),
        Port("integrator", "parameter", "1", "'exact' (linear closed loop exact, RK4 when saturated) or 'rk4' "
             "(RK4 on the full dynamics in every step)", "exact"),
        Port("substeps", "parameter", "1", "RK4 substeps per step; 0 = automatic", 0),
        Port("derivative_estimate", "parameter", "1", "1 = extrapolate the commands inside a step one "
             "derivative further, estimated from the last two inputs: the rigid joints' jerk from *_ddot_cmd, "
             "the wrist's acceleration from *_dot_cmd; 0 = hold the acceleration (rigid) and the rate (wrist) "
             "over the step (a first-order tracking error jerk h / (2 omega^2))", 1),
        Port("wrist_inertia", "parameter", "kg.m2", "wrist joint inertia; 0 = massless spring (paper)",
             d.wrist_inertia),
        Port("wrist_damping", "parameter", "N.m.s/rad", "wrist joint damping (dynamic wrist only)",
             d.wrist_damping),
    ]
    ports += [Port(n, "output", _POS_UNIT[n], f"joint {n}") for n in JOINT_NAMES]
    ports += [Port(f"{c}_tip", "output", "m", f"nozzle tip {c} in the base frame") for c in "xyz"]
    ports += [Port(r, "output", "1", f"nozzle tip rotation matrix entry {r[1:]} (base frame)") for r in _R_NAMES]
    ports += [
        Port("saturated", "output", "1", "1 if the controller's torque demand exceeded a joint's effort limit at "
             "the start or the end of the last step (the arm then moves under the limited torque), else 0", 0),
        Port("saturated_joints", "output", "1", "joints over their effort limit in the last step, bit mask in "
             "chain order: theta1 1, theta2 2, theta3 4, theta4 8, theta5 16, d6 32; 0 = none", 0),
    ]
    return tuple(ports)


class ArmUnit(EndoAmUnit):
    """Endo AM arm: theta1..d6 rigid under computed torque, theta7..theta9 cable springs."""

    description = "Endo AM 9-joint arm: Euler-Lagrange extracorporeal joints, spring wrist (Sec. II-A)"
    PORTS = _ports()

    _cmd = attrgetter(*(f"{n}_cmd" for n in _RIGID))
    #: q_cmd, qd_cmd, qdd_cmd of theta1..d6 in one tuple (18 values)
    _rigid_cmd = attrgetter(*(f"{n}{s}_cmd" for s in ("", "_dot", "_ddot") for n in _RIGID))
    _wrist_cmd = attrgetter(*(f"{n}_cmd" for n in _WRIST))
    _wrist_rate_cmd = attrgetter(*(f"{n}_dot_cmd" for n in _WRIST))

    def initialize(self):
        for name in ("K", "ctrl_omega", "ctrl_zeta"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"arm parameter {name} = {getattr(self, name)} must be > 0")
        for name in ("K7", "K8", "K9", "wrist_inertia", "wrist_damping"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"arm parameter {name} = {getattr(self, name)} must be >= 0")
        if self.integrator not in ("exact", "rk4"):
            raise ValueError(f"arm parameter integrator = {self.integrator!r} must be 'exact' or 'rk4'")
        if self.derivative_estimate not in (0, 1):
            raise ValueError(f"arm parameter derivative_estimate = {self.derivative_estimate} must be 0 or 1")
        if self.substeps < 0:
            raise ValueError(f"arm parameter substeps = {self.substeps} must be >= 0 (0 = automatic)")
        values = self.parameter_values()
        params = dynamics_from_ports(values)
        self._body = dyn.ArmRigidBody(dh_table(ARM_GEOMETRY), params, ARM_GEOMETRY.gravity, tool_frame(ARM_GEOMETRY))
        self._gains = dyn.TrackingGains(params.ctrl_omega, params.ctrl_zeta)
        self._stiffness = wrist_stiffness(values, params.spring_K)
        self._h = None  # step size the transition matrices were made for
        self._x = np.concatenate((np.array(self._cmd(self), dtype=float), np.zeros(dyn.N_RIGID)))  # [q, q']
        # (t, qdd_cmd (6,), wrist rates (3,)) of the previous step, for derivative_estimate
        self._last_cmd = None
        # wrist: at its spring equilibrium, at rest
        self._wrist = [dyn.wrist_equilibrium(c, tau, k) for c, tau, k in
                       zip(self._wrist_cmd(self), (0.0, self.tau_dis8, self.tau_dis9), self._stiffness)]
        self._wrist_rate = [0.0, 0.0, 0.0]
        # at rest at the commanded pose: can the controller hold it (and start its motion)?
        n = dyn.N_RIGID
        cmd = np.array(self._rigid_cmd(self))
        self.saturated_joints = dyn.saturation_mask(self._body, self._x[:n], self._x[n:],
                                                    cmd[2 * n:] + self._gains.kd * cmd[n:2 * n])
        self.saturated = int(self.saturated_joints != 0)
        self._saturation_onsets = 0
        self._was_saturated = False  # the first step reports a saturation present from the start
        self._publish()

    def _prepare(self, h):
        """Per step size: error transition, substeps, wrist transition matrices."""
        self._h = h
        self._matrices = dyn.step_matrices(self._gains, h)
        self._n_sub = self.substeps or dyn.auto_substeps(self._body, self._gains, self._x[:dyn.N_RIGID], h)
        self._wrist_phi = None
        if self.wrist_inertia > 0.0:
            self._wrist_phi = [dyn.wrist_transition(self.wrist_inertia, self.wrist_damping, k, h)
                               for k in self._stiffness]

    def advance(self, t, h):
        if h != self._h:
            self._prepare(h)
        cmd = np.array(self._rigid_cmd(self))
        cmds, rates = self._wrist_cmd(self), self._wrist_rate_cmd(self)
        jerk, wrist_acc = None, (0.0, 0.0, 0.0)
        if self.derivative_estimate:
            qdd_cmd = cmd[2 * dyn.N_RIGID:]
            last = self._last_cmd
            if last is not None and t > last[0]:
                dt = t - last[0]
                jerk = (qdd_cmd - last[1]) / dt
                wrist_acc = [(r - r0) / dt for r, r0 in zip(rates, last[2])]
            self._last_cmd = (t, qdd_cmd, rates)
        x0 = self._x
        if self.integrator == "exact":
            self._x, mask = dyn.step_closed_loop_saturation(self._body, x0, cmd, h, self._n_sub, self._gains,
                                                            self._matrices, jerk)
        else:
            mask = dyn.start_saturation_mask(self._body, x0, cmd, self._matrices)
            self._x = dyn.step_rk4(self._body, x0, cmd, h, self._n_sub, self._gains, jerk)
            mask |= dyn.end_saturation_mask(self._body, self._x, cmd, h, self._matrices, jerk)
        if mask and not self._was_saturated:
            self._warn_saturation(t, h, mask, x0, cmd)
        self._was_saturated = mask != 0
        self.saturated, self.saturated_joints = int(mask != 0), mask
        taus = (0.0, self.tau_dis8, self.tau_dis9)
        if self._wrist_phi is None:  # massless springs: equilibrium with the command at t + h
            self._wrist = [dyn.wrist_equilibrium(c + (r + 0.5 * a * h) * h, tau, k)
                           for c, r, a, tau, k in zip(cmds, rates, wrist_acc, taus, self._stiffness)]
        else:
            for i, (c, r, tau, k, phi) in enumerate(zip(cmds, rates, taus, self._stiffness, self._wrist_phi)):
                self._wrist[i], self._wrist_rate[i] = dyn.wrist_step(
                    self._wrist[i], self._wrist_rate[i], c, r, tau, k, self.wrist_damping, phi, h)
        self._publish()

    def _warn_saturation(self, t, h, mask, x0, cmd):
        """Log the onset of a saturation: joints, their demand at the step start, the time."""
        self._saturation_onsets += 1
        if self._saturation_onsets > MAX_SATURATION_WARNINGS:
            return
        n = dyn.N_RIGID
        q, qd = x0[:n], x0[n:]
        a_ref = cmd[2 * n:] + self._gains.kd * (cmd[n:2 * n] - qd) + self._gains.kp * (cmd[:n] - q)
        demand = dyn.inverse_dynamics(self._body, q, qd, a_ref)
        joints = ", ".join(
            f"{name} (demand {demand[i]:.4g} {_EFFORT_UNIT[_POS_UNIT[name]]} at the step start, limit "
            f"{self._body.tau_max[i]:.4g})" for i, name in enumerate(_RIGID) if mask >> i & 1)
        last = (" Further onsets are not logged (see the output saturated)."
                if self._saturation_onsets == MAX_SATURATION_WARNINGS else "")
        self.log(f"arm: torque saturation from t = {t:.6g} s (step to {t + h:.6g} s) on {joints}: the controller "
                 "cannot follow the command within the effort limits, the arm moves under the limited torque "
                 f"(pose it cannot hold against gravity, or too fast a command).{last}", Fmi2Status.warning)

    def _publish(self):
        q = self._x[:dyn.N_RIGID].tolist() + list(self._wrist)
        (r11, r12, r13, x), (r21, r22, r23, y), (r31, r32, r33, z), _ = dyn.tip_transform(self._body, q).tolist()
        self.__dict__.update(zip(_OUTPUTS, q + [x, y, z, r11, r12, r13, r21, r22, r23, r31, r32, r33]))
