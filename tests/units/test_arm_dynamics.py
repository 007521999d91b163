"""Arm dynamics (units.arm_dynamics, units.arm_fmu) against independent mathematics.

The rigid-body terms come from pinocchio; every check here is computed without it:
the link frames from units.arm_kinematics.link_transforms (numpy product of modified-D-H
matrices), Jacobians by cross products, the potential energy from the link COMs, the
Coriolis vector from Christoffel symbols of finite-differenced D(q), energy from scipy's
solve_ivp, the closed loop against the analytic critically damped response, the wrist
spring against a brentq root of the scalar balance.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from units import arm_dynamics as dyn
from units.arm_fmu import ArmUnit, tool_frame
from units.arm_kinematics import dh_table, forward_kinematics, link_transforms
from units.arm_parameters import ARM_DYNAMICS, ARM_GEOMETRY, JOINT_NAMES, ArmDynamicsParameters
from units.coupling import COUPLING, disturbance_torque

N = dyn.N_RIGID
GRAVITY = np.asarray(ARM_GEOMETRY.gravity)
ROWS = dh_table(ARM_GEOMETRY)
INERTIALS = dyn.link_inertials(ROWS, ARM_DYNAMICS)
ROTOR = np.asarray(ARM_DYNAMICS.gear_ratio) ** 2 * np.asarray(ARM_DYNAMICS.rotor_inertia)
RK4 = dyn.rk4_step  # unpatched, for the tests that count fallbacks


@pytest.fixture(scope="module")
def body():
    return dyn.ArmRigidBody(ROWS, ARM_DYNAMICS, ARM_GEOMETRY.gravity, tool_frame(ARM_GEOMETRY))


def random_q(rng, count):
    """Joint vectors theta1..theta5 in (-pi, pi), d6 in its stroke."""
    q = rng.uniform(-math.pi, math.pi, size=(count, N))
    q[:, 5] = rng.uniform(ARM_GEOMETRY.joint_lower[5], ARM_GEOMETRY.joint_upper[5], size=count)
    return q


def frames(q6):
    """Frames 1..6 in the base frame from the kinematics module (wrist straight)."""
    return link_transforms(np.concatenate([q6, np.zeros(3)]), ARM_GEOMETRY)[:N]


def com_positions(q6):
    return [T[:3, :3] @ link.com + T[:3, 3] for T, link in zip(frames(q6), INERTIALS)]


def potential(q6):
    """V = -sum m_i g . p_ci [J]."""
    return -sum(link.mass * GRAVITY @ p for link, p in zip(INERTIALS, com_positions(q6)))


def jacobian_sum_mass_matrix(q6):
    """D = sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i, Jacobians by cross products."""
    T = frames(q6)
    D = np.zeros((N, N))
    for i, link in enumerate(INERTIALS):
        R = T[i][:3, :3]
        p_c = R @ link.com + T[i][:3, 3]
        Jv = np.zeros((3, N))
        Jw = np.zeros((3, N))
        for j in range(i + 1):
            z, o = T[j][:3, 2], T[j][:3, 3]
            if ROWS[j].joint_type == "R":
                Jv[:, j] = np.cross(z, p_c - o)
                Jw[:, j] = z
            else:
                Jv[:, j] = z
        D += link.mass * Jv.T @ Jv + Jw.T @ R @ link.inertia @ R.T @ Jw
    return D


def test_pinocchio_frames_match_kinematics(body):
    import pinocchio as pin

    rng = np.random.default_rng(1)
    for q in random_q(rng, 5):
        pin.forwardKinematics(body.model, body.data, q)
        for i, T in enumerate(frames(q)):
            np.testing.assert_allclose(body.data.oMi[i + 1].homogeneous, T, atol=1e-12)
        q9 = np.concatenate([q, rng.uniform(-1.5, 1.5, 3)])
        p, R = forward_kinematics(q9, ARM_GEOMETRY)
        tip = dyn.tip_transform(body, q9)
        np.testing.assert_allclose(tip[:3, 3], p, atol=1e-12)
        np.testing.assert_allclose(tip[:3, :3], R, atol=1e-12)


def test_link_inertials_are_physical():
    masses = [link.mass for link in INERTIALS]
    assert all(3.0 <= m <= 5.0 for m in masses[:5])  # paper: 3-5 kg extracorporeal links
    assert masses[5] == pytest.approx(ARM_DYNAMICS.link_mass[5] + 0.2)  # + the 200 g wrist
    for link in INERTIALS:
        eig = np.linalg.eigvalsh(link.inertia)
        assert eig.min() > 0.0
        assert eig.max() <= eig.sum() - eig.max() + 1e-15  # triangle inequality of a rigid body


def test_mass_matrix_symmetric_positive_definite(body):
    rng = np.random.default_rng(2)
    for q in random_q(rng, 20):
        for rotor in (False, True):
            D = dyn.mass_matrix(body, q, rotor=rotor)
            np.testing.assert_allclose(D, D.T, atol=1e-14)
            assert np.linalg.eigvalsh(D).min() > 1e-4


def test_mass_matrix_equals_jacobian_sum(body):
    rng = np.random.default_rng(3)
    for q in random_q(rng, 10):
        D_ref = jacobian_sum_mass_matrix(q)
        np.testing.assert_allclose(dyn.mass_matrix(body, q, rotor=False), D_ref, atol=1e-12)
        np.testing.assert_allclose(dyn.mass_matrix(body, q), D_ref + np.diag(ROTOR), atol=1e-12)


def test_rotor_inertia_values():
    # G^2 I_rot = 100^2 * 1e-5 = 0.1 kg m^2 on the revolute joints, (2 pi / 4 mm)^2 * 1e-5 kg on d6
    np.testing.assert_allclose(ROTOR[:5], 0.1)
    assert ROTOR[5] == pytest.approx((2 * math.pi / 4e-3) ** 2 * 1e-5)


def test_dD_dt_minus_2C_is_skew_symmetric(body):
    rng = np.random.default_rng(4)
    eps = 1e-6
    for q in random_q(rng, 10):
        qd = rng.normal(size=N)
        dD = (dyn.mass_matrix(body, q + eps * qd) - dyn.mass_matrix(body, q - eps * qd)) / (2 * eps)
        S = dD - 2.0 * dyn.coriolis_matrix(body, q, qd)
        scale = np.abs(dD).max()
        assert np.abs(S + S.T).max() < 1e-7 * scale
        assert np.abs(S).max() > 1e-3 * scale  # not trivially zero


def test_coriolis_vector_from_christoffel_symbols(body):
    rng = np.random.default_rng(5)
    eps = 1e-6
    for q in random_q(rng, 5):
        qd = rng.normal(size=N)
        dD = np.empty((N, N, N))  # dD[k] = dD/dq_k
        for k in range(N):
            dq = np.zeros(N)
            dq[k] = eps
            dD[k] = (dyn.mass_matrix(body, q + dq) - dyn.mass_matrix(body, q - dq)) / (2 * eps)
        # c_k = sum_ij (dD_kj/dq_i - 1/2 dD_ij/dq_k) qd_i qd_j
        c_ref = np.einsum("ikj,i,j->k", dD, qd, qd) - 0.5 * np.einsum("kij,i,j->k", dD, qd, qd)
        c = dyn.coriolis(body, q, qd)
        np.testing.assert_allclose(c, c_ref, atol=1e-7 * np.abs(c_ref).max())
        np.testing.assert_allclose(dyn.coriolis_matrix(body, q, qd) @ qd, c, atol=1e-10)


def test_gravity_is_gradient_of_potential(body):
    rng = np.random.default_rng(6)
    eps = 1e-6
    for q in random_q(rng, 10):
        grad = np.empty(N)
        for k in range(N):
            dq = np.zeros(N)
            dq[k] = eps
            grad[k] = (potential(q + dq) - potential(q - dq)) / (2 * eps)
        np.testing.assert_allclose(dyn.gravity(body, q), grad, atol=1e-7)


def test_forward_dynamics_solves_the_equation_of_motion(body):
    rng = np.random.default_rng(7)
    for q in random_q(rng, 5):
        qd = rng.normal(size=N)
        tau = rng.normal(scale=20.0, size=N)
        rhs = tau - dyn.coriolis(body, q, qd) - dyn.gravity(body, q) - dyn.friction(body, qd)
        qdd_ref = np.linalg.solve(jacobian_sum_mass_matrix(q) + np.diag(ROTOR), rhs)
        np.testing.assert_allclose(dyn.forward_dynamics(body, q, qd, tau), qdd_ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(dyn.inverse_dynamics(body, q, qd, qdd_ref), tau, atol=1e-9)


def test_friction_law(body):
    v = np.array([1.0, -1.0, 0.5, -0.5, 2.0, 0.1])  # >> v_s: Coulomb level reached
    f = dyn.friction(body, v)
    expected = np.asarray(ARM_DYNAMICS.coulomb_friction) * np.sign(v) + np.asarray(ARM_DYNAMICS.viscous_friction) * v
    np.testing.assert_allclose(f, expected, rtol=1e-6)
    np.testing.assert_allclose(dyn.friction(body, -v), -f)  # odd
    np.testing.assert_allclose(dyn.friction(body, np.zeros(N)), 0.0)
    # at v = v_s the Coulomb part is tanh(1) = 76 % of F_c
    vs = np.asarray(ARM_DYNAMICS.friction_velocity)
    np.testing.assert_allclose(dyn.friction(body, vs) - np.asarray(ARM_DYNAMICS.viscous_friction) * vs,
                               math.tanh(1.0) * np.asarray(ARM_DYNAMICS.coulomb_friction))


def test_energy_conserved_in_free_frictionless_motion(body):
    free = body.without(friction=True)  # rotor inertia kept: it adds 1/2 G^2 I_rot qd^2

    def rhs(t, x):
        return np.concatenate([x[N:], dyn.forward_dynamics(free, x[:N], x[N:], np.zeros(N))])

    def energy(x):
        q, qd = x[:N], x[N:]
        return 0.5 * qd @ (jacobian_sum_mass_matrix(q) + np.diag(ROTOR)) @ qd + potential(q)

    x0 = np.concatenate([[0.3, -2.3, -1.9, 3.0, -1.9, 0.15], [0.5, -0.4, 0.6, 0.3, -0.8, 0.05]])
    sol = solve_ivp(rhs, (0.0, 0.6), x0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=False,
                    t_eval=np.linspace(0.0, 0.6, 13))
    assert sol.success
    energies = np.array([energy(x) for x in sol.y.T])
    kinetic = [0.5 * x[N:] @ dyn.mass_matrix(free, x[:N]) @ x[N:] for x in sol.y.T]
    assert max(kinetic) - min(kinetic) > 1.0  # gravity really exchanges energy [J]
    # drift at rtol 1e-11 is ~2e-10 J; at rtol 1e-6 it is ~6e-5 J: it follows the tolerance
    assert np.abs(energies - energies[0]).max() < 1e-10 * max(kinetic)
    # with friction on, the same motion dissipates: the energy never rises
    sol = solve_ivp(lambda t, x: np.concatenate([x[N:], dyn.forward_dynamics(body, x[:N], x[N:], np.zeros(N))]),
                    (0.0, 0.6), x0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=np.linspace(0.0, 0.6, 13))
    lossy = np.array([energy(x) for x in sol.y.T])
    assert np.all(np.diff(lossy) < 1e-9) and lossy[-1] < lossy[0] - 1.0


def test_unsaturated_closed_loop_is_the_analytic_critically_damped_response(body):
    gains = dyn.TrackingGains(ARM_DYNAMICS.ctrl_omega, 1.0)
    h = 1e-3
    mats = dyn.step_matrices(gains, h)
    q_cmd = np.array([0.1, -2.4, -1.8, 3.0, -1.9, 0.15])
    e0 = np.array([1e-3, -1e-3, 5e-4, 1e-3, -5e-4, 2e-4])  # small: no saturation
    x = np.concatenate([q_cmd + e0, np.zeros(N)])
    cmd = np.concatenate([q_cmd, np.zeros(2 * N)])
    w = gains.omega
    for k in range(1, 201):
        x = dyn.step_closed_loop(body, x, cmd, h, 4, gains, mats)
        t = k * h
        np.testing.assert_allclose(x[:N] - q_cmd, e0 * (1 + w * t) * math.exp(-w * t), atol=1e-12)
    # and the same through RK4 on the full dynamics (plant ABA + controller RNEA)
    x_rk = np.concatenate([q_cmd + e0, np.zeros(N)])
    q, qd = x_rk[:N], x_rk[N:]
    for _ in range(200):
        q, qd = dyn.rk4_step(body, gains, q, qd, q_cmd, np.zeros(N), np.zeros(N), h, 4)
    np.testing.assert_allclose(q, x[:N], atol=1e-11)


def test_exact_step_equals_fine_rk4_on_a_moving_command(body):
    gains = dyn.TrackingGains(40.0, 1.0)
    h = 1e-3
    mats = dyn.step_matrices(gains, h)
    q_cmd = np.array([0.1, -2.4, -1.8, 3.0, -1.9, 0.15])
    qd_cmd = np.array([0.05, -0.03, 0.02, 0.04, -0.05, 0.01])
    qdd_cmd = np.array([0.2, 0.1, -0.3, 0.1, 0.2, -0.05])
    x = np.concatenate([q_cmd + 1e-4, qd_cmd - 1e-3])
    cmd = np.concatenate([q_cmd, qd_cmd, qdd_cmd])
    exact = dyn.step_closed_loop(body, x, cmd, h, 1, gains, mats)
    q, qd = dyn.rk4_step(body, gains, x[:N], x[N:], q_cmd, qd_cmd, qdd_cmd, h, 50)
    np.testing.assert_allclose(exact, np.concatenate([q, qd]), atol=1e-13)


def test_controller_reaches_a_static_pose_and_respects_torque_limits(body):
    gains = dyn.TrackingGains(ARM_DYNAMICS.ctrl_omega, ARM_DYNAMICS.ctrl_zeta)
    h = 1e-3
    mats = dyn.step_matrices(gains, h)
    q_start = np.array([0.1, -2.4, -1.8, 3.0, -1.9, 0.15])
    q_goal = q_start + np.array([0.4, -0.3, 0.3, 0.3, -0.4, 0.08])  # a large step: saturates
    cmd = np.concatenate([q_goal, np.zeros(2 * N)])
    x = np.concatenate([q_start, np.zeros(N)])
    n_sub = dyn.auto_substeps(body, gains, q_start, h)
    peak = np.zeros(N)
    for _ in range(1500):
        q, qd = x[:N], x[N:]
        tau = dyn.control_torque(body, gains, q, qd, q_goal, np.zeros(N), np.zeros(N))
        assert np.all(np.abs(tau) <= body.tau_max * (1 + 1e-12))
        peak = np.maximum(peak, np.abs(tau))
        x = dyn.step_closed_loop(body, x, cmd, h, n_sub, gains, mats)
    assert np.any(peak >= body.tau_max * (1 - 1e-9))  # the limit was really reached
    np.testing.assert_allclose(x[:N], q_goal, atol=1e-8)
    np.testing.assert_allclose(x[N:], 0.0, atol=1e-6)
    # held at the pose, the torque is the gravity torque (static equilibrium)
    np.testing.assert_allclose(dyn.control_torque(body, gains, q_goal, np.zeros(N), q_goal, np.zeros(N),
                                                  np.zeros(N)), dyn.gravity(body, q_goal), atol=1e-9)


def test_saturated_acceleration_is_forward_dynamics_of_clipped_torque(body):
    gains = dyn.TrackingGains(40.0, 1.0)
    q = np.array([0.1, -2.4, -1.8, 3.0, -1.9, 0.15])
    qd = np.array([0.1, 0.0, -0.1, 0.0, 0.2, 0.0])
    q_ref = q + 0.5
    a = dyn.closed_loop_acceleration(body, gains, q, qd, q_ref, np.zeros(N), np.zeros(N))
    tau = dyn.control_torque(body, gains, q, qd, q_ref, np.zeros(N), np.zeros(N))
    assert np.any(np.abs(tau) == body.tau_max)
    np.testing.assert_allclose(a, dyn.forward_dynamics(body, q, qd, tau), atol=1e-12)


def test_saturation_mask_names_the_joints_over_their_limit(body):
    """Bit i of the mask is set exactly when |inverse_dynamics(a_ref)_i| > tau_max_i."""
    q = np.array([0.1, -2.4, -1.8, 3.0, -1.9, 0.15])
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(200):
        qd = rng.normal(0.0, 0.3, N)
        a_ref = rng.normal(0.0, 1.0, N) * rng.choice([1.0, 30.0, 300.0])
        tau = dyn.inverse_dynamics(body, q, qd, a_ref)
        expected = sum(1 << i for i in range(N) if abs(tau[i]) > body.tau_max[i])
        mask = dyn.saturation_mask(body, q, qd, a_ref)
        assert mask == expected
        seen.add(mask == 0)
    assert seen == {True, False}  # both cases drawn


def test_step_reports_the_saturation_it_falls_back_on(body):
    """step_closed_loop_saturation: the state of step_closed_loop bit for bit, mask 0 while
    the exact branch runs, the start or end check's joints when it falls back to RK4."""
    gains = dyn.TrackingGains(40.0, 1.0)
    h = 1e-3
    mats = dyn.step_matrices(gains, h)
    q = np.array([0.1, -2.4, -1.8, 3.0, -1.9, 0.15])
    x = np.concatenate([q, np.zeros(N)])
    for offset, saturates in ((1e-3, False), (0.3, True)):
        cmd = np.concatenate([q + offset, np.zeros(2 * N)])
        x1, mask = dyn.step_closed_loop_saturation(body, x, cmd, h, 1, gains, mats)
        assert x1.tobytes() == dyn.step_closed_loop(body, x, cmd, h, 1, gains, mats).tobytes()
        assert mask == (dyn.start_saturation_mask(body, x, cmd, mats) | dyn.end_saturation_mask(body, x1, cmd, h, mats))
        assert (mask != 0) == saturates


