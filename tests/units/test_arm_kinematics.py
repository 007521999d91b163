"""Kinematics of the 9-joint arm against independent mathematics.

The reference FK below is written from the paper's Tables I and II directly (the alphas,
the -90 deg offset of theta8) as a product of elementary transforms
Rot_x(alpha) Trans_x(a) Rot_z(theta) Trans_z(d), vectorised over samples; it shares no
code with units.arm_kinematics.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from units.arm_kinematics import (UnreachablePoseError, dh_table, extracorporeal_ik, forward_kinematics,
                                  inverse_kinematics, link_transforms, tip_jacobian)
from units.arm_parameters import ARM_GEOMETRY, ArmGeometry
from units.path import planned_path

G = ARM_GEOMETRY
DEG = math.pi / 180.0


def rot_x(a):
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    T = np.zeros(a.shape + (4, 4))
    T[..., 0, 0] = 1.0; T[..., 3, 3] = 1.0
    T[..., 1, 1] = c; T[..., 1, 2] = -s; T[..., 2, 1] = s; T[..., 2, 2] = c
    return T


def rot_z(a):
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    T = np.zeros(a.shape + (4, 4))
    T[..., 2, 2] = 1.0; T[..., 3, 3] = 1.0
    T[..., 0, 0] = c; T[..., 0, 1] = -s; T[..., 1, 0] = s; T[..., 1, 1] = c
    return T


def trans(axis, d):
    d = np.asarray(d, dtype=float)
    T = np.zeros(d.shape + (4, 4))
    T[..., [0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
    T[..., axis, 3] = d
    return T


def reference_chain(q, g: ArmGeometry = G):
    """Frames 1..9 and the tip, from the paper's tables (modified D-H), q (N, 9) -> (N, 4, 4) each."""
    q = np.atleast_2d(q)
    zero = np.zeros(len(q))
    # (alpha_{i-1}, a_{i-1}, d_i, theta_i): Table II rows 1..5, Table I rows 6..9
    rows = [
        (0.0, 0.0, zero, q[:, 0]),
        (-90 * DEG, g.a1, zero, q[:, 1]),
        (0.0, g.a2, zero, q[:, 2]),
        (0.0, g.a3, zero, q[:, 3]),
        (0.0, g.a4, zero, q[:, 4]),
        (90 * DEG, 0.0, q[:, 5], zero),
        (0.0, 0.0, zero + g.d7, q[:, 6]),
        (-90 * DEG, 0.0, zero, q[:, 7] - 90 * DEG),
        (90 * DEG, g.a8, zero, q[:, 8]),
    ]
    T = np.broadcast_to(np.eye(4), (len(q), 4, 4))
    frames = []
    for alpha, a, d, theta in rows:
        T = T @ rot_x(zero + alpha) @ trans(0, zero + a) @ rot_z(theta) @ trans(2, d)
        frames.append(T)
    # tip: along x9 by the nozzle length; tip axes z = x9, y = y9, x = -z9 (rotation about y9 by +90 deg)
    c, s = math.cos(90 * DEG), math.sin(90 * DEG)
    rot_y90 = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])
    tool = trans(0, zero + g.nozzle_length) @ rot_y90
    return frames, T @ tool


def random_reachable_q(rng, n):
    """Joint vectors whose theta1..theta5 satisfy the RCM constraints (from random gamma, lambda)."""
    gamma = rng.uniform(-0.5, 2.0, n)
    lam = rng.uniform(-150 * DEG, -30 * DEG, n)
    q = np.empty((n, 9))
    q[:, :5] = extracorporeal_ik(gamma, lam, G)
    q[:, 5] = rng.uniform(0.03, 0.25, n)
    q[:, 6] = rng.uniform(-3.0, 3.0, n)
    q[:, 7:] = rng.uniform(-1.4, 1.4, (n, 2))
    return q


def test_tool_axes_follow_frame_9():
    # tip frame of the project's FK against frame 9 of the independent D-H product:
    # z_tip = x9 (out of the nozzle), y_tip = y9, x_tip = -z9, tip = o9 + L x9
    rng = np.random.default_rng(11)
    fixed = np.array([[0.0] * 9, [0.3, -0.5, 2.0, -1.0, -2.4, 0.1, 0.7, 0.9, -0.6],
                      [-1.0, 0.4, -0.3, 1.2, 0.2, 0.05, -2.5, -1.3, 1.4]])
    q = np.vstack([fixed, random_reachable_q(rng, 5)])
    frames, _ = reference_chain(q)
    for k in range(len(q)):
        T9 = frames[-1][k]
        x9, y9, z9, o9 = T9[:3, 0], T9[:3, 1], T9[:3, 2], T9[:3, 3]
        p, R = forward_kinematics(q[k])
        np.testing.assert_allclose(R[:, 2], x9, atol=1e-14, rtol=0)
        np.testing.assert_allclose(R[:, 1], y9, atol=1e-14, rtol=0)
        np.testing.assert_allclose(R[:, 0], -z9, atol=1e-14, rtol=0)
        np.testing.assert_allclose(p, o9 + G.nozzle_length * x9, atol=1e-14, rtol=0)


