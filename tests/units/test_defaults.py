"""Every unit alone, with its defaults: what a collaborator sees who opens one of our FMUs
in a tool and presses run (fmpy.simulate_fmu with no inputs and no parameters).

* The start values come from the parameter modules the path and the units use
  (units.path.START_COMMAND / START_Q_REF, units.extruder.START_STATE / START_OUTPUTS).
* Along every connection of the scenarios the downstream input starts at what the
  upstream unit outputs at its own defaults (one documented exception).
* Each FMU runs over its DefaultExperiment: the arm holds the path's start pose, the
  extruder charges from rest as its circuit equations say, the path runs the raster, the
  algebraic units give their start outputs; no output is NaN.
* A command the arm cannot hold within its effort limits shows in the outputs saturated
  and saturated_joints and is logged once as a warning.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from scipy.integrate import solve_ivp

from master.engine import loading
from master.engine.request import RunRequest
from units import arm_dynamics as dyn
from tests.helpers import unit_fmus
from units.arm_fmu import tool_frame
from units.arm_kinematics import dh_table, forward_kinematics
from units.arm_parameters import ARM_DYNAMICS, ARM_GEOMETRY, JOINT_NAMES
from units.coupling import COUPLING, disturbance_torque
from units.extruder import EXTRUDER, START_OUTPUTS, START_STATE, linearised_resistances
from units.flow_controller import FLOW_CONTROLLER
from units.adapter_base import DEFAULT_START, DEFAULT_STEP, DEFAULT_STOP
from units.path import PATH_DURATION, PATH_PARAMETERS, START_COMMAND, START_Q_REF, RasterPath, planned_path

SCENARIO = unit_fmus.PROJECT_DIR / "scenarios" / "quick.yaml"
FMI_WARNING = 1  # fmi2Status


def run_alone(fmu_dir, unit, **options):
    """fmpy.simulate_fmu of one unit over its DefaultExperiment (no inputs, no parameters
    unless options say), with the FMU's log messages as (status, category, message)."""
    messages = []
    result = simulate_fmu(str(unit_fmus.fmu_path(unit, fmu_dir)), debug_logging=True,
                          logger=lambda env, name, status, category, message: messages.append(
                              (status, category.decode(), message.decode())), **options)
    return result, messages


def start_values(fmu_dir, unit):
    """name -> start value of every input, as the FMU's modelDescription.xml declares it."""
    md = read_model_description(str(unit_fmus.fmu_path(unit, fmu_dir)))
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "input"}


def assert_no_nan(result, unit):
    for name in result.dtype.names:
        assert not np.isnan(result[name].astype(float)).any(), f"{unit}.{name} is NaN"


def assert_no_warning(messages, unit):
    assert [m for m in messages if m[0] >= FMI_WARNING] == [], f"{unit} logged {messages}"


# -- where the start values come from --------------------------------------------------------
def test_every_fmu_has_the_papers_default_experiment(fmu_dir):
    """Every FMU we build (Python units and C twins): start 0, the paper's 1 ms step, and a
    stop that covers the paper's cases (the default raster, 111.08 s with its dwell)."""
    assert DEFAULT_STEP == 1e-3 and DEFAULT_START == 0.0 and DEFAULT_STOP >= PATH_DURATION
    for unit in [*unit_fmus.ADAPTERS, *unit_fmus.TWINS]:
        de = read_model_description(str(unit_fmus.fmu_path(unit, fmu_dir))).defaultExperiment
        assert de is not None, unit
        assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, DEFAULT_STOP, 1e-3), unit


def test_start_command_is_the_paths_first_command_at_rest():
    """START_COMMAND is the path FMU's first output (the trajectory's first sample, bit for
    bit), at rest: rates and accelerations 0; Q_ref starts at the nominal flow, which is
    the extruder's linearisation point."""
    path, trajectory = planned_path(PATH_PARAMETERS)
    q, rate, accel = trajectory(0.0)
    assert tuple(q.tolist()) == START_COMMAND
    assert not rate.any() and not accel.any()
    assert START_Q_REF == float(path.q_ref(0.0)) == PATH_PARAMETERS.q_nominal == EXTRUDER.Q_nominal
    assert PATH_DURATION == path.duration