def test_wrist_spring_equilibrium_matches_brentq():
    """theta8 of the arm-coupling loop: K (theta - theta_cmd) = tau_dis(theta)."""
    pressure = 3.0e5  # [Pa], a few hundred kPa at the wrist (MODEL-NOTES)
    r, length = COUPLING.radius8, COUPLING.length8
    for stiffness, theta_cmd in ((0.249, 1.3), (0.003, 1.3), (0.003, 0.2), (0.249, -0.8)):
        def balance(th, stiffness=stiffness, theta_cmd=theta_cmd):
            return stiffness * (th - theta_cmd) - disturbance_torque(th, pressure, r, length)

        root = brentq(balance, theta_cmd - 2.0, theta_cmd + 2.0, xtol=1e-15)
        assert abs(root) < abs(theta_cmd)  # the pressure straightens the wrist
        # Jacobi iteration between the two FMUs' algebraic outputs (contraction |tau'|/K < 1)
        theta = theta_cmd
        for _ in range(400):
            theta = dyn.wrist_equilibrium(theta_cmd, disturbance_torque(theta, pressure, r, length), stiffness)
        assert theta == pytest.approx(root, abs=1e-10)


def test_dynamic_wrist_option_matches_ode_and_settles():
    J, b, K, h = 2e-6, 1e-3, 0.249, 1e-3
    phi = dyn.wrist_transition(J, b, K, h)
    x = np.array([0.01, 0.0])
    sol = solve_ivp(lambda t, y: [y[1], -(b * y[1] + K * y[0]) / J], (0.0, 5 * h), x, method="DOP853",
                    rtol=1e-12, atol=1e-15, t_eval=[5 * h])
    np.testing.assert_allclose(np.linalg.matrix_power(phi, 5) @ x, sol.y[:, -1], atol=1e-12)
    assert np.abs(np.linalg.matrix_power(phi, 1000) @ x).max() < 1e-12  # settles to equilibrium


