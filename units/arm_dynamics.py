"""Dynamics of the Endo AM arm (paper Sec. II-A): rigid extracorporeal joints, spring wrist.

Extracorporeal joints theta1..theta5, d6 (q in rad, rad, rad, rad, rad, m), Euler-Lagrange:

    (D(q) + G^2 I_rot) q'' + c(q, q') + g(q) + f(q') = tau              [N m or N]

D(q) [kg m^2 / kg] link inertia matrix, G^2 I_rot the apparent rotor inertia on the
diagonal (pinocchio "armature"), c = C(q, q') q' Coriolis/centripetal, g gravity,
f(q') = F_c tanh(q'/v_s) + F_v q' friction (Coulomb law smoothed over the velocity
scale v_s so the right-hand side is Lipschitz for a fixed-step integrator).

The rigid-body terms are computed by pinocchio (C++ CRBA/RNEA/ABA) on a model built
from the modified (Craig) D-H table: one joint per row, the joint placement
Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_off) Tz(d_off) and the joint motion Rz(q) or Tz(q).
The tests check every term against independent formulas (Jacobian sum, energy).

Intracorporeal joints theta7..theta9 are cable springs with negligible inertia (paper):
the cable holds the joint at its commanded angle with stiffness K, the fluid channel adds
tau_dis, so  K (theta - theta_cmd) = tau_dis  ->  theta = theta_cmd + tau_dis / K.
tau_dis < 0 for theta > 0 (units.coupling), so the wrist is straightened towards 0.
Optionally (off by default) a small inertia J and damping b per wrist joint:
J theta'' + b theta' + K (theta - theta_cmd) = tau_dis, integrated exactly over a step
(2x2 matrix exponential). The wrist command, like the extracorporeal one, is extrapolated
over the step with its rate (theta7_dot_cmd..theta9_dot_cmd, 0 if not connected), so the
outputs at t + h belong to one instant; tau_dis is held.

The tracking controller is computed torque with saturation:
    a_ref = qdd_cmd + K_d (qd_cmd - q') + K_p (q_cmd - q),   K_p = omega^2, K_d = 2 zeta omega
    tau   = clip(D a_ref + G^2 I_rot a_ref + c + g + f(q'), -tau_max, tau_max)
Unsaturated, every joint error obeys e'' + K_d e' + K_p e = 0.

Integration over one communication step h (step_closed_loop): the command (q, q', q'' at
the step start) is extrapolated as q_cmd + qd_cmd s + qdd_cmd s^2/2 + j s^3/6 inside the
step, j the command jerk (0, or the arm unit's estimate from successive qdd_cmd inputs:
without it the mean reference acceleration over a step falls short by j h/2, a first-order
tracking error e ~ j h / (2 K_p) that no master algorithm can remove). While
the torque stays inside the limits (checked at both ends of the step) the closed loop is
linear in the error and is advanced exactly (matrix exponential, precomputed per h);
otherwise the step is redone by classical RK4 on the full saturated nonlinear dynamics
(ABA of the clipped torque) with substeps from auto_substeps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence, Tuple

import numpy as np
import pinocchio as pin

#: number of extracorporeal (rigid, geared) joints: theta1..theta5, d6
N_RIGID = 6
#: index of the prismatic joint d6 inside the 6-vector
PRISMATIC = 5


# -- geometry helpers --------------------------------------------------------------------
def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def joint_placement(alpha: float, a: float, d: float, theta: float) -> Tuple[np.ndarray, np.ndarray]:
    """Fixed part (R (3,3), p (3,) [m]) of one modified-D-H row: Rx(alpha) Tx(a) Rz(theta) Tz(d).

    alpha, theta [rad]; a, d [m]. The joint's own motion Rz(q) or Tz(q) follows it.
    """
    rx = _rot_x(alpha)
    rotation = rx @ _rot_z(theta)
    translation = np.array([a, 0.0, 0.0]) + rotation @ np.array([0.0, 0.0, d])
    return rotation, translation


class LinkInertial(NamedTuple):
    """Mass [kg], centre of mass (3,) [m] and inertia about the COM (3,3) [kg m^2] in the link frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def bar_inertial(mass: float, start: np.ndarray, end: np.ndarray, side: float) -> LinkInertial:
    """Uniform straight bar of square section side [m] from start to end (3,) [m].

    Inertia about the COM, bar axis u: m (L^2/12 + b^2/12) across, m b^2/6 along
    (solid square section b x b). A bar shorter than its section side is taken as a cube
    of side b centred on start (a joint housing): m b^2/6 about every axis.
    """
    if mass <= 0.0:
        raise ValueError(f"link mass {mass} kg must be > 0")
    start, end = np.asarray(start, float), np.asarray(end, float)
    axis = end - start
    length = float(np.linalg.norm(axis))
    if length < side:
        return LinkInertial(mass, start.copy(), np.eye(3) * mass * side * side / 6.0)
    u = axis / length
    across = mass * (length * length + side * side) / 12.0
    along = mass * side * side / 6.0
    inertia = across * np.eye(3) + (along - across) * np.outer(u, u)
    return LinkInertial(mass, 0.5 * (start + end), inertia)