def test_every_connected_input_starts_at_the_upstream_units_default_output(fmu_dir):
    """For each connection of scenarios/quick.yaml (the paper cases extend it): the input's
    start value equals the upstream unit's output after initialisation with its defaults.
    The extruder's Q_in is the exception: alone it is pushed at the nominal flow (the
    operating point it is linearised about); in the loop the controller's first command is
    (f + k_p) Q_ref against the extruder at rest."""
    scenario = loading.load(RunRequest(SCENARIO, fmu_dir=fmu_dir))
    units = [spec.name for spec in scenario.units]
    first = {}
    for unit in units:
        result, _ = run_alone(fmu_dir, unit, stop_time=1e-3, output_interval=1e-3)
        first[unit] = {name: float(result[name][0]) for name in result.dtype.names}
    starts = {unit: start_values(fmu_dir, unit) for unit in units}
    exceptions = {("flow_controller", "Q_in", "extruder", "Q_in")}
    checked = 0
    for c in scenario.connections:
        upstream, start = first[c.src_unit][c.src_var], starts[c.dst_unit][c.dst_var]
        if (c.src_unit, c.src_var, c.dst_unit, c.dst_var) in exceptions:
            assert start == EXTRUDER.Q_nominal
            assert upstream == pytest.approx((FLOW_CONTROLLER.feedforward + FLOW_CONTROLLER.gain) * START_Q_REF)
            continue
        # pythonfmu writes 16 significant digits: the start may differ from the float by 1 ulp
        assert start == pytest.approx(upstream, rel=1e-15, abs=0.0), c.key
        checked += 1
    assert checked == len(scenario.connections) - len(exceptions)


# -- the arm -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def body():
    return dyn.ArmRigidBody(dh_table(ARM_GEOMETRY), ARM_DYNAMICS, ARM_GEOMETRY.gravity, tool_frame(ARM_GEOMETRY))


def test_start_pose_is_held_within_the_effort_limits(body):
    """At rest at the start pose the controller's torque is the gravity load alone (RNEA at
    q' = q'' = 0, friction 0 at rest): well inside every limit, so it never saturates."""
    g = dyn.gravity(body, np.array(START_COMMAND[:dyn.N_RIGID]))
    assert np.max(np.abs(g) / body.tau_max) < 0.5


@pytest.mark.parametrize("integrator", ["exact", "rk4"])
def test_arm_alone_holds_the_start_pose(fmu_dir, body, integrator):
    """The arm over its DefaultExperiment (the paper cases' 112 s), no inputs; the rk4 integrator
    set as the one parameter of the second run.

    Tolerance: none. The initial state is the command at rest and the command is constant
    with zero rate and acceleration, so the tracking error starts at e = e' = 0; unsaturated,
    the computed torque cancels the dynamics exactly (the plant and the controller are the
    same model), so e'' + K_d e' + K_p e = 0 keeps e = 0 for all t. Numerically nothing
    rounds either: the exact integrator adds Phi(h) @ 0 = 0 and h * 0 to q_cmd, RK4 sees
    a_ref = 0 at every stage; the massless wrist sits at theta_cmd + 0 / K. So the joints
    stay at the command bit for bit, and the tip at its forward kinematics."""
    options = {} if integrator == "exact" else {"start_values": {"integrator": "rk4"}}
    md = read_model_description(str(unit_fmus.fmu_path("arm", fmu_dir)))
    assert float(md.defaultExperiment.stopTime) == DEFAULT_STOP
    result, messages = run_alone(fmu_dir, "arm", **options)
    assert result["time"][-1] == pytest.approx(DEFAULT_STOP)
    assert_no_nan(result, "arm")
    assert_no_warning(messages, "arm")
    for name, q in zip(JOINT_NAMES, START_COMMAND):
        assert (result[name] == q).all(), name
    assert not result["saturated"].any() and not result["saturated_joints"].any()
    # the tip: the (independent, numpy) kinematics of the start pose, which is the path's
    # desired start pose up to the IK's accuracy
    p_tip, r_tip = forward_kinematics(np.array(START_COMMAND), ARM_GEOMETRY)
    position, rotation, _, _ = RasterPath(PATH_PARAMETERS).pose(0.0)
    for k, c in enumerate("xyz"):
        assert np.abs(result[f"{c}_tip"] - p_tip[k]).max() < 1e-12
        assert np.abs(result[f"{c}_tip"] - position[k]).max() < 1e-9
    for i in range(3):
        for j in range(3):
            assert np.abs(result[f"R{i + 1}{j + 1}"] - r_tip[i, j]).max() < 1e-12
            assert np.abs(result[f"R{i + 1}{j + 1}"] - rotation[i, j]).max() < 1e-9