def test_dynamic_wrist_step_follows_a_ramp_command_exactly():
    J, b, K, h = 2e-6, 1e-3, 0.003, 1e-3
    theta_cmd, rate, tau = 1.3, 0.8, -1e-3
    phi = dyn.wrist_transition(J, b, K, h)
    def f(t, y):
        return [y[1], (K * (theta_cmd + rate * t - y[0]) + tau - b * y[1]) / J]

    sol = solve_ivp(f, (0.0, h), [1.25, -0.1], method="DOP853", rtol=1e-12, atol=1e-14)
    got = dyn.wrist_step(1.25, -0.1, theta_cmd, rate, tau, K, b, phi, h)
    np.testing.assert_allclose(got, sol.y[:, -1], rtol=1e-9, atol=1e-12)


def test_adapter_extrapolates_the_wrist_command_with_its_rate():
    arm = _arm(**Q_CMD, theta8_dot_cmd=0.5, tau_dis8=-1e-3)
    arm.exit_initialization_mode()
    arm.do_step(0.0, 1e-3)
    assert arm.theta8 == pytest.approx(1.3 + 0.5e-3 - 1e-3 / 0.249, abs=1e-15)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="K"):
        dyn.wrist_equilibrium(0.0, 1e-3, 0.0)
    with pytest.raises(ValueError, match="link_mass"):
        dataclasses.replace(ARM_DYNAMICS, link_mass=(4.0, 4.0, -1.0, 4.0, 4.0, 3.0))
    with pytest.raises(ValueError, match="6 values"):
        ArmDynamicsParameters(gear_ratio=(100.0,) * 5)
    with pytest.raises(ValueError, match="omega"):
        dyn.TrackingGains(0.0, 1.0)
    body = dyn.ArmRigidBody(ROWS, ARM_DYNAMICS, ARM_GEOMETRY.gravity)
    with pytest.raises(ValueError, match="shape"):
        dyn.mass_matrix(body, np.zeros(5))
    with pytest.raises(ValueError, match="joint type"):
        dyn.ArmRigidBody([r._replace(joint_type="R") for r in ROWS], ARM_DYNAMICS)


