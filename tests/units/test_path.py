"""The dome raster, its joint trajectory, Q_ref and the path FMU, against independent maths."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from units.arm_kinematics import inverse_kinematics
from units.arm_parameters import ARM_GEOMETRY as G
from units.path import FLOW_PULSED, PATH_PARAMETERS, FlowSchedule, PathParameters, RasterPath, planned_path

P = PATH_PARAMETERS
#: documented bound on the commanded joint accelerations (docs/arm-kinematics-and-path.md)
MAX_JOINT_ACCEL = 15.0   # rad/s^2 (revolute)
MAX_D6_ACCEL = 0.5       # m/s^2


@pytest.fixture(scope="module")
def plan():
    return planned_path()


@pytest.fixture(scope="module")
def samples(plan):
    path, trajectory = plan
    positions, rotations, normals, yz = path.pose(trajectory.times)
    return trajectory.times, positions, rotations, normals, yz


def test_sphere_through_apex_and_square_corners():
    # the dome: 5 mm tall over the square, its rim through the square's corners
    R = P.sphere_radius
    assert R == pytest.approx(0.1275, abs=1e-12)
    corner = np.array([R - P.dome_height, 0.5 * P.side, 0.5 * P.side])
    assert np.linalg.norm(corner) == pytest.approx(R, abs=1e-12)


def test_tip_at_standoff_along_normal_and_nozzle_into_dome(plan, samples):
    path, _ = plan
    _, positions, rotations, normals, _ = samples
    apex = G.rcm_position + np.asarray(P.apex_from_rcm)
    centre = apex - np.array([P.sphere_radius, 0.0, 0.0])    # sphere centre below the apex
    radial = positions - centre
    dist = np.linalg.norm(radial, axis=1)
    np.testing.assert_allclose(dist - P.sphere_radius, P.standoff, atol=1e-12)
    outward = radial / dist[:, None]
    np.testing.assert_allclose(normals, outward, atol=1e-12)
    np.testing.assert_allclose(rotations[:, :, 2], -outward, atol=1e-12)        # nozzle into the dome
    eye = np.einsum("nji,njk->nik", rotations, rotations)
    np.testing.assert_allclose(eye, np.broadcast_to(np.eye(3), eye.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-12)


def test_raster_covers_the_square(samples):
    _, positions, _, normals, _ = samples
    apex = G.rcm_position + np.asarray(P.apex_from_rcm)
    surface = positions - P.standoff * normals
    y, z = surface[:, 1] - apex[1], surface[:, 2] - apex[2]
    half = 0.5 * P.side
    assert y.min() == pytest.approx(-half, abs=1e-6) and y.max() == pytest.approx(half, abs=1e-6)
    assert z.min() == pytest.approx(-half, abs=1e-12) and z.max() == pytest.approx(half, abs=1e-12)
    # 21 rows, pitch apart: the z values where the path runs straight along y
    rows = np.unique(np.round(z[np.abs(np.gradient(z)) < 1e-12] / P.pitch, 9))
    np.testing.assert_allclose(rows * P.pitch, -half + P.pitch * np.arange(P.n_rows), atol=1e-12)


def test_speed_and_length(plan):
    path, _ = plan
    t = np.linspace(path.t_start + P.ramp, path.duration - P.ramp, 200001)
    yz = path.planar_point(path.arc_length(t))
    speed = np.linalg.norm(np.diff(yz, axis=0), axis=1) / np.diff(t)
    np.testing.assert_allclose(speed, P.speed, rtol=1e-5)   # chord/arc error in the turns only
    t_all = np.linspace(0.0, path.duration, 400001)
    yz_all = path.planar_point(path.arc_length(t_all))
    polyline = np.linalg.norm(np.diff(yz_all, axis=0), axis=1).sum()
    assert polyline == pytest.approx(path.length, rel=1e-7)
    assert path.duration == pytest.approx(P.dwell + path.length / P.speed + P.ramp, rel=1e-12)
    assert 100.0 < path.duration < 130.0                      # "about 2 minutes"
    # at rest during the dwell and after the end
    assert np.all(path.arc_length(np.array([0.0, 0.5 * P.dwell, P.dwell])) == 0.0)
    assert path.arc_length(path.duration + 1.0) == path.length


def test_turns_are_smooth_u_turns(plan):
    path, _ = plan
    # curvature from the planar path by finite differences: continuous, zero where a turn
    # meets a row, max pi S'(1/2) / L_t = pi * 15/8 / L_t in the turn's middle
    s0 = path.seg_start[1]
    s = np.linspace(s0 - 1e-3, s0 + path.turn_length + 1e-3, 4001)
    yz = path.planar_point(s)
    d1 = np.gradient(yz, s, axis=0)
    d2 = np.gradient(d1, s, axis=0)
    kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])[2:-2]
    assert kappa.max() == pytest.approx(math.pi * 15 / 8 / path.turn_length, rel=1e-3)
    assert np.abs(np.diff(kappa)).max() < 0.01 * kappa.max()       # no curvature jump
    end = path.planar_point(s0 + path.turn_length)
    start = path.planar_point(s0)
    np.testing.assert_allclose(end - start, [0.0, P.pitch], atol=1e-13)  # same y, next row


def test_joint_rates_and_accelerations_match_exact_ik(plan):
    path, trajectory = plan
    # central differences of the exact IK, independent of the spline
    t = np.linspace(path.t_start + 0.2, path.duration - 0.2, 301)
    h = 1e-3
    q = [inverse_kinematics(*path.pose(t + k * h)[:2]) for k in (-1, 0, 1)]
    qd_fd = (q[2] - q[0]) / (2 * h)
    qdd_fd = (q[2] - 2 * q[1] + q[0]) / h ** 2
    spline = [trajectory(tk) for tk in t]
    np.testing.assert_allclose(np.array([s[0] for s in spline]), q[1], atol=1e-7)
    np.testing.assert_allclose(np.array([s[1] for s in spline]), qd_fd, atol=2e-4)
    np.testing.assert_allclose(np.array([s[2] for s in spline]), qdd_fd, atol=0.05)


def test_interpolated_pose_and_commands_stay_on_the_exact_path(plan):
    # the FMU outputs come from the spline table: worst case is mid-way between samples
    path, trajectory = plan
    t = 0.5 * (trajectory.times[1:] + trajectory.times[:-1])[::3]
    positions, rotations, normals, _ = path.pose(t)
    q_exact = inverse_kinematics(positions, rotations)
    for k, tk in enumerate(t):
        p, R, n = trajectory.pose(tk)
        assert np.abs(p - positions[k]).max() < 1e-10
        assert np.abs(R - rotations[k]).max() < 1e-9
        assert np.abs(n - normals[k]).max() < 1e-9
        assert np.abs(trajectory(tk)[0] - q_exact[k]).max() < 1e-8


def test_joint_accelerations_bounded(plan):
    path, trajectory = plan
    t = np.linspace(0.0, path.duration + 1.0, 40001)
    qdd = np.array([trajectory(tk)[2] for tk in t])
    assert np.all(np.isfinite(qdd))
    revolute = [0, 1, 2, 3, 4, 6, 7, 8]
    assert np.abs(qdd[:, revolute]).max() < MAX_JOINT_ACCEL
    assert np.abs(qdd[:, 5]).max() < MAX_D6_ACCEL
    # at rest in the dwell and after the end
    for tk in (0.0, 0.5 * P.dwell, path.duration + 0.5):
        _, qd, qdd_k = trajectory(tk)
        assert np.abs(qd).max() < 1e-9 and np.abs(qdd_k).max() < 1e-6


def test_theta8_matches_bend_angle_on_the_centre_row(plan):
    # on the row z = 0 the bend is pure pitch (theta9 = 0): theta8 is the angle between the
    # shaft (RCM -> wrist centre, which lies (a8 + L) above the tip along n) and -n
    path, _ = plan
    y = np.linspace(-0.025, 0.025, 51)
    yz = np.stack([y, np.zeros_like(y)], axis=1)
    p, R, n = path.tip_pose(yz)
    q = inverse_kinematics(p, R)
    wrist = p + (G.a8 + G.nozzle_length) * n
    shaft = wrist - G.rcm_position
    shaft /= np.linalg.norm(shaft, axis=1)[:, None]
    bend = np.arccos(np.einsum("ni,ni->n", shaft, -n))
    np.testing.assert_allclose(q[:, 8], 0.0, atol=1e-12)
    np.testing.assert_allclose(q[:, 7], bend, atol=1e-12)
    # placement (paper Sec. IV): ~1.3 rad at the centre, ~0.2 rad at the near edge
    assert q[25, 7] == pytest.approx(1.3, abs=0.05)
    assert q[-1, 7] == pytest.approx(0.2, abs=0.05)


def test_constant_and_pulsed_flow_reference(plan):
    path, trajectory = plan
    t = trajectory.times
    constant = path.q_ref(t)
    assert np.all(constant[t < path.duration] == P.q_nominal)
    assert np.all(path.q_ref(np.array([path.duration, path.duration + 5.0])) == 0.0)
    pulsed_path = RasterPath(dataclasses.replace(P, flow_pattern=FLOW_PULSED))
    q = pulsed_path.q_ref(t)
    positions, _, normals, _ = pulsed_path.pose(t)
    apex = G.rcm_position + np.asarray(P.apex_from_rcm)
    surface = positions - P.standoff * normals
    inside = (np.abs(surface[:, 1] - apex[1]) < 0.5 * P.centre_square) & \
             (np.abs(surface[:, 2] - apex[2]) < 0.5 * P.centre_square)
    running = t < path.duration
    # the rows on the square's edge (z = +-10 mm) are printed (strict inequality); rounding
    # decides there, so leave out points within 1 nm of the edge
    a = 0.5 * P.centre_square
    edge = (np.abs(np.abs(surface[:, 1] - apex[1]) - a) < 1e-9) | (np.abs(np.abs(surface[:, 2] - apex[2]) - a) < 1e-9)
    inside &= ~edge
    running &= ~edge
    assert inside.any() and (~inside & running).any()
    assert np.all(q[inside] == 0.0)
    assert np.all(q[~inside & running] == P.q_nominal)


@pytest.mark.parametrize("pattern", [0, FLOW_PULSED])
def test_flow_schedule_equals_the_analytic_flow_reference(pattern):
    """The path FMU's table of Q_ref jumps against RasterPath.q_ref at 20 000 random times
    (away from the jumps by more than the bisection tolerance), and the number of jumps
    against the geometry: two per row that crosses the centre square, plus the path's end."""
    path = RasterPath(dataclasses.replace(P, flow_pattern=pattern))
    schedule = FlowSchedule(path)
    t = np.random.default_rng(7).uniform(-1.0, path.duration + 5.0, 20000)
    jumps = np.array(schedule.times)
    far = np.min(np.abs(t[:, None] - jumps[None, :]), axis=1) > 1e-9
    assert far.sum() > 19000
    np.testing.assert_array_equal([schedule(x) for x in t[far]], path.q_ref(t[far]))
    a = 0.5 * P.centre_square
    rows_z = path.seg_point[path.seg_kind == 0, 1]
    crossing = int(np.sum(np.abs(rows_z) < a)) if pattern == FLOW_PULSED else 0
    assert len(schedule.times) == 2 * crossing + 1
    assert schedule.times[-1] == path.duration and schedule(path.duration) == 0.0
    assert schedule.jumps_between(0.0, path.duration) == schedule.times[:-1]


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="pitch"):
        PathParameters(pitch=3e-3)       # does not divide 50 mm
    with pytest.raises(ValueError, match="speed"):
        PathParameters(speed=0.0)
    with pytest.raises(ValueError, match="flow_pattern"):
        PathParameters(flow_pattern=2)