def combine_inertials(parts: Sequence[LinkInertial]) -> LinkInertial:
    """One rigid body from several (parallel-axis theorem), all in the same frame."""
    mass = sum(p.mass for p in parts)
    com = sum(p.mass * p.com for p in parts) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        r = p.com - com
        inertia += p.inertia + p.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return LinkInertial(mass, com, inertia)


def link_inertials(dh_rows: Sequence[tuple], params) -> list:
    """Inertial parameters of links 1..6 from the D-H table and ArmDynamicsParameters.

    Link i (rigid with frame i) is a bar from the origin of frame i to the origin of
    frame i+1 (expressed in frame i, prismatic offsets at their table value), mass
    params.link_mass[i-1], section side params.section_side. The intracorporeal
    subsystem (params.wrist_mass, a bar of the wrist's own length a_8 or a cube) is carried
    rigidly by link 6 at the origin of frame 7: its joints have negligible inertia (paper),
    so its articulation is not felt by the extracorporeal dynamics.
    """
    rows = list(dh_rows)
    if len(rows) < N_RIGID + 1:
        raise ValueError(f"dh_rows needs >= {N_RIGID + 1} rows (theta1..d6 and theta7), got {len(rows)}")
    side = params.section_side
    out = []
    for i in range(N_RIGID):
        alpha, a, d, theta, _ = rows[i + 1]
        _, p_next = joint_placement(alpha, a, d, theta)
        out.append(bar_inertial(params.link_mass[i], np.zeros(3), p_next, side))
    # wrist: at frame 7's origin, in frame 6 coordinates
    alpha7, a7, d7, theta7, _ = rows[N_RIGID]
    r7, p7 = joint_placement(alpha7, a7, d7, theta7)
    wrist_len = abs(rows[N_RIGID + 2][1]) if len(rows) > N_RIGID + 2 else 0.0
    wrist_side = params.wrist_diameter
    end = p7 + r7 @ np.array([0.0, 0.0, max(wrist_len, 0.0)])
    wrist = bar_inertial(params.wrist_mass, p7, end if wrist_len >= wrist_side else p7, wrist_side)
    out[-1] = combine_inertials([out[-1], wrist])
    return out