# -- the adapter, in-process and as a built FMU -----------------------------------------
def _arm(**params):
    arm = ArmUnit(instance_name="arm")
    for k, v in params.items():
        setattr(arm, k, v)
    return arm


Q_CMD = dict(zip([f"{n}_cmd" for n in JOINT_NAMES], [0.1, -2.4, -1.8, 3.0, -1.9, 0.15, 0.3, 1.3, -0.2]))


def test_adapter_starts_at_the_commanded_pose_and_holds_it():
    arm = _arm(**Q_CMD, tau_dis8=-2e-3, tau_dis9=1e-3, K=0.249, K9=0.003)
    arm.exit_initialization_mode()
    q = np.array([getattr(arm, n) for n in JOINT_NAMES])
    expected = np.array(list(Q_CMD.values()))
    expected[7] += -2e-3 / 0.249  # theta8 = theta8_cmd + tau_dis8 / K8 (K8 defaults to K)
    expected[8] += 1e-3 / 0.003   # theta9 with its own K9
    np.testing.assert_allclose(q, expected, atol=1e-15)
    p, R = forward_kinematics(q, ARM_GEOMETRY)
    np.testing.assert_allclose([arm.x_tip, arm.y_tip, arm.z_tip], p, atol=1e-12)
    np.testing.assert_allclose([[getattr(arm, f"R{i}{j}") for j in (1, 2, 3)] for i in (1, 2, 3)], R, atol=1e-12)
    for k in range(200):  # at rest under gravity: the controller holds the pose
        arm.do_step(k * 1e-3, 1e-3)
    np.testing.assert_allclose([getattr(arm, n) for n in JOINT_NAMES], expected, atol=1e-12)