def test_path_fmu_outputs(fmu_dir):
    from fmpy import read_model_description, simulate_fmu
    fmu = str(fmu_dir / "path.fmu")
    names = {v.name for v in read_model_description(fmu).modelVariables if v.causality == "output"}
    joints = ["theta1", "theta2", "theta3", "theta4", "theta5", "d6", "theta7", "theta8", "theta9"]
    expected = {f"{j}_cmd" for j in joints} | {f"{j}_dot_cmd" for j in joints[:6]} \
        | {f"{j}_ddot_cmd" for j in joints[:6]} | {"x_des", "y_des", "z_des", "n_x", "n_y", "n_z", "Q_ref"} \
        | {f"R{i}{j}_des" for i in (1, 2, 3) for j in (1, 2, 3)}
    assert expected <= names
    params = dataclasses.replace(P, flow_pattern=FLOW_PULSED, speed=20e-3)
    path, trajectory = planned_path(params)
    result = simulate_fmu(fmu, stop_time=path.duration + 2.0, output_interval=0.5, step_size=0.5,
                          start_values={"flow_pattern": 1, "speed": 20e-3},
                          output=["theta8_cmd", "d6_dot_cmd", "x_des", "R33_des", "n_y", "Q_ref", "path_done"])
    for row in result[::17]:
        t = row["time"]
        q, qd, _ = trajectory(t)
        position, rotation, normal, _ = path.pose(t)
        assert row["theta8_cmd"] == pytest.approx(q[7], abs=1e-12)
        assert row["d6_dot_cmd"] == pytest.approx(qd[5], abs=1e-12)
        assert row["x_des"] == pytest.approx(position[0], abs=1e-10)   # table interpolation
        assert row["R33_des"] == pytest.approx(rotation[2, 2], abs=1e-9)
        assert row["n_y"] == pytest.approx(normal[1], abs=1e-9)
        assert row["Q_ref"] == pytest.approx(path.q_ref(t), abs=0)
    assert result["path_done"][-1] == 1 and result["path_done"][0] == 0