# -- the rigid-body model ----------------------------------------------------------------
class ArmRigidBody:
    """Pinocchio model of theta1..d6 plus the per-joint drive data, treated as immutable.

    dh_rows: the modified D-H table (alpha_{i-1} [rad], a_{i-1} [m], d_i [m],
    theta_offset_i [rad], 'R'|'P'), at least theta1..theta7 (units.arm_kinematics.dh_table);
    params: ArmDynamicsParameters; gravity (3,) [m/s^2] in the base frame 0; tool:
    optional (rotation (3,3), offset (3,) [m]) of the tool frame in the last row's frame,
    for tip_transform.

    Attributes (numpy (6,)): armature G^2 I_rot [kg m^2 | kg], coulomb F_c [N m | N],
    viscous F_v [N m s/rad | N s/m], v_scale [rad/s | m/s], tau_max [N m | N].
    Deep copies share the object (the FMU state copies only q, q'); pickling rebuilds it.
    """

    def __init__(self, dh_rows, params, gravity=(0.0, 0.0, -9.81), tool=None):
        rows = [tuple(float(x) if k < 4 else x for k, x in enumerate(r)) for r in dh_rows]
        for i, r in enumerate(rows[:N_RIGID]):
            want = "P" if i == PRISMATIC else "R"
            if r[4] != want:
                raise ValueError(f"dh_rows[{i}] joint type {r[4]!r}: expected {want!r} (theta1..theta5 R, d6 P)")
        self._args = (tuple(rows), params, tuple(float(x) for x in gravity), tool)
        self.params = params
        model = pin.Model()
        parent = 0
        for i, (row, inertial) in enumerate(zip(rows[:N_RIGID], link_inertials(rows, params))):
            rotation, translation = joint_placement(*row[:4])
            joint = pin.JointModelPZ() if row[4] == "P" else pin.JointModelRZ()
            parent = model.addJoint(parent, joint, pin.SE3(rotation, translation), f"joint{i + 1}")
            model.appendBodyToJoint(parent, pin.Inertia(inertial.mass, inertial.com, inertial.inertia),
                                    pin.SE3.Identity())
        gear = np.asarray(params.gear_ratio, float)
        self.armature = gear * gear * np.asarray(params.rotor_inertia, float)
        model.armature = self.armature.copy()
        model.gravity = pin.Motion(np.asarray(gravity, float), np.zeros(3))
        self.model = model
        self.data = model.createData()
        self.coulomb = np.asarray(params.coulomb_friction, float)
        self.viscous = np.asarray(params.viscous_friction, float)
        self.v_scale = np.asarray(params.friction_velocity, float)
        self.inv_v_scale = 1.0 / self.v_scale
        self.tau_max = np.asarray(params.effort_limit, float)
        self.inv_tau_max = 1.0 / self.tau_max
        self.friction_on = True
        self.kinematics = None if tool is None else _kinematic_model(rows, tool)

    def without(self, friction: bool = True, rotor: bool = False) -> "ArmRigidBody":
        """A copy with friction and/or rotor inertia removed (for conservation checks)."""
        body = ArmRigidBody(*self._args)
        if friction:
            body.friction_on = False
        if rotor:
            body.armature = np.zeros(N_RIGID)
            body.model.armature = body.armature.copy()
            body.data = body.model.createData()
        return body

    def __deepcopy__(self, memo):
        return self

    def __reduce__(self):
        return (_rebuild, (self._args, self.friction_on, not self.armature.any()))


def _kinematic_model(rows, tool) -> Tuple[pin.Model, pin.Data, int]:
    """Massless pinocchio chain of all the table's joints plus the tool frame (tip pose only)."""
    model = pin.Model()
    parent = 0
    for i, row in enumerate(rows):
        rotation, translation = joint_placement(*row[:4])
        joint = pin.JointModelPZ() if row[4] == "P" else pin.JointModelRZ()
        parent = model.addJoint(parent, joint, pin.SE3(rotation, translation), f"joint{i + 1}")
    rotation, offset = tool
    frame = model.addFrame(pin.Frame("tip", parent, pin.SE3(np.asarray(rotation, float), np.asarray(offset, float)),
                                     pin.FrameType.OP_FRAME))
    return model, model.createData(), frame


def tip_transform(body: ArmRigidBody, q) -> np.ndarray:
    """Tool frame in the base frame, 4x4 homogeneous [1 | m], for the full joint vector q.

    q: every joint of the table (theta1..theta5, d6, theta7..theta9) [rad, m]. Same chain
    as units.arm_kinematics.tip_transform (tested against it), in C++ for the FMU.
    """
    if body.kinematics is None:
        raise ValueError("tip_transform needs a D-H table with all 9 joints and a tool=(R, p)")
    model, data, frame = body.kinematics
    pin.forwardKinematics(model, data, np.asarray(q, float))
    return pin.updateFramePlacement(model, data, frame).homogeneous


def _rebuild(args, friction_on, no_rotor):
    body = ArmRigidBody(*args)
    if not friction_on or no_rotor:
        body = body.without(friction=not friction_on, rotor=no_rotor)
    return body


def _check_q(q, name="q") -> np.ndarray:
    q = np.asarray(q, float)
    if q.shape != (N_RIGID,):
        raise ValueError(f"{name} must have shape ({N_RIGID},) [rad, rad, rad, rad, rad, m], got {q.shape}")
    return q