def test_adapter_dynamic_wrist_option_settles_to_the_spring_equilibrium():
    arm = _arm(**Q_CMD, wrist_inertia=2e-6, wrist_damping=1e-3)
    arm.exit_initialization_mode()
    assert arm.theta8 == Q_CMD["theta8_cmd"]  # starts at rest at its equilibrium (tau_dis8 = 0)
    arm.tau_dis8 = -2e-3
    arm.do_step(0.0, 1e-3)
    first = arm.theta8
    assert Q_CMD["theta8_cmd"] - 2e-3 / 0.249 < first < Q_CMD["theta8_cmd"]  # lags the massless spring
    for k in range(1, 200):
        arm.do_step(k * 1e-3, 1e-3)
    assert arm.theta8 == pytest.approx(Q_CMD["theta8_cmd"] - 2e-3 / 0.249, abs=1e-12)


def test_adapter_tracks_the_raster_path_without_saturating(monkeypatch):
    """3 s of the real path (units.path) across its first U-turn (the largest joint jerk,
    ~50 rad/s^3, near t = 8.5 s), at h = 1 ms, commands and rates as the path FMU gives
    them: the tip stays within 1 % of the 0.4 mm stand-off of the FK of the command (no
    disturbance), and the controller never saturates."""
    from units.path import planned_path

    path, traj = planned_path()
    fallbacks = []
    monkeypatch.setattr(dyn, "rk4_step", lambda *a, **k: fallbacks.append(1) or RK4(*a, **k))
    h, t0 = 1e-3, path.params.dwell + 4.0
    q, qd, qdd = traj(t0)
    arm = _arm(**{f"{n}_cmd": float(v) for n, v in zip(JOINT_NAMES, q)})
    arm.exit_initialization_mode()
    arm._x[N:] = qd[:N]  # already moving with the path (the FMU itself starts at rest)
    worst = 0.0
    for k in range(3000):
        q, qd, qdd = traj(t0 + k * h)
        for n, a, b, c in zip(JOINT_NAMES, q, qd, np.concatenate([qdd[:N], np.zeros(3)])):
            setattr(arm, f"{n}_cmd", float(a))
            setattr(arm, f"{n}_dot_cmd", float(b))
            if n in JOINT_NAMES[:N]:
                setattr(arm, f"{n}_ddot_cmd", float(c))
        arm.do_step(t0 + k * h, h)
        p_des, _ = forward_kinematics(traj(t0 + (k + 1) * h)[0], ARM_GEOMETRY)
        worst = max(worst, float(np.linalg.norm([arm.x_tip - p_des[0], arm.y_tip - p_des[1], arm.z_tip - p_des[2]])))
    assert not fallbacks
    assert worst < 0.01 * 0.4e-3


