"""Forward and inverse kinematics of the 9-joint Endo AM arm (seed paper Sec. II-A).

Modified (Craig) D-H: the transform from frame i-1 to frame i is
    A_i = Rot_x(alpha_{i-1}) Trans_x(a_{i-1}) Rot_z(theta_i) Trans_z(d_i).
The full chain is Table II (theta1..theta5) continued by Table I's rows 6..9 (d6 along
the shaft, theta7 shaft roll, theta8 wrist pitch with the -90 deg offset, theta9 wrist
yaw at a8). The nozzle tip lies ``nozzle_length`` along x9 from the frame-9 origin
(x9 is the nozzle axis: with theta8 = theta9 = 0 it continues the shaft z7). The tip
frame has z_tip = x9 (pointing out of the nozzle), y_tip = y9, x_tip = -z9.

Inverse kinematics, split at the RCM as in the paper:

1. Intracorporeal (closed form, Table I with the RCM frame as base and the virtual joints
   gamma, lambda): from the tip pose, the yaw axis z9 and the frame-9 origin are known.
   The pitch link x8 must be perpendicular to z9 and the shaft (through the RCM and the
   pitch axis) perpendicular to the pitch axis z8 = z9 x x8; together these put x8 along
   the part of (o9 - RCM) perpendicular to z9. That fixes the wrist centre o8, the shaft
   direction z6 = (sin(lambda) cos(gamma), sin(lambda) sin(gamma), cos(lambda)), the
   insertion, and theta7, theta8, theta9 by atan2.
2. Extracorporeal: the RCM is on the theta1 axis, so theta1 = gamma for every pose and
   the planar chain theta2..theta5 (parallel horizontal axes) must put the shaft, at
   angle theta2+theta3+theta4+theta5 = lambda, through the RCM. That leaves two degrees
   of freedom (the RCM-on-axis placement satisfies one of the paper's two RCM conditions
   identically, so the paper's one artificial constraint becomes two), fixed by
   (ArmGeometry): the holder-to-RCM
   distance along the shaft is constant (``rcm_distance``) and link 3 keeps its
   orientation (theta2 + theta3 = ``link3_angle``, a parallelogram-like coupling). The
   remaining two-link problem (a2, a4) is solved in closed form.

FK of the full chain is the ground truth; the tests check FK(IK(pose)) = pose.
"""
from __future__ import annotations

import math
from typing import List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from units.arm_parameters import (ARM_GEOMETRY, JOINT_NAMES, JOINT_TYPES, N_JOINTS,
                                  ArmGeometry)

HALF_PI = 0.5 * math.pi
#: rotation from frame 9 to the tip frame: z_tip = x9, y_tip = y9, x_tip = -z9
R_9_TIP = np.array([[0.0, 0.0, 1.0],
                    [0.0, 1.0, 0.0],
                    [-1.0, 0.0, 0.0]])


class DHRow(NamedTuple):
    """One modified D-H row: alpha_{i-1} [rad], a_{i-1} [m], d_i [m], theta offset [rad], type.

    Revolute: theta_i = q_i + theta_offset, d_i constant. Prismatic: theta_i =
    theta_offset, d_i = q_i + d (the d entry is then a constant offset).
    """

    alpha: float
    a: float
    d: float
    theta_offset: float
    joint_type: str


class UnreachablePoseError(ValueError):
    """A pose the arm cannot reach; ``constraint`` names the joint or condition that fails."""

    def __init__(self, constraint: str, message: str):
        super().__init__(f"unreachable pose ({constraint}): {message}")
        self.constraint = constraint


def dh_table(geometry: ArmGeometry = ARM_GEOMETRY) -> List[DHRow]:
    """Modified D-H rows of the 9 physical joints theta1..theta5, d6, theta7..theta9.

    Table II rows 1..5 then Table I rows 6..9, with the geometry's numbers [m, rad].
    """
    g = geometry
    return [
        DHRow(0.0, 0.0, 0.0, 0.0, "R"),          # theta1 (vertical axis through the RCM)
        DHRow(-HALF_PI, g.a1, 0.0, 0.0, "R"),    # theta2
        DHRow(0.0, g.a2, 0.0, 0.0, "R"),         # theta3
        DHRow(0.0, g.a3, 0.0, 0.0, "R"),         # theta4
        DHRow(0.0, g.a4, 0.0, 0.0, "R"),         # theta5
        DHRow(HALF_PI, 0.0, 0.0, 0.0, "P"),      # d6 along the shaft
        DHRow(0.0, 0.0, g.d7, 0.0, "R"),         # theta7 shaft roll
        DHRow(-HALF_PI, 0.0, 0.0, -HALF_PI, "R"),  # theta8 wrist pitch (theta8 - 90 deg)
        DHRow(HALF_PI, g.a8, 0.0, 0.0, "R"),     # theta9 wrist yaw
    ]