def mass_matrix(body: ArmRigidBody, q, rotor: bool = True) -> np.ndarray:
    """D(q) (6,6) [kg m^2 | kg m | kg]; with rotor=True plus diag(G^2 I_rot)."""
    q = _check_q(q)
    m = pin.crba(body.model, body.data, q)
    m = np.triu(m) + np.triu(m, 1).T  # pinocchio fills (at least) the upper triangle
    if not rotor:
        m[np.diag_indices(N_RIGID)] -= body.armature
    return m


def coriolis_matrix(body: ArmRigidBody, q, qd) -> np.ndarray:
    """C(q, q') (6,6) with c = C q' and dD/dt - 2C skew-symmetric (Christoffel form)."""
    return pin.computeCoriolisMatrix(body.model, body.data, _check_q(q), _check_q(qd, "qd")).copy()


def coriolis(body: ArmRigidBody, q, qd) -> np.ndarray:
    """c(q, q') (6,) [N m | N], Coriolis and centripetal terms."""
    q, qd = _check_q(q), _check_q(qd, "qd")
    return pin.nonLinearEffects(body.model, body.data, q, qd) - pin.computeGeneralizedGravity(body.model, body.data, q)


def gravity(body: ArmRigidBody, q) -> np.ndarray:
    """g(q) (6,) [N m | N] = dV/dq, V the potential energy of the links in the body's gravity field."""
    return pin.computeGeneralizedGravity(body.model, body.data, _check_q(q)).copy()


def friction(body: ArmRigidBody, qd) -> np.ndarray:
    """f(q') (6,) [N m | N] = F_c tanh(q'/v_s) + F_v q' (zero if body.friction_on is False)."""
    if not body.friction_on:
        return np.zeros(N_RIGID)
    return body.coulomb * np.tanh(qd * body.inv_v_scale) + body.viscous * qd


def forward_dynamics(body: ArmRigidBody, q, qd, tau) -> np.ndarray:
    """q'' (6,) [rad/s^2 | m/s^2] = (D + G^2 I_rot)^-1 (tau - c - g - f) (pinocchio ABA)."""
    q, qd = _check_q(q), _check_q(qd, "qd")
    return pin.aba(body.model, body.data, q, qd, np.asarray(tau, float) - friction(body, qd)).copy()


def inverse_dynamics(body: ArmRigidBody, q, qd, qdd) -> np.ndarray:
    """tau (6,) [N m | N] = (D + G^2 I_rot) q'' + c + g + f (pinocchio RNEA + friction)."""
    q, qd = _check_q(q), _check_q(qd, "qd")
    return pin.rnea(body.model, body.data, q, qd, np.asarray(qdd, float)) + friction(body, qd)


# -- tracking controller and integrator --------------------------------------------------
@dataclass(frozen=True)
class TrackingGains:
    """Computed-torque gains: K_p = omega^2 [1/s^2], K_d = 2 zeta omega [1/s] on every joint."""

    omega: float
    zeta: float

    def __post_init__(self):
        if not self.omega > 0.0:
            raise ValueError(f"controller bandwidth omega {self.omega} rad/s must be > 0")
        if not self.zeta > 0.0:
            raise ValueError(f"controller damping ratio zeta {self.zeta} must be > 0")
        object.__setattr__(self, "kp", self.omega * self.omega)  # plain attributes: hot path
        object.__setattr__(self, "kd", 2.0 * self.zeta * self.omega)

    @property
    def fastest_pole(self) -> float:
        """|largest closed-loop eigenvalue| [1/s] of e'' + K_d e' + K_p e = 0."""
        z = self.zeta
        return self.omega * (z + math.sqrt(z * z - 1.0)) if z > 1.0 else self.omega