def _track_cubic_command(derivative_estimate: int, h: float, jerk: float = 0.2, duration: float = 1.0) -> float:
    """theta2 error q - r at t = duration under the command r = r0 + jerk t^3 / 6."""
    arm = _arm(**Q_CMD, derivative_estimate=derivative_estimate)
    arm.exit_initialization_mode()
    r0 = Q_CMD["theta2_cmd"]
    steps = round(duration / h)
    for k in range(steps):
        t = k * h
        arm.theta2_cmd, arm.theta2_dot_cmd, arm.theta2_ddot_cmd = r0 + jerk * t ** 3 / 6, jerk * t * t / 2, jerk * t
        arm.do_step(t, h)
    return arm.theta2 - (r0 + jerk * duration ** 3 / 6)


def test_derivative_estimate_removes_the_first_order_tracking_error():
    """Command r = r0 + j t^3/6 from rest at r0 (so the exact reference tracks with e = 0).
    Holding qdd_cmd over a step, the reference acceleration falls short by j s on
    [0, h], mean j h/2, so after the transient e -> -j h / (2 K_p) (first order in h;
    exactly the fixed point of the step map below).
    With the jerk estimated from successive qdd_cmd inputs the only error left is the
    first step's (no previous input yet): -j h^3/6 at t = h, decaying as the critically
    damped closed loop from there, far below the first-order one."""
    from scipy.linalg import expm

    jerk, omega = 0.2, ARM_DYNAMICS.ctrl_omega
    kp, kd = omega ** 2, 2 * ARM_DYNAMICS.ctrl_zeta * omega
    for h in (1e-3, 2e-3):
        held = _track_cubic_command(0, h, jerk)
        # per step the error (vs the true r) follows Phi = expm(A h), then loses the Taylor
        # remainder d = (j h^3/6, j h^2/2): its fixed point e* = -(I - Phi)^-1 d
        phi = expm(np.array([[0.0, 1.0], [-kp, -kd]]) * h)
        fixed_point = -np.linalg.solve(np.eye(2) - phi, [jerk * h ** 3 / 6, jerk * h ** 2 / 2])
        assert held == pytest.approx(fixed_point[0], rel=1e-6)
        assert held == pytest.approx(-jerk * h / (2 * kp), rel=0.06)  # its leading term
        estimated = _track_cubic_command(1, h, jerk)
        # first-step error (e, e') = (-j h^3/6, -j h^2/2) evolving as (1 + w t) e^{-w t} terms: bound it
        bound = (jerk * h ** 3 / 6 + jerk * h ** 2 / 2 * 1.0) * math.exp(-omega * (1.0 - h)) * (1 + omega)
        assert abs(estimated) <= bound + 1e-13  # + rounding of ~1000 steps at |theta2| = 2.4 rad