def test_dh_table_matches_paper_tables():
    table = dh_table(G)
    alphas = [0, -90, 0, 0, 0, 90, 0, -90, 90]
    a = [0, G.a1, G.a2, G.a3, G.a4, 0, 0, 0, G.a8]
    offsets = [0, 0, 0, 0, 0, 0, 0, -90, 0]
    assert [row.joint_type for row in table] == list("RRRRRPRRR")
    for row, al, ai, off in zip(table, alphas, a, offsets):
        assert row.alpha == pytest.approx(al * DEG, abs=1e-15)
        assert row.a == pytest.approx(ai, abs=1e-15)
        assert row.theta_offset == pytest.approx(off * DEG, abs=1e-15)
    assert table[6].d == G.d7
    assert min(G.a1, G.a2, G.a3, G.a4) > 0.25  # paper: extracorporeal links > 250 mm


def test_fk_matches_independent_dh_product():
    rng = np.random.default_rng(3)
    q = rng.uniform(-3.0, 3.0, (50, 9))
    q[:, 5] = rng.uniform(-0.1, 0.4, 50)
    frames, tip = reference_chain(q)
    for k in range(len(q)):
        mine = link_transforms(q[k])
        for i in range(9):
            np.testing.assert_allclose(mine[i], frames[i][k], atol=1e-14, rtol=0)
        p, R = forward_kinematics(q[k])
        np.testing.assert_allclose(p, tip[k, :3, 3], atol=1e-14, rtol=0)
        np.testing.assert_allclose(R, tip[k, :3, :3], atol=1e-14, rtol=0)


def test_straight_wrist_continues_the_shaft():
    # theta8 = theta9 = 0: the nozzle is the shaft's continuation, tip = o7 + (a8 + L) z7
    q = np.array([0.3, -0.5, 2.0, -1.0, -2.4, 0.1, 0.7, 0.0, 0.0])
    frames = link_transforms(q)
    p, R = forward_kinematics(q)
    z7, o7 = frames[6][:3, 2], frames[6][:3, 3]
    np.testing.assert_allclose(p, o7 + (G.a8 + G.nozzle_length) * z7, atol=1e-15)
    np.testing.assert_allclose(R[:, 2], z7, atol=1e-15)


def test_rcm_constraints_hold_for_any_gamma_lambda():
    rng = np.random.default_rng(5)
    q = random_reachable_q(rng, 200)
    frames, _ = reference_chain(q)
    o5, z6 = frames[4][:, :3, 3], frames[5][:, :3, 2]
    v = G.rcm_position - o5
    along = np.einsum("ni,ni->n", v, z6)
    off_line = np.linalg.norm(v - along[:, None] * z6, axis=1)
    assert off_line.max() < 1e-12                            # shaft line through the RCM
    np.testing.assert_allclose(along, G.rcm_distance, atol=1e-12)  # constraint 1
    np.testing.assert_allclose(np.cos(q[:, 1] + q[:, 2]), math.cos(G.link3_angle), atol=1e-12)  # constraint 2
    np.testing.assert_allclose(np.sin(q[:, 1] + q[:, 2]), math.sin(G.link3_angle), atol=1e-12)


def test_ik_recovers_random_joint_vectors():
    rng = np.random.default_rng(7)
    q = random_reachable_q(rng, 300)
    _, tip = reference_chain(q)
    q_ik = inverse_kinematics(tip[:, :3, 3], tip[:, :3, :3], check_limits=False)
    diff = q_ik - q
    diff[:, [0, 1, 2, 3, 4, 6, 7, 8]] = np.angle(np.exp(1j * diff[:, [0, 1, 2, 3, 4, 6, 7, 8]]))  # mod 2 pi
    assert np.abs(diff).max() < 1e-10


def _rotation_angle(Ra, Rb):
    """Angle [rad] of Ra^T Rb, accurate near 0 (from the skew part)."""
    E = np.swapaxes(Ra, -1, -2) @ Rb
    w = np.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]], -1)
    return np.arcsin(np.clip(0.5 * np.linalg.norm(w, axis=-1), 0, 1))