def control_torque(body: ArmRigidBody, gains: TrackingGains, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """Saturated computed torque tau (6,) [N m | N] tracking (q_ref, qd_ref, qdd_ref)."""
    a_ref = qdd_ref + gains.kd * (qd_ref - qd) + gains.kp * (q_ref - q)
    tau = pin.rnea(body.model, body.data, q, qd, a_ref) + friction(body, qd)
    return np.clip(tau, -body.tau_max, body.tau_max)


def _unclipped_torque(body: ArmRigidBody, q, qd, a_ref):
    """(unclipped computed torque, friction) for the reference acceleration a_ref (hot path)."""
    tau = pin.rnea(body.model, body.data, q, qd, a_ref)
    if body.friction_on:
        f = body.coulomb * np.tanh(qd * body.inv_v_scale) + body.viscous * qd
        return tau + f, f
    return tau.copy(), 0.0


def saturation_mask(body: ArmRigidBody, q, qd, a_ref) -> int:
    """Joints whose computed torque for a_ref exceeds its limit, as a bit mask (hot path).

    Bit i (value 2**i) is joint i + 1 in chain order: theta1 = 1, theta2 = 2, theta3 = 4,
    theta4 = 8, theta5 = 16, d6 = 32; 0 = no joint saturates.
    """
    tau, _ = _unclipped_torque(body, q, qd, a_ref)
    ratio = (tau * body.inv_tau_max).tolist()  # Python max/min on 6 floats beat numpy's any()
    if max(ratio) <= 1.0 and min(ratio) >= -1.0:
        return 0
    return sum(1 << i for i, r in enumerate(ratio) if r > 1.0 or r < -1.0)


def closed_loop_acceleration(body: ArmRigidBody, gains: TrackingGains, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """q'' (6,) of the arm under the saturated computed-torque controller.

    The plant is forward_dynamics(control_torque(...)). While no joint saturates the
    torque is exactly inverse_dynamics(a_ref), so q'' = a_ref without the ABA call (same
    model in plant and controller); a saturated state runs the ABA on the clipped torque.
    """
    a_ref = qdd_ref + gains.kd * (qd_ref - qd) + gains.kp * (q_ref - q)
    tau, f = _unclipped_torque(body, q, qd, a_ref)
    if (np.abs(tau) > body.tau_max).any():
        return pin.aba(body.model, body.data, q, qd, np.clip(tau, -body.tau_max, body.tau_max) - f)
    return a_ref


class StepMatrices(NamedTuple):
    """Linear maps of one unsaturated step h (see step_matrices); x = [q, q'] (12,),
    cmd = [q_cmd, qd_cmd, qdd_cmd] (18,)."""

    reference: np.ndarray   # (12, 18): cmd -> [r(h), r'(h)], the extrapolated reference
    error: np.ndarray       # (12, 12): kron(Phi(h), I6), error [e, e'] over the step
    feedback: np.ndarray    # (6, 12): [K_p I6, K_d I6], a_ref = qdd_cmd - feedback @ [e, e']


def error_transition(gains: TrackingGains, h: float) -> np.ndarray:
    """Phi(h) = expm([[0, 1], [-K_p, -K_d]] h) (2, 2), h [s]: the tracking error (e, e')
    over a step of the unsaturated closed loop, where every joint obeys
    e'' + K_d e' + K_p e = 0 exactly (see closed_loop_acceleration)."""
    if not h > 0.0:
        raise ValueError(f"step size h {h} s must be > 0")
    from scipy.linalg import expm  # once per step size, not on the hot path

    return expm(np.array([[0.0, 1.0], [-gains.kp, -gains.kd]]) * h)


def step_matrices(gains: TrackingGains, h: float) -> StepMatrices:
    """The StepMatrices of step_closed_loop for step size h [s]."""
    eye = np.eye(N_RIGID)
    # r(h) = q_cmd + h qd_cmd + h^2/2 qdd_cmd, r'(h) = qd_cmd + h qdd_cmd
    reference = np.block([[eye, h * eye, 0.5 * h * h * eye], [0.0 * eye, eye, h * eye]])
    return StepMatrices(reference, np.kron(error_transition(gains, h), eye),
                        np.hstack([gains.kp * eye, gains.kd * eye]))


def step_closed_loop(body: ArmRigidBody, x, cmd, h: float, substeps: int, gains: TrackingGains,
                     matrices: StepMatrices, jerk=None) -> np.ndarray:
    """Advance x = [q, q'] (12,) [rad, m, rad/s, m/s] over h [s]; the new x.

    The state part of step_closed_loop_saturation (see there).
    """
    return step_closed_loop_saturation(body, x, cmd, h, substeps, gains, matrices, jerk)[0]


def step_closed_loop_saturation(body: ArmRigidBody, x, cmd, h: float, substeps: int, gains: TrackingGains,
                                matrices: StepMatrices, jerk=None) -> Tuple[np.ndarray, int]:
    """Advance x = [q, q'] (12,) [rad, m, rad/s, m/s] over h [s]; the FMU's step.

    cmd = [q_cmd, qd_cmd, qdd_cmd] (18,) at the start of the step; jerk (6,) [rad/s^3,
    m/s^3] of the command over the step, or None for 0; matrices = step_matrices(gains, h).
    While no joint saturates, the error relative to the extrapolated reference (see
    rk4_step) evolves linearly and is advanced exactly. If the
    controller saturates at the start or at the end of that step, the step is redone from
    the start with rk4_step on the full nonlinear, saturated dynamics.

    Returns (new x, saturation_mask of the controller at the start of the step or at its
    end): the checks that pick the method, plus one at the end of a redone step.
    """
    n = N_RIGID
    err = x - cmd[:2 * n]
    qdd_cmd = cmd[2 * n:]
    mask = saturation_mask(body, x[:n], x[n:], qdd_cmd - matrices.feedback @ err)
    if not mask:
        err = matrices.error @ err
        x1 = matrices.reference @ cmd + err
        qdd_end = qdd_cmd
        if jerk is not None:  # r(h) += j h^3/6, r'(h) += j h^2/2, r''(h) += j h
            x1[:n] += (h * h * h / 6.0) * jerk
            x1[n:] += (0.5 * h * h) * jerk
            qdd_end = qdd_cmd + h * jerk
        if not saturation_mask(body, x1[:n], x1[n:], qdd_end - matrices.feedback @ err):
            return x1, 0
    x1 = step_rk4(body, x, cmd, h, substeps, gains, jerk)
    return x1, mask | end_saturation_mask(body, x1, cmd, h, matrices, jerk)


def end_saturation_mask(body: ArmRigidBody, x1, cmd, h: float, matrices: StepMatrices, jerk=None) -> int:
    """saturation_mask at the end of a step: state x1 (12,), command cmd (18,) of the step
    start extrapolated over h [s] (with jerk (6,) or None, as in step_closed_loop_saturation)."""
    n = N_RIGID
    reference = matrices.reference @ cmd
    qdd_end = cmd[2 * n:]
    if jerk is not None:
        reference[:n] += (h * h * h / 6.0) * jerk
        reference[n:] += (0.5 * h * h) * jerk
        qdd_end = qdd_end + h * jerk
    return saturation_mask(body, x1[:n], x1[n:], qdd_end - matrices.feedback @ (x1 - reference))


def start_saturation_mask(body: ArmRigidBody, x, cmd, matrices: StepMatrices) -> int:
    """saturation_mask at the start of a step: state x (12,), command cmd (18,)."""
    n = N_RIGID
    return saturation_mask(body, x[:n], x[n:], cmd[2 * n:] - matrices.feedback @ (x - cmd[:2 * n]))


def step_rk4(body: ArmRigidBody, x, cmd, h: float, substeps: int, gains: TrackingGains,
             jerk=None) -> np.ndarray:
    """rk4_step on the packed x = [q, q'] (12,), cmd = [q_cmd, qd_cmd, qdd_cmd] (18,)."""
    n = N_RIGID
    q, qd = rk4_step(body, gains, x[:n], x[n:], cmd[:n], cmd[n:2 * n], cmd[2 * n:], h, substeps, jerk)
    return np.concatenate((q, qd))


def auto_substeps(body: ArmRigidBody, gains: TrackingGains, q, h: float, rho: float = 1.0) -> int:
    """Substeps per step h [s] so that h_sub * lambda <= rho for the stiffest mode.

    lambda [1/s]: the fastest closed-loop pole, or, for a saturated (open-loop) joint,
    the friction slope (F_v + F_c / v_s) over the smallest diagonal of D + G^2 I_rot at q.
    RK4 is stable for h lambda < 2.78 on the real axis (2.83 on the imaginary one);
    rho = 1 keeps a margin and a local error of order (h lambda)^5 / 120.
    """
    if not h > 0.0:
        raise ValueError(f"step size h {h} s must be > 0")
    diag = np.diag(mass_matrix(body, q))
    slope = (body.viscous + (body.coulomb / body.v_scale if body.friction_on else 0.0)) / diag
    lam = max(gains.fastest_pole, float(np.max(slope)))
    return max(1, math.ceil(h * lam / rho))


def rk4_step(body: ArmRigidBody, gains: TrackingGains, q, qd, q_cmd, qd_cmd, qdd_cmd,
             h: float, substeps: int = 1, jerk=None):
    """Advance (q (6,), q' (6,)) over h [s] under the controller; returns the new (q, q').

    The command is given at the start of the step; inside it the reference is its
    Taylor extrapolation q_cmd + qd_cmd s + qdd_cmd s^2/2 + jerk s^3/6 (jerk None: 0),
    what a joint interpolator between 1 ms set points does. Classical RK4, equal substeps.
    """
    dt = h / substeps
    half = 0.5 * dt
    acc = closed_loop_acceleration
    j = np.zeros_like(qdd_cmd) if jerk is None else jerk

    def reference(s):
        return (q_cmd + (qd_cmd + (0.5 * qdd_cmd + j * (s / 6.0)) * s) * s,
                qd_cmd + (qdd_cmd + 0.5 * s * j) * s, qdd_cmd + s * j)

    for k in range(substeps):
        s = k * dt
        r0, v0, a0 = reference(s)
        r1, v1, a1_ref = reference(s + half)
        r2, v2, a2_ref = reference(s + dt)
        a1 = acc(body, gains, q, qd, r0, v0, a0)
        v2_ = qd + half * a1
        a2 = acc(body, gains, q + half * qd, v2_, r1, v1, a1_ref)
        v3_ = qd + half * a2
        a3 = acc(body, gains, q + half * v2_, v3_, r1, v1, a1_ref)
        v4_ = qd + dt * a3
        a4 = acc(body, gains, q + dt * v3_, v4_, r2, v2, a2_ref)
        q = q + (dt / 6.0) * (qd + 2.0 * (v2_ + v3_) + v4_)
        qd = qd + (dt / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)
    return q, qd


# -- intracorporeal wrist ------------------------------------------------------------------
def wrist_equilibrium(theta_cmd: float, tau_dis: float, stiffness: float) -> float:
    """theta [rad] with K (theta - theta_cmd) = tau_dis; stiffness K [N m/rad] > 0, tau_dis [N m]."""
    if not stiffness > 0.0:
        raise ValueError(f"wrist spring constant K {stiffness} N m/rad must be > 0")
    return theta_cmd + tau_dis / stiffness


def wrist_step(theta: float, omega: float, theta_cmd: float, rate_cmd: float, tau_dis: float,
               stiffness: float, damping: float, phi: np.ndarray, h: float) -> Tuple[float, float]:
    """Dynamic wrist joint over one step h [s]: returns (theta [rad], theta' [rad/s]) at its end.

    J theta'' + b theta' + K (theta - theta_cmd - rate_cmd s) = tau_dis, the command a ramp
    from theta_cmd [rad] at rate_cmd [rad/s], tau_dis [N m] held; phi =
    wrist_transition(J, b, K, h). Exact: the particular solution is the ramp
    theta_cmd + tau_dis/K + rate_cmd (s - b/K), the rest decays by phi.
    """
    lag = damping / stiffness * rate_cmd
    start = theta_cmd + tau_dis / stiffness - lag
    x, v = theta - start, omega - rate_cmd
    return (start + rate_cmd * h + phi[0, 0] * x + phi[0, 1] * v,
            rate_cmd + phi[1, 0] * x + phi[1, 1] * v)


def wrist_transition(inertia: float, damping: float, stiffness: float, h: float) -> np.ndarray:
    """2x2 map of (theta - theta_eq, theta') over h [s] for J theta'' + b theta' + K theta = 0.

    inertia J [kg m^2] > 0, damping b [N m s/rad] >= 0, stiffness K [N m/rad] > 0.
    Exact (matrix exponential), so any h is stable.
    """
    if not inertia > 0.0:
        raise ValueError(f"wrist inertia {inertia} kg m^2 must be > 0 for the dynamic wrist option")
    if damping < 0.0:
        raise ValueError(f"wrist damping {damping} N m s/rad must be >= 0")
    if not stiffness > 0.0:
        raise ValueError(f"wrist spring constant K {stiffness} N m/rad must be > 0")
    from scipy.linalg import expm  # not on the hot path: once per step size

    a = np.array([[0.0, 1.0], [-stiffness / inertia, -damping / inertia]])
    return expm(a * h)