@pytest.mark.parametrize("estimate", [0, 1])
def test_wrist_command_extrapolated_with_its_estimated_acceleration(estimate):
    """theta8_cmd = c0 + a t^2/2 with its exact rate a t, no torque: the massless wrist sits
    at the command extrapolated to the step end. Held rate: c(t + h) - a h^2/2 (the
    Taylor remainder). Rate and acceleration (estimated from the last two rates, exact for
    a linear rate): c(t + h) itself, from the second step on."""
    a, h, c0 = 3.0, 2e-3, Q_CMD["theta8_cmd"]
    arm = _arm(**Q_CMD, derivative_estimate=estimate)
    arm.exit_initialization_mode()
    for k in range(50):
        t = k * h
        arm.theta8_cmd, arm.theta8_dot_cmd = c0 + 0.5 * a * t * t, a * t
        arm.do_step(t, h)
    exact = c0 + 0.5 * a * (50 * h) ** 2
    expected_gap = 0.0 if estimate else -0.5 * a * h * h
    assert arm.theta8 - exact == pytest.approx(expected_gap, abs=1e-14)


def test_adapter_state_survives_pickle():
    arm = _arm(**Q_CMD)
    arm.exit_initialization_mode()
    arm.theta2_cmd += 0.01
    arm.do_step(0.0, 1e-3)
    blob = arm._fmu_state_to_bytes(arm._get_fmu_state())
    outputs = []
    for _ in range(2):
        arm._set_fmu_state(arm._fmu_state_from_bytes(blob))
        for k in range(20):
            arm.do_step((k + 1) * 1e-3, 1e-3)
        outputs.append([arm.theta2, arm.x_tip, arm.z_tip])
    assert outputs[0] == outputs[1]
    assert outputs[0][0] != Q_CMD["theta2_cmd"]  # it moved