#: an outstretched pose inside the joint ranges: links 2..4 and the instrument reach out
#: horizontally, and theta2 cannot carry them (gravity about 89 N m against its 75 N m)
REACH_OUT = {"theta2": -0.4, "theta3": 0.9, "theta4": -1.4, "d6": 0.3}


def test_arm_reports_a_pose_it_cannot_hold(fmu_dir, body):
    """Commanded (and started) at REACH_OUT, the arm is at rest there, so the demanded torque
    is the gravity load g(q) (computed here by pinocchio's generalized gravity, not by the
    FMU's controller): every joint with |g| above its limit must be flagged from t = 0, one
    warning names the joints and the time, and the arm moves away (falls)."""
    q = np.array([REACH_OUT.get(n, v) for n, v in zip(JOINT_NAMES[:dyn.N_RIGID], START_COMMAND)])
    g = dyn.gravity(body, q)
    over = [i for i in range(dyn.N_RIGID) if abs(g[i]) > body.tau_max[i]]
    assert over == [1]  # theta2
    expected = sum(1 << i for i in over)
    result, messages = run_alone(fmu_dir, "arm", stop_time=0.2,
                                 start_values={f"{n}_cmd": v for n, v in REACH_OUT.items()})
    assert_no_nan(result, "arm")
    assert result["saturated"][0] == 1 and result["saturated_joints"][0] == expected
    assert result["saturated"][1] == 1 and result["saturated_joints"][1] == expected
    warnings = [m for m in messages if m[0] == FMI_WARNING]
    assert len(warnings) == 1, messages
    _, category, text = warnings[0]
    assert category == "logStatusWarning"
    assert "theta2" in text and "t = 0 s" in text and "theta1 " not in text
    assert f"{g[1]:.4g}" in text  # the demand at rest is the gravity load
    assert abs(result["theta2"][-1] - REACH_OUT["theta2"]) > 0.05  # it falls under the limited torque


def test_each_onset_of_saturation_is_logged_once():
    """Adapter level: a 0.3 rad jump of theta1_cmd saturates theta1 (flag 1 from the first
    step), the arm accelerates under the limited torque, coasts, brakes (saturated again)
    and settles (flag 0). One warning per onset (step with the flag going 0 -> 1), naming
    the joint and the time, up to MAX_SATURATION_WARNINGS; later onsets only in the outputs."""
    from tests.units.test_arm_dynamics import _arm
    from units.arm_fmu import MAX_SATURATION_WARNINGS

    arm = _arm(**{f"{n}_cmd": v for n, v in zip(JOINT_NAMES, START_COMMAND)})
    arm.exit_initialization_mode()
    assert arm.saturated == 0 and arm.saturated_joints == 0
    t, h, steps = 0.0, 1e-3, 400
    flags = []
    for k in range(8):  # jumps at t = 0, 0.4, 0.8, ... s, alternately up and down
        arm.theta1_cmd += 0.3 if k % 2 == 0 else -0.3
        for _ in range(steps):
            arm.do_step(t, h)
            t += h
            flags.append((arm.saturated, arm.saturated_joints))
        assert flags[-steps] == (1, 1) and flags[-1] == (0, 0)  # theta1 = bit 0
    onsets = [k for k in range(len(flags)) if flags[k][0] and (k == 0 or not flags[k - 1][0])]
    assert len(onsets) > MAX_SATURATION_WARNINGS
    warnings = [m.msg for m in arm.log_queue if m.status.name == "warning"]
    assert len(warnings) == MAX_SATURATION_WARNINGS
    for k, text in zip(onsets, warnings):
        assert text.startswith(f"arm: torque saturation from t = {k * h:.6g} s ") and "theta1 (" in text
    assert "Further onsets are not logged" in warnings[-1]
    assert not any("Further" in text for text in warnings[:-1])