def test_fk_of_ik_equals_pose_at_every_path_sample():
    path, trajectory = planned_path()
    positions, rotations, _, _ = path.pose(trajectory.times)
    q = trajectory.samples
    _, tip = reference_chain(q)                 # independent FK, every sample
    assert np.abs(tip[:, :3, 3] - positions).max() < 1e-9
    assert _rotation_angle(tip[:, :3, :3], rotations).max() < 1e-9
    for k in range(0, len(q), 97):               # and the module's FK on a subset
        p, R = forward_kinematics(q[k])
        assert np.abs(p - positions[k]).max() < 1e-9
        assert _rotation_angle(R, rotations[k]) < 1e-9


def test_shaft_passes_through_rcm_at_every_path_sample():
    _, trajectory = planned_path()
    frames, _ = reference_chain(trajectory.samples)
    o6, z6 = frames[5][:, :3, 3], frames[5][:, :3, 2]
    v = G.rcm_position - o6
    off_line = np.linalg.norm(v - np.einsum("ni,ni->n", v, z6)[:, None] * z6, axis=1)
    assert off_line.max() < 1e-9


def test_path_respects_joint_limits():
    _, trajectory = planned_path()
    q = trajectory.samples
    assert np.all(q >= np.array(G.joint_lower)) and np.all(q <= np.array(G.joint_upper))


def test_tip_jacobian_matches_finite_differences():
    q = np.array([0.9, -1.0, 3.0, -1.1, -2.5, 0.06, 1.5, 1.0, 0.4])
    J = tip_jacobian(q)
    h = 1e-6
    for i in range(9):
        dq = np.zeros(9); dq[i] = h
        p1, R1 = forward_kinematics(q + dq)
        p0, R0 = forward_kinematics(q - dq)
        np.testing.assert_allclose(J[:3, i], (p1 - p0) / (2 * h), atol=1e-8)
        W = (R1 - R0) / (2 * h) @ forward_kinematics(q)[1].T     # skew(omega)
        np.testing.assert_allclose(J[3:, i], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)


def test_unreachable_joint_limit_is_named():
    q = np.array([0.9, -1.0, 3.0, -1.1, -2.5, 0.06, 1.5, 0.4, 1.9])   # theta9 = 1.9 > 1.75
    q[:5] = extracorporeal_ik(0.9, -1.5)
    p, R = forward_kinematics(q)
    np.testing.assert_allclose(inverse_kinematics(p, R, check_limits=False)[8], 1.9, atol=1e-12)
    with pytest.raises(UnreachablePoseError, match="theta9") as info:
        inverse_kinematics(p, R)
    assert info.value.constraint == "theta9"


def test_unreachable_depth_is_named():
    # a tip 1 m from the RCM needs d6 far beyond its 0.30 m stroke
    q = np.array([0.5, 0, 0, 0, 0, 0.9, 0.2, 0.3, -0.2])
    q[:5] = extracorporeal_ik(0.5, -1.2)
    p, R = forward_kinematics(q)
    with pytest.raises(UnreachablePoseError, match="d6") as info:
        inverse_kinematics(p, R)
    assert info.value.constraint == "d6"


def test_unreachable_holder_is_named():
    # with 0.2 m links the planar chain reaches at most 0.4 m, but the holder of a shaft
    # pointing almost straight up is sqrt(0.47^2 + 0.15^2) ~ 0.49 m from the start of link 4
    short = dataclasses.replace(G, a2=0.2, a4=0.2)
    with pytest.raises(UnreachablePoseError, match="theta2/theta4"):
        extracorporeal_ik(0.3, -0.05, short)


def test_unreachable_yaw_axis_through_rcm():
    # yaw axis z9 = -x_tip pointing at the RCM: pitch undefined
    rcm = G.rcm_position
    R = np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])   # x_tip = -x0, z_tip = -z0
    o9 = rcm + np.array([0.05, 0.0, 0.0])                      # o9 - rcm along z9 = +x0
    p = o9 + G.nozzle_length * R[:, 2]
    with pytest.raises(UnreachablePoseError, match="theta8"):
        inverse_kinematics(p, R)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="a2"):
        ArmGeometry(a2=-0.1)
    with pytest.raises(ValueError, match="shape"):
        forward_kinematics(np.zeros(8))
    with pytest.raises(ValueError, match="rotation"):
        inverse_kinematics(np.zeros(3), 2.0 * np.eye(3))