def test_adapter_rejects_bad_parameters():
    """fmi2ExitInitializationMode logs the bad parameter as an error (the Python-host shim makes
    that the call's status, tests/fmukit/test_python_host.py); a step after it fails."""
    for bad, name in (({"K": 0.0}, "K"), ({"integrator": "euler"}, "integrator"), ({"K8": -1.0}, "K8")):
        arm = _arm(**bad)
        arm.exit_initialization_mode()
        errors = [m.msg for m in arm.log_queue if m.status.name == "error"]
        assert len(errors) == 1 and f"arm parameter {name} = " in errors[0], errors
        with pytest.raises(RuntimeError, match=name):
            arm.do_step(0.0, 1e-3)


def test_adapter_integrators_agree_on_a_moving_command():
    """integrator='rk4' (full dynamics every step) against the default exact stepping."""
    arms = [_arm(**Q_CMD, integrator=i, substeps=4) for i in ("exact", "rk4")]
    for arm in arms:
        arm.exit_initialization_mode()
    for k in range(300):
        t = k * 1e-3
        for arm in arms:
            arm.theta2_cmd, arm.theta2_dot_cmd, arm.theta2_ddot_cmd = -2.4 + 0.1 * math.sin(t), 0.1 * math.cos(t), \
                -0.1 * math.sin(t)
            arm.d6_cmd, arm.d6_dot_cmd = 0.15 + 0.01 * t, 0.01
            arm.do_step(t, 1e-3)
    a, b = ([getattr(arm, n) for n in JOINT_NAMES + ("x_tip", "y_tip", "z_tip")] for arm in arms)
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_built_fmu_through_fmpy(fmu_dir, open_fmu):
    opened = open_fmu(fmu_dir / "arm.fmu", "arm")
    slave, vr = opened.slave, opened.vr
    names = set(vr)
    for n in JOINT_NAMES:
        assert {f"{n}_cmd", n} <= names
    assert {"tau_dis8", "tau_dis9", "x_tip", "y_tip", "z_tip", "R11", "R33", "theta1_ddot_cmd", "d6_dot_cmd"} <= names
    slave.setReal([vr[k] for k in Q_CMD], list(Q_CMD.values()))
    slave.exitInitializationMode()
    out = [vr[n] for n in JOINT_NAMES]
    np.testing.assert_allclose(slave.getReal(out), list(Q_CMD.values()), atol=1e-15)
    slave.setReal([vr["tau_dis8"]], [-1e-3])
    slave.doStep(0.0, 1e-3)
    assert slave.getReal([vr["theta8"]])[0] == pytest.approx(1.3 - 1e-3 / 0.249, abs=1e-15)
    # rollback as the strong-coupling master does it: state saved, steps, state restored
    slave.setReal([vr["theta2_cmd"], vr["theta2_dot_cmd"]], [-2.39, 0.2])
    state = slave.getFMUstate()
    watch = [vr[n] for n in ("theta2", "d6", "theta8", "x_tip", "R23")]
    runs = []
    for _ in range(2):
        slave.setFMUstate(state)
        for k in range(10):
            slave.doStep((k + 1) * 1e-3, 1e-3)
        runs.append(slave.getReal(watch))
    assert runs[0] == runs[1] and runs[0][0] != Q_CMD["theta2_cmd"]
    slave.freeFMUstate(state)
    slave.terminate()