# -- the extruder --------------------------------------------------------------------------------
def test_extruder_alone_charges_from_rest(fmu_dir):
    """Defaults: at rest (START_STATE: gauge 0 Pa, nothing displaced) with Q_in at the
    nominal flow, the open-loop charge. Reference: the circuit of units/extruder.py's
    docstring with its linearised resistances, integrated here by scipy's Radau (rtol
    1e-10) with the reservoir volume V_0r - Q t exact in time; and V_in = Q t exactly.

    Tolerance 1e-6 Q_nominal on Q_out and Q' (and the same relative to the final pressures):
    the FMU solves each step exactly but for the reservoir capacitance, frozen at the
    step's mid volume, a second-order error (about 1.3e-7 Q at the 0.128 s communication
    step fmpy picks for the 112 s experiment)."""
    md = read_model_description(str(unit_fmus.fmu_path("extruder", fmu_dir)))
    assert float(md.defaultExperiment.stopTime) == DEFAULT_STOP
    result, messages = run_alone(fmu_dir, "extruder")
    assert_no_nan(result, "extruder")
    assert_no_warning(messages, "extruder")
    t = result["time"]
    assert t[-1] == pytest.approx(DEFAULT_STOP)
    q = EXTRUDER.Q_nominal
    r = linearised_resistances(EXTRUDER)
    r11, r_out = r["R_11"], r["R_12"] + r["R_2"]
    v1 = math.pi * EXTRUDER.radius1 ** 2 * EXTRUDER.length1
    beta, v0 = EXTRUDER.beta, EXTRUDER.V0r

    def rhs(time, s):
        p_r, p_1 = s
        q_prime, q_out = (p_r - p_1) / r11, p_1 / r_out
        return [beta / (v0 - q * time) * (q - q_prime), beta / v1 * (q_prime - q_out)]

    def jac(time, s):
        a, b, c = beta / ((v0 - q * time) * r11), beta / (v1 * r11), beta / (v1 * r_out)
        return [[-a, a], [b, -b - c]]

    start = [START_STATE["P_r"], START_STATE["P_1"]]
    sol = solve_ivp(rhs, (0.0, t[-1]), start, method="Radau", jac=jac, t_eval=t, rtol=1e-10, atol=1e-6)
    assert sol.success
    p_r, p_1 = sol.y
    assert result["P_r"][0] == result["P_1"][0] == result["Q_out"][0] == result["V_in"][0] == 0.0
    assert np.abs(result["Q_out"] - p_1 / r_out).max() < 1e-6 * q
    assert np.abs(result["Q_prime"] - (p_r - p_1) / r11).max() < 1e-6 * q
    assert np.abs(result["P_r"] - p_r).max() < 1e-6 * p_r[-1]
    assert np.abs(result["P_1"] - p_1).max() < 1e-6 * p_1[-1]
    assert np.abs(result["P_2"] - p_1 * r["R_2"] / r_out).max() < 1e-6 * p_1[-1]
    assert np.abs(result["V_in"] - q * t).max() < 1e-12 * q * t[-1]
    # the documented behaviour: Q_out rises monotonically and is within 0.5 % of Q_in from 60 s on
    assert (np.diff(result["Q_out"]) >= 0).all()
    assert 0.995 * q < result["Q_out"][-1] < q


