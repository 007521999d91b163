"""The C twins' model-exchange interface (fmukit/c/fmi2_slave.c on the twins' cfmu_me_*
hooks), raw through fmpy's FMU2Model: one binary offers both interfaces; the derivatives
are the physics of the Python units (an independent implementation: pinocchio for the
arm, units/extruder.py for the extruder); exactly the declared outputs follow each input
in continuous time; the path's time events are the flow schedule's jumps and the end of
its motion."""
from __future__ import annotations

import ctypes
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model

from master.engine import fmi as mfmi
from tests.helpers import unit_fmus
from units import arm_dynamics as dyn
from units import extruder as extruder_unit
from units import path as path_unit
from units.arm_kinematics import R_9_TIP, dh_table
from units.arm_parameters import ARM_GEOMETRY, dynamics_from_ports
from units.catalogue import TWINS

ME_TWINS = [name for name, twin in TWINS.items() if twin.model_exchange is not None]
_P = ctypes.POINTER(ctypes.c_double)


class MeTwin:
    """A twin instantiated as fmi2ModelExchange, in continuous-time mode after open()."""

    def __init__(self, path, name):
        self.md = read_model_description(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=mfmi.extracted(path),
                             modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.nx = len(self.md.derivatives)
        self.nz = self.md.numberOfEventIndicators

    def set(self, **values):
        for name, value in values.items():
            v = self.var[name]
            {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
             "String": self.fmu.setString}[v.type]([v.valueReference], [value])

    def get(self, name):
        v = self.var[name]
        return {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                "Boolean": self.fmu.getBoolean}[v.type]([v.valueReference])[0]

    def open(self):
        self.fmu.exitInitializationMode()
        self.event = self.fmu.newDiscreteStates()
        self.fmu.enterContinuousTimeMode()
        return self

    def states(self):
        x = np.zeros(self.nx)
        self.fmu.getContinuousStates(x.ctypes.data_as(_P), self.nx)
        return x

    def set_states(self, x):
        x = np.ascontiguousarray(x, dtype=float)
        self.fmu.setContinuousStates(x.ctypes.data_as(_P), self.nx)

    def derivatives(self):
        dx = np.zeros(self.nx)
        self.fmu.getDerivatives(dx.ctypes.data_as(_P), self.nx)
        return dx

    def indicators(self):
        z = np.zeros(self.nz)
        self.fmu.getEventIndicators(z.ctypes.data_as(_P), self.nz)
        return z

    def state_names(self):
        return [d.variable.derivative.name for d in self.md.derivatives]


@pytest.fixture
def me_twin(fmu_dir):
    opened = []

    def factory(unit):
        opened.append(MeTwin(unit_fmus.fmu_path(unit, fmu_dir), f"{unit}_me"))
        return opened[-1]

    yield factory
    for twin in opened:
        twin.fmu.terminate()
        twin.fmu.freeInstance()


@pytest.mark.parametrize("unit", ME_TWINS)
def test_one_binary_offers_both_interfaces(unit, fmu_dir):
    path = unit_fmus.fmu_path(unit, fmu_dir)
    md = read_model_description(str(path))
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == unit
    with zipfile.ZipFile(path) as archive:
        linux = [n for n in archive.namelist() if n.startswith("binaries/linux64/")]
    assert linux == [f"binaries/linux64/{unit}.so"]
    spec = TWINS[unit].model_exchange
    assert [d.variable.derivative.name for d in md.derivatives] == [s.name for s in spec.states]
    assert all(d.variable.name == f"der({d.variable.derivative.name})" for d in md.derivatives)
    assert md.numberOfEventIndicators == spec.event_indicators


def _extruder_rhs(params, x, q_in):
    """dP_r, dP_1, dV_in of the Table III circuit from units/extruder.py (master reference's)."""
    e = extruder_unit.Extruder(params)
    q_prime = e.flow_prime(x[0], x[1])
    q_out, _ = e.outlet(x[1])
    return np.array([params.beta / (params.V0r - x[2]) * (q_in - q_prime),
                     params.beta / params.V1 * (q_prime - q_out), q_in])


@pytest.mark.parametrize("model", ["linear", "affine", "nonlinear"])
def test_extruder_derivatives_are_the_circuit(model, me_twin):
    twin = me_twin("extruder_c")
    twin.set(resistance_model=model)
    twin.open()
    starts = {v.name: float(v.start) for v in twin.md.modelVariables if v.causality == "parameter"
              and v.type == "Real" and v.start is not None}
    params = extruder_unit.parameters_from_ports({**starts, "resistance_model": model})
    for x, q_in in (([2.0e5, 1.5e5, 1e-7], 1e-9), ([3.0e4, 2.9e4, 0.0], 0.0), ([8.0e5, 1.0e5, 2e-7], 3e-9)):
        twin.set(Q_in=q_in)
        twin.set_states(x)
        expected = _extruder_rhs(params, x, q_in)
        assert twin.derivatives() == pytest.approx(expected, rel=1e-9, abs=1e-9 * np.abs(expected).max())


def test_arm_accelerations_are_the_computed_torque_law_of_the_python_arm(me_twin):
    twin = me_twin("arm_c")
    twin.set(K=0.249)
    twin.open()
    starts = {v.name: (float(v.start) if v.type == "Real" else v.start) for v in twin.md.modelVariables
              if v.causality == "parameter" and v.start is not None}
    params = dynamics_from_ports({**starts, "K": 0.249})
    body = dyn.ArmRigidBody(dh_table(ARM_GEOMETRY), params, ARM_GEOMETRY.gravity,
                            (R_9_TIP, (ARM_GEOMETRY.nozzle_length, 0.0, 0.0)))
    gains = dyn.TrackingGains(params.ctrl_omega, params.ctrl_zeta)
    rng = np.random.default_rng(7)
    names = twin.state_names()
    joints = ["theta1", "theta2", "theta3", "theta4", "theta5", "d6"]
    for _ in range(3):
        x = twin.states()
        q = x[:6] + rng.normal(0, 0.02, 6)
        qd = rng.normal(0, 0.05, 6)
        x[:6], x[6:12] = q, qd
        cmd = {f"{j}_cmd": q[k] + 0.01 for k, j in enumerate(joints)}
        cmd.update({f"{j}_dot_cmd": 0.02 for j in joints})
        cmd.update({f"{j}_ddot_cmd": -0.03 for j in joints})
        twin.set(**cmd)
        twin.set_states(x)
        dx = twin.derivatives()
        expected = dyn.closed_loop_acceleration(body, gains, q, qd, np.array([cmd[f"{j}_cmd"] for j in joints]),
                                                np.full(6, 0.02), np.full(6, -0.03))
        assert names[:12] == joints + [f"qd{k}" for k in range(1, 7)]
        assert dx[:6] == pytest.approx(qd, rel=0, abs=0)
        assert dx[6:12] == pytest.approx(expected, rel=1e-8, abs=1e-9)
        assert np.all(dx[12:] == 0.0)  # the quasi-static wrist: its states unused
        # the indicators: 1 - |tau| / tau_max of the unclipped computed torque
        z = twin.indicators()
        assert z.shape == (6,) and np.all(z <= 1.0)


def test_quasi_static_wrist_balances_its_input_torque(me_twin):
    twin = me_twin("arm_c")
    twin.set(K=0.249)
    twin.open()
    twin.set(theta8_cmd=0.3, tau_dis8=-2.0e-4, theta9_cmd=-0.1, tau_dis9=1.0e-4)
    assert twin.get("theta8") == pytest.approx(0.3 - 2.0e-4 / 0.249, rel=1e-15)
    assert twin.get("theta9") == pytest.approx(-0.1 + 1.0e-4 / 0.249, rel=1e-15)


def test_path_time_events_are_the_flow_jumps_and_the_end(me_twin, fmu_dir):
    twin = me_twin("path_c")
    twin.set(flow_pattern=1)
    twin.open()
    starts = {v.name: (float(v.start) if v.type == "Real" else int(v.start)) for v in twin.md.modelVariables
              if v.causality == "parameter" and v.start is not None and v.type in ("Real", "Integer")}
    params = path_unit.parameters_from_ports({**starts, "flow_pattern": 1})
    schedule = path_unit.flow_schedule(params)
    duration = twin.get("path_duration")
    expected = [t for t in schedule.jumps_between(0.0, 1e9)] + [duration]
    expected = sorted(set(expected))
    seen, t, q_before = [], 0.0, twin.get("Q_ref")
    for _ in range(len(expected) + 1):
        ei = twin.event
        if not ei[4]:  # nextEventTimeDefined
            break
        t = ei[5]
        seen.append(t)
        twin.fmu.setTime(t)
        assert twin.get("Q_ref") == q_before  # continuous-time mode at the event time: the value before
        twin.fmu.enterEventMode()
        twin.event = twin.fmu.newDiscreteStates()
        twin.fmu.enterContinuousTimeMode()
        q_before = twin.get("Q_ref")
    assert seen == pytest.approx(expected, rel=0, abs=1e-12)
    assert twin.get("path_done") == 1


@pytest.mark.parametrize("unit", ME_TWINS)
def test_in_continuous_time_exactly_the_declared_outputs_follow_each_input(unit, me_twin):
    twin = me_twin(unit)
    twin.open()
    twin.fmu.setTime(0.5)
    inputs = [v for v in twin.md.modelVariables if v.causality == "input"]
    # an input at 0 can hide another's effect (a pressure 0: no torque whatever the angle): none at 0,
    # on the scale of the others (a fed-back flow below the reference: no clipped control law)
    scale = 0.2 * max([abs(twin.get(v.name)) for v in inputs] + [0.0]) or 0.2
    twin.set(**{v.name: scale for v in inputs if twin.get(v.name) == 0.0})
    outputs = [o.variable for o in twin.md.outputs if o.variable.type == "Real"]
    declared = {o.variable.name: {d.name for d in (o.dependencies or [])} for o in twin.md.outputs}
    for variable in inputs:
        value = twin.get(variable.name)
        before = {o.name: twin.get(o.name) for o in outputs}
        changed = set()
        for sign in (1.0, -1.0):
            twin.set(**{variable.name: value + sign * (0.1 * abs(value) + 1e-6)})
            changed |= {o.name for o in outputs if twin.get(o.name) != before[o.name]}
            twin.set(**{variable.name: value})
        expected = {o.name for o in outputs if variable.name in declared[o.name]}
        assert changed == expected, f"{unit}: perturbing {variable.name} changed {sorted(changed)}"


@pytest.mark.parametrize("measured", ["P_2", "P_r"])
def test_flow_controller_observer_derivatives_are_the_luenberger_observer(measured, me_twin):
    """Mode observer: x_hat' = (A - L C) x_hat + B Q_in + L y with A, B, L of
    units/flow_controller.py's FlowObserver at the displaced volume, Q_in the control law
    on the estimate; the displaced volume's rate is Q_in."""
    from units import flow_controller as fc

    twin = me_twin("flow_controller_c")
    twin.set(mode="observer", measured=measured, P_meas=1.0e5)
    twin.open()
    gain, feedforward, omega = twin.get("gain"), twin.get("feedforward"), twin.get("observer_omega")
    observer = fc.FlowObserver(measured, omega, 1.0e5)
    assert twin.states()[:2] == pytest.approx(observer.x, rel=1e-12)
    q_ref, y = 1.2e-8, 1.3e5
    twin.set(Q_ref=q_ref, P_meas=y)
    for x in ([1.0e5, 0.8e5, 0.0], [2.0e5, 1.9e5, 3e-7]):
        twin.set_states(x)
        a, b = observer.matrices(x[2])
        l_gain = fc.observer_gain(a, observer.c, (-omega, -2.0 * omega))
        q_in = max(feedforward * q_ref + gain * (q_ref - x[1] / observer.R_out), 0.0)
        expected = (a - np.outer(l_gain, observer.c)) @ np.array(x[:2]) + b * q_in + l_gain * y
        dx = twin.derivatives()
        assert twin.get("Q_in") == pytest.approx(q_in, rel=1e-12)
        assert dx[:2] == pytest.approx(expected, rel=1e-9, abs=1e-9 * np.abs(expected).max())
        assert dx[2] == pytest.approx(q_in, rel=1e-12)


def test_extruder_integrated_through_model_exchange_follows_its_exact_step(fmu_dir, tmp_path):
    """The linear extruder with a held Q_in: its co-simulation step is the matrix-exponential
    solution with the reservoir volume frozen in substeps (about 1e-6 relative here), its
    model exchange integrated by the master's CVODE at rtol 1e-10; the pressures agree to
    the step's volume freezing."""
    import yaml

    from tests.helpers import run_recorded

    fmu = str(unit_fmus.fmu_path("extruder_c", fmu_dir))
    units = {name: {"fmu": fmu, "start": {"Q_in": 1.0e-9}, **extra}
             for name, extra in (("me", {"interface": "model-exchange", "tolerance": 1e-10}), ("cs", {}))}
    data = {"name": "extruders", "units": units, "connections": [], "algorithm": "jacobi", "start": 0.0,
            "stop": 20.0, "step": 0.5, "recording": {"variables": ["*.P_r", "*.P_1", "*.P_2"]},
            "output": str(tmp_path / "out")}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    result, _, cols = run_recorded(tmp_path / "s.yaml")
    assert result.status == "ok"
    for name in ("P_r", "P_1", "P_2"):
        exact = cols[f"cs.{name}"]
        assert exact[-1] > 1e4  # pressurised
        assert np.max(np.abs(cols[f"me.{name}"] - exact)) < 1e-5 * np.max(np.abs(exact)), name