def _check_q(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (N_JOINTS,):
        raise ValueError(f"q must have shape (9,) [theta1..theta5 rad, d6 m, theta7..theta9 rad], got {q.shape}")
    return q


def _dh_matrix(alpha: float, a: float, d: float, theta: float) -> np.ndarray:
    """Rot_x(alpha) Trans_x(a) Rot_z(theta) Trans_z(d) as one 4x4 [m]."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([[ct, -st, 0.0, a],
                     [st * ca, ct * ca, -sa, -sa * d],
                     [st * sa, ct * sa, ca, ca * d],
                     [0.0, 0.0, 0.0, 1.0]])


def link_transforms(q, geometry: ArmGeometry = ARM_GEOMETRY) -> List[np.ndarray]:
    """Frames 1..9 in the base frame: list of nine 4x4 homogeneous transforms [m].

    q: (9,) joint vector [theta1..theta5 rad, d6 m, theta7..theta9 rad].
    """
    q = _check_q(q)
    frames = []
    T = np.eye(4)
    for qi, row in zip(q, dh_table(geometry)):
        if row.joint_type == "R":
            A = _dh_matrix(row.alpha, row.a, row.d, qi + row.theta_offset)
        else:
            A = _dh_matrix(row.alpha, row.a, row.d + qi, row.theta_offset)
        T = T @ A
        frames.append(T)
    return frames


def tip_transform(q, geometry: ArmGeometry = ARM_GEOMETRY) -> np.ndarray:
    """Nozzle tip frame in the base frame, 4x4 [m]: z_tip along the nozzle, out of it."""
    T9 = link_transforms(q, geometry)[-1]
    T = np.eye(4)
    T[:3, :3] = T9[:3, :3] @ R_9_TIP
    T[:3, 3] = T9[:3, 3] + geometry.nozzle_length * T9[:3, 0]
    return T


def forward_kinematics(q, geometry: ArmGeometry = ARM_GEOMETRY) -> Tuple[np.ndarray, np.ndarray]:
    """Nozzle tip position p_tip (3,) [m] and rotation R_tip (3, 3) [1] in the base frame.

    q: (9,) joint vector [theta1..theta5 rad, d6 m, theta7..theta9 rad].
    """
    T = tip_transform(q, geometry)
    return T[:3, 3].copy(), T[:3, :3].copy()


def tip_jacobian(q, geometry: ArmGeometry = ARM_GEOMETRY) -> np.ndarray:
    """Geometric Jacobian (6, 9) of the tip: rows [v (m/s); omega (rad/s)] per unit joint rate."""
    frames = link_transforms(q, geometry)
    p_tip = tip_transform(q, geometry)[:3, 3]
    J = np.zeros((6, N_JOINTS))
    for i, (T, kind) in enumerate(zip(frames, JOINT_TYPES)):
        z, o = T[:3, 2], T[:3, 3]
        if kind == "R":
            J[:3, i] = np.cross(z, p_tip - o)
            J[3:, i] = z
        else:
            J[:3, i] = z
    return J


def _wrap(angle):
    """Angle(s) wrapped to (-pi, pi] [rad]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def _first_failure(bad: np.ndarray) -> str:
    """' (sample k)' for a batch, '' for a single pose."""
    return f" (sample {int(np.flatnonzero(bad.reshape(-1))[0])})" if bad.ndim else ""


class IntracorporealSolution(NamedTuple):
    """Table I joints for tip pose(s): virtual gamma, lambda [rad]; insertion depth [m]
    (RCM to the wrist pitch axis); theta7, theta8, theta9 [rad]. Arrays for a batch."""

    gamma: np.ndarray
    lam: np.ndarray
    depth: np.ndarray
    theta7: np.ndarray
    theta8: np.ndarray
    theta9: np.ndarray


def intracorporeal_ik(p_tip, R_tip, geometry: ArmGeometry = ARM_GEOMETRY) -> IntracorporealSolution:
    """Closed-form IK of the intracorporeal chain (RCM frame as base, Table I).

    p_tip (..., 3) [m], R_tip (..., 3, 3) [1] in the base frame (a leading batch axis is
    allowed). Branches: x8 points along +(o9 - RCM) projected normal to z9, the wrist
    branch with depth cos(theta8) + a8 > 0, i.e. |theta8| up to a little over pi/2 (the
    other would fold the wrist back over the shaft). The lambda branch is the one with lambda in (-pi, 0], which puts the
    instrument holder on the arm's side of the theta1 axis (x1 side), where the planar
    chain can reach it.
    """
    g = geometry
    p = np.asarray(p_tip, dtype=float)
    R = np.asarray(R_tip, dtype=float)
    x9 = R[..., :, 2]                  # nozzle axis
    z9 = -R[..., :, 0]                 # yaw axis
    o9 = p - g.nozzle_length * x9
    r = o9 - g.rcm_position
    r_perp = r - _dot(r, z9)[..., None] * z9   # part of RCM->o9 perpendicular to the yaw axis
    k = np.sqrt(_dot(r_perp, r_perp))
    if np.any(k < 1e-9):
        raise UnreachablePoseError("theta8", "the wrist yaw axis points at the RCM (pitch undefined)"
                                   + _first_failure(k < 1e-9))
    x8 = r_perp / k[..., None]
    shaft = o9 - g.a8 * x8 - g.rcm_position   # RCM -> wrist pitch axis o8
    depth = np.sqrt(_dot(shaft, shaft))
    if np.any(depth < 1e-9):
        raise UnreachablePoseError("d6", "the wrist pitch axis would sit at the RCM" + _first_failure(depth < 1e-9))
    z7 = shaft / depth[..., None]
    y7 = np.cross(z9, x8)              # = z8, the pitch axis
    x7 = np.cross(y7, z7)
    theta8 = np.arctan2(_dot(x8, x7), _dot(x8, z7))
    theta9 = np.arctan2(_dot(x9, y7), _dot(x9, x8))
    # z6 = z7 = (sin(lam) cos(gamma), sin(lam) sin(gamma), cos(lam)), lam in (-pi, 0]
    lam = -np.arccos(np.clip(z7[..., 2], -1.0, 1.0))
    sin_lam = np.sin(lam)
    if np.any(np.abs(sin_lam) < 1e-12):
        raise UnreachablePoseError("gamma", "the shaft is parallel to the theta1 axis (gamma undefined)"
                                   + _first_failure(np.abs(sin_lam) < 1e-12))
    gamma = np.arctan2(-z7[..., 1], -z7[..., 0])   # sin(lam) < 0
    cg, sg, cl = np.cos(gamma), np.sin(gamma), np.cos(lam)
    x6 = np.stack([cg * cl, sg * cl, -sin_lam], axis=-1)
    y6 = np.cross(z7, x6)
    theta7 = np.arctan2(_dot(x7, y6), _dot(x7, x6))
    return IntracorporealSolution(gamma, lam, depth, theta7, theta8, theta9)


def extracorporeal_ik(gamma, lam, geometry: ArmGeometry = ARM_GEOMETRY) -> np.ndarray:
    """theta1..theta5 (..., 5) [rad] realising the virtual joints gamma, lambda [rad] (Table II).

    theta1 = gamma (RCM on the theta1 axis). In frame-1 plane coordinates (u along x1,
    w along z1) a link at joint-angle sum phi points along (cos(phi), -sin(phi)), the
    shaft along (sin(lam), cos(lam)); the holder (frame-5 origin) sits rcm_distance before
    the RCM; theta2 + theta3 = link3_angle; (a2, a4) is a two-link problem to the holder;
    theta5 closes the angle sum to lambda. Angles wrapped to (-pi, pi].
    """
    g = geometry
    gamma = np.asarray(gamma, dtype=float)
    lam = np.asarray(lam, dtype=float)
    # holder minus the start of link 4's two-link problem, in (u, -w): standard 2R coordinates
    dx = -g.rcm_distance * np.sin(lam) - g.a1 - g.a3 * math.cos(g.link3_angle)
    dy = -(g.rcm_height - g.rcm_distance * np.cos(lam)) - g.a3 * math.sin(g.link3_angle)
    c = (dx * dx + dy * dy - g.a2 ** 2 - g.a4 ** 2) / (2.0 * g.a2 * g.a4)
    bad = np.abs(c) > 1.0
    if np.any(bad):
        dist = np.hypot(dx, dy).reshape(-1)[np.flatnonzero(bad.reshape(-1))[0]]
        raise UnreachablePoseError(
            "theta2/theta4", f"the links a2, a4 cannot reach the instrument holder (distance {dist:.4f} m "
                             f"outside [{abs(g.a2 - g.a4):.4f}, {g.a2 + g.a4:.4f}] m)" + _first_failure(bad))
    beta = g.elbow * np.arccos(c)
    theta2 = np.arctan2(dy, dx) - np.arctan2(g.a4 * np.sin(beta), g.a2 + g.a4 * np.cos(beta))
    phi4 = theta2 + beta
    return _wrap(np.stack([gamma, theta2, g.link3_angle - theta2, phi4 - g.link3_angle, lam - phi4], axis=-1))


def check_joint_limits(q, geometry: ArmGeometry = ARM_GEOMETRY) -> None:
    """Raise UnreachablePoseError naming the first joint outside its limits [rad, m].

    q: (9,) or (N, 9).
    """
    q = np.asarray(q, dtype=float)
    lo, hi = np.asarray(geometry.joint_lower), np.asarray(geometry.joint_upper)
    bad = (q < lo) | (q > hi)
    if np.any(bad):
        flat = bad.reshape(-1, N_JOINTS)
        sample = int(np.flatnonzero(flat.any(axis=1))[0])
        i = int(np.flatnonzero(flat[sample])[0])
        value = q.reshape(-1, N_JOINTS)[sample, i]
        where = f" at sample {sample}" if q.ndim > 1 else ""
        raise UnreachablePoseError(JOINT_NAMES[i], f"{JOINT_NAMES[i]} = {value:.6g} outside its limits "
                                                   f"[{lo[i]}, {hi[i]}]{where}")


def inverse_kinematics(p_tip, R_tip, geometry: ArmGeometry = ARM_GEOMETRY,
                       q_near: Optional[Sequence[float]] = None, check_limits: bool = True) -> np.ndarray:
    """Joint vector q (9,) [rad, m] placing the nozzle tip at p_tip [m] with rotation R_tip.

    A batch p_tip (N, 3), R_tip (N, 3, 3) gives q (N, 9), read as a path: theta7 is made
    continuous along it. Revolute angles are returned inside the 2 pi window centred on
    their limit range. q_near: optional previous solution; theta7 (whose range is wider
    than 2 pi) is shifted by multiples of 2 pi to the value nearest to it (continuity along
    a path). Raises UnreachablePoseError naming the joint or constraint that fails (limits
    checked unless check_limits is False).
    """
    R = np.asarray(R_tip, dtype=float)
    if R.shape[-2:] != (3, 3) or np.any(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)) > 1e-9) \
            or np.any(np.linalg.det(R) < 0):
        raise ValueError("R_tip must be 3x3 rotation matrices [1]")
    p = np.asarray(p_tip, dtype=float)
    if p.shape != R.shape[:-1]:
        raise ValueError(f"p_tip [m] shape {p.shape} does not match R_tip shape {R.shape}")
    g = geometry
    s = intracorporeal_ik(p, R, g)
    q = np.empty(p.shape[:-1] + (N_JOINTS,))
    q[..., :5] = extracorporeal_ik(s.gamma, s.lam, g)
    q[..., 5] = s.depth - g.d7 + g.rcm_distance
    q[..., 6], q[..., 7], q[..., 8] = s.theta7, s.theta8, s.theta9
    mid = 0.5 * (np.asarray(g.joint_lower) + np.asarray(g.joint_upper))
    revolute = np.array([kind == "R" for kind in JOINT_TYPES])
    q[..., revolute] = mid[revolute] + _wrap(q[..., revolute] - mid[revolute])
    if q.ndim == 2:
        q[:, 6] = np.unwrap(q[:, 6])
    if q_near is not None:
        first = q[..., 6] if q.ndim == 1 else q[0, 6]
        q[..., 6] += 2.0 * math.pi * round((float(q_near[6]) - float(first)) / (2.0 * math.pi))
    if check_limits:
        check_joint_limits(q, g)
    return q