# -- the path, the flow controller, the coupling ---------------------------------------------------
def test_path_alone_runs_the_raster(fmu_dir):
    """Its DefaultExperiment covers the whole default path; it dwells at the start pose, then
    moves, ends with path_done = 1 and Q_ref = 0."""
    md = read_model_description(str(unit_fmus.fmu_path("path", fmu_dir)))
    assert float(md.defaultExperiment.stopTime) == DEFAULT_STOP > PATH_DURATION
    result, messages = run_alone(fmu_dir, "path")
    assert_no_nan(result, "path")
    assert_no_warning(messages, "path")
    t = result["time"]
    assert t[-1] == pytest.approx(DEFAULT_STOP)
    dwell = t < PATH_PARAMETERS.dwell
    for name, q in zip(JOINT_NAMES, START_COMMAND):
        assert (result[f"{name}_cmd"][dwell] == q).all(), name
        assert result[f"{name}_cmd"][~dwell].std() > 0.0, name
    assert (result["Q_ref"][t < PATH_DURATION] == START_Q_REF).all()
    assert result["Q_ref"][-1] == 0.0 and result["path_done"][-1] == 1


def test_flow_controller_alone_commands_the_first_input_of_the_loop(fmu_dir):
    """Q_ref = the path's at t = 0, Q_out = the extruder's at rest (0): Q_in is the
    controller law's f Q_ref + k_p (Q_ref - Q_out), constant."""
    result, messages = run_alone(fmu_dir, "flow_controller")
    assert_no_nan(result, "flow_controller")
    assert_no_warning(messages, "flow_controller")
    assert result["time"][-1] == pytest.approx(DEFAULT_STOP)
    f, k = FLOW_CONTROLLER.feedforward, FLOW_CONTROLLER.gain
    expected = f * START_Q_REF + k * (START_Q_REF - START_OUTPUTS["Q_out"])
    assert expected == pytest.approx(6.0 * EXTRUDER.Q_nominal)
    assert result["Q_in"] == pytest.approx(np.full(len(result), expected), rel=1e-15)


def test_coupling_alone_sees_the_start_angles_and_the_channel_at_rest(fmu_dir):
    """theta8, theta9 start at the path's start angles, p8 = p9 at the extruder's P_2 at
    rest (0 Pa): no torque. With a pressure set, the torque at those angles is the closed
    form 4 R^2 L P ((cos - 1)/theta + sin/2) evaluated here."""
    starts = start_values(fmu_dir, "coupling")
    assert starts["theta8"] == pytest.approx(START_COMMAND[7], rel=1e-15)
    assert starts["theta9"] == pytest.approx(START_COMMAND[8], rel=1e-15)
    assert starts["p8"] == starts["p9"] == START_OUTPUTS["P_2"] == 0.0
    result, messages = run_alone(fmu_dir, "coupling")
    assert_no_nan(result, "coupling")
    assert_no_warning(messages, "coupling")
    assert not result["tau_dis8"].any() and not result["tau_dis9"].any()
    pressure = 3e5
    result, _ = run_alone(fmu_dir, "coupling", start_values={"p8": pressure, "p9": pressure})
    for j, theta, radius, length in ((8, START_COMMAND[7], COUPLING.radius8, COUPLING.length8),
                                     (9, START_COMMAND[8], COUPLING.radius9, COUPLING.length9)):
        closed_form = 4 * radius ** 2 * length * pressure * ((math.cos(theta) - 1) / theta + math.sin(theta) / 2)
        assert result[f"tau_dis{j}"] == pytest.approx(np.full(len(result), closed_form), rel=1e-12)
        assert closed_form == pytest.approx(disturbance_torque(theta, pressure, radius, length), rel=1e-15)
