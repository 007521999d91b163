"""Monolithic reference of the Endo AM system: the coupled equations as ONE system, no FMI.

    master reference SCENARIO [--stop T] [--set unit.param=value ...] [--out DIR]
                              [--every N] [--rtol R] [--method LSODA|Radau|DOP853]

It uses the units' own physics functions (imported, not through FMUs) and integrates with
scipy's solve_ivp at tight tolerance, so any co-simulation of the same scenario can be
compared with it column by column: the results file has the same format and columns as
``master run`` (``time``, ``unit.variable`` in FMU units; ``results_units.csv`` beside it),
at the scenario's recording times (``--every N`` records every N-th communication point).

The equations (roles found by the units' outputs, names from the scenario):

* path (outputs Q_ref, x_des): RasterPath / JointTrajectory, exact functions of t;
* arm (output x_tip): theta1..d6 under the computed-torque controller,
  q'' = closed_loop_acceleration(q, q', q_cmd(t), q_cmd'(t), q_cmd''(t)) (12 states);
  wrist joints quasi-static, K_j (theta_j - theta_j,cmd) = tau_dis,j(theta_j, p_j), solved
  EXACTLY (bracketed scalar root) at every output time: the arm-coupling algebraic loop
  has no delay here. With the optional dynamic wrist (wrist_inertia > 0) the wrist angles
  and rates become 6 more states: J theta'' + b theta' + K (theta - theta_cmd) = tau_dis;
* extruder (output P_2): P_r, P_1, V_in with the unit's flow_prime / outlet functions;
* flow controller (output Q_in): Q_in = control_flow(Q_ref(t), Q_out(P_1)), algebraic;
* coupling (output tau_dis8): tau_dis(theta, p) with p from the extruder output the
  scenario connects to p8 / p9 (P_2 by default).

The quasi-static wrist does not feed back into any state (tau_dis acts only on the
massless wrist), so the ODE is the arm's 12 states plus the extruder's 3, and the wrist
is evaluated at the output times. The flow reference jumps (end of the path, pulsed
centre square); the integration restarts at every jump, located to 1e-12 s.

Scenario parameter overrides (``parameters`` and ``--set``) are honoured for every
parameter the physics has: arm K, K7..K9, ctrl_omega, ctrl_zeta, wrist_inertia,
wrist_damping; extruder geometry, rheology, resistance_model, starts; controller gain,
feedforward, allow_retraction; coupling R8, L8, R9, L9; path parameters by name.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from master.engine import results
from units import arm_dynamics as dyn
from units import coupling, extruder, flow_controller
from units import path as path_unit
from units.arm_kinematics import R_9_TIP, dh_table, forward_kinematics
from units.arm_parameters import ARM_GEOMETRY, JOINT_NAMES, dynamics_from_ports, wrist_stiffness
from units.coupling import disturbance_torque
from units.extruder import Extruder
from units.flow_controller import closed_loop_flow, control_flow
from units.path import flow_schedule, planned_path

#: largest |bend bracket (cos t - 1)/t + sin(t)/2| for any angle, bounds the wrist root bracket
BRACKET_BOUND = 1.5
N_RIGID = dyn.N_RIGID


class MonolithicReferenceError(Exception):
    """The scenario has no monolithic counterpart, or the reference integration failed."""


@dataclass(frozen=True)
class ReferenceOptions:
    """rtol [1]: solve_ivp relative tolerance (absolute tolerances per state are rtol
    times the state's scale). method: solve_ivp method (LSODA switches to BDF when stiff).
    every [1]: output every N-th communication point of the scenario (1 = all)."""

    rtol: float = 1e-10
    method: str = "LSODA"
    every: int = 1

    def __post_init__(self):
        if not (0 < self.rtol < 1e-3):
            raise ValueError(f"reference rtol must be in (0, 1e-3), got {self.rtol}")
        if self.method not in ("LSODA", "Radau", "BDF", "DOP853", "RK45"):
            raise ValueError(f"reference method must be LSODA, Radau, BDF, DOP853 or RK45, got {self.method!r}")
        if not (isinstance(self.every, int) and self.every >= 1):
            raise ValueError(f"reference every must be an integer >= 1, got {self.every!r}")


# ----------------------------------------------------------------------------- roles
ROLE_OUTPUTS = {"path": ("Q_ref", "x_des"), "arm": ("x_tip", "theta8"), "extruder": ("P_2", "Q_out"),
                "controller": ("Q_in",), "coupling": ("tau_dis8",)}


def find_roles(sc) -> Dict[str, str]:
    """role -> unit name, from each unit's outputs; MonolithicReferenceError if a role is missing."""
    roles: Dict[str, str] = {}
    for spec in sc.units:
        outputs = {v.name for v in sc.infos[spec.name].by_causality("output")}
        for role, needed in ROLE_OUTPUTS.items():
            if set(needed) <= outputs and role not in roles:
                roles[role] = spec.name
                break
    missing = [r for r in ROLE_OUTPUTS if r not in roles]
    if missing:
        raise MonolithicReferenceError(f"scenario {sc.source}: no monolithic counterpart, no unit for "
                             + ", ".join(f"{r} (outputs {', '.join(ROLE_OUTPUTS[r])})" for r in missing))
    return roles


def _params(sc, unit: str) -> dict:
    """The unit's parameter values: FMU start values overridden by the scenario."""
    info = sc.infos[unit]
    values = {}
    for v in info.by_causality("parameter"):
        if v.start is None:
            continue
        if v.type == "Real":
            values[v.name] = float(v.start)
        elif v.type == "Integer":
            values[v.name] = int(v.start)
        elif v.type == "Boolean":
            values[v.name] = str(v.start).lower() in ("true", "1")
        else:
            values[v.name] = v.start
    values.update(sc.unit(unit).parameters)
    return values


# ----------------------------------------------------------------------------- the model
class EndoAmReference:
    """The Endo AM equations of one scenario, assembled from the units' physics modules."""

    def __init__(self, sc):
        self.sc = sc
        self.roles = find_roles(sc)
        self.dyn = dyn
        self.tau = disturbance_torque
        self.control_flow = control_flow
        r = self.roles
        # path
        pp = _params(sc, r["path"])
        self.path_params = path_unit.parameters_from_ports(pp)
        self.path, self.traj = planned_path(self.path_params)  # the path unit's own plan
        self.flow_jumps = flow_schedule(self.path_params)     # where Q_ref jumps
        # arm
        ap = _params(sc, r["arm"])
        self.arm_params = dynamics_from_ports(ap)
        self.K = np.array(wrist_stiffness(ap, self.arm_params.spring_K), dtype=float)
        self.wrist_inertia = float(self.arm_params.wrist_inertia)
        self.wrist_damping = float(self.arm_params.wrist_damping)
        tool = (R_9_TIP, (ARM_GEOMETRY.nozzle_length, 0.0, 0.0))
        self.body = dyn.ArmRigidBody(dh_table(ARM_GEOMETRY), self.arm_params, ARM_GEOMETRY.gravity, tool)
        self.gains = dyn.TrackingGains(self.arm_params.ctrl_omega, self.arm_params.ctrl_zeta)
        # extruder
        ep = _params(sc, r["extruder"])
        self.ext_params = extruder.parameters_from_ports(ep)
        self.extruder = Extruder(self.ext_params)
        self.ext_start = ep
        # flow controller
        cp = _params(sc, r["controller"])
        self.ctrl = flow_controller.parameters_from_ports(cp)
        self.allow_retraction = self.ctrl.allow_retraction
        # coupling: R, L per joint; which extruder pressure feeds p8, p9
        kp = _params(sc, r["coupling"])
        channel = coupling.parameters_from_ports(kp)
        self.R8, self.L8, self.R9, self.L9 = channel.radius8, channel.length8, channel.radius9, channel.length9
        self.pressure_of = {}
        for c in sc.connections:
            if c.dst_unit == r["coupling"] and c.dst_var in ("p8", "p9"):
                if c.src_unit != r["extruder"] or c.src_var not in ("P_r", "P_1", "P_2"):
                    raise MonolithicReferenceError(f"coupling.{c.dst_var} is fed by {c.src_unit}.{c.src_var}; the "
                                         f"reference knows only extruder pressures P_r, P_1, P_2")
                self.pressure_of[c.dst_var] = (c.src_var, c.scale, c.offset)
        self.max_loop_gain = 0.0

    # -- algebraic parts ---------------------------------------------------------------------
    def q_ref(self, t: float) -> float:
        return float(self.path.q_ref(t))

    def control(self, t: float, q_out: float) -> float:
        return self.control_flow(self.q_ref(t), q_out, self.ctrl.gain, self.ctrl.feedforward, self.allow_retraction)

    def pressures(self, P_r: float, P_1: float) -> Dict[str, float]:
        q_out, p2 = self.extruder.outlet(P_1)
        return {"P_r": P_r, "P_1": P_1, "P_2": p2, "Q_out": q_out,
                "Q_prime": self.extruder.flow_prime(P_r, P_1)}

    def channel_pressure(self, port: str, pr: Dict[str, float]) -> float:
        if port not in self.pressure_of:
            return 0.0  # unconnected input keeps its start value 0
        var, scale, offset = self.pressure_of[port]
        return scale * pr[var] + offset

    def wrist_angle(self, theta_cmd: float, pressure: float, K: float, R: float, L: float) -> float:
        """theta [rad] with K (theta - theta_cmd) = tau_dis(theta, pressure), bracketed root."""
        disturbance_torque = self.tau
        bound = BRACKET_BOUND * 4.0 * R * R * L * abs(pressure) / K
        if bound == 0.0:
            return theta_cmd
        g = lambda th: K * (th - theta_cmd) - disturbance_torque(th, pressure, R, L)  # noqa: E731
        lo, hi = theta_cmd - bound * 1.01 - 1e-12, theta_cmd + bound * 1.01 + 1e-12
        theta = brentq(g, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
        eps = 1e-7
        slope = (disturbance_torque(theta + eps, pressure, R, L) - disturbance_torque(theta - eps, pressure, R, L)) / (2 * eps)
        self.max_loop_gain = max(self.max_loop_gain, abs(slope) / K)
        return theta

    # -- the ODE -----------------------------------------------------------------------------
    @property
    def dynamic_wrist(self) -> bool:
        return self.wrist_inertia > 0.0

    def initial_state(self, t0: float) -> np.ndarray:
        q, _, _ = self.traj(t0)
        x = np.zeros(12)
        x[:N_RIGID] = q[:N_RIGID]
        e = self.ext_start
        if e.get("start_steady"):
            # steady state of the closed flow loop at the start reference (Q_out = Q_in)
            ss = self.extruder.steady_state(closed_loop_flow(self.q_ref(t0), self.ctrl.gain, self.ctrl.feedforward))
            pr, p1 = ss["P_r"], ss["P_1"]
        else:
            pr, p1 = float(e.get("P_r_start", 0.0)), float(e.get("P_1_start", 0.0))
        ext = np.array([pr, p1, float(e.get("V_in_start", 0.0))])
        parts = [x, ext]
        if self.dynamic_wrist:
            pres = self.pressures(pr, p1)
            w = [self.wrist_angle(q[6 + j], self._p(j, pres), self.K[j], *self._RL(j)) for j in range(3)]
            parts.append(np.array(w + [0.0, 0.0, 0.0]))
        return np.concatenate(parts)

    def _RL(self, j):
        return ((1.0, 0.0), (self.R8, self.L8), (self.R9, self.L9))[j]

    def _p(self, j, pres):
        return 0.0 if j == 0 else self.channel_pressure(("p8", "p9")[j - 1], pres)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        disturbance_torque = self.tau
        q_cmd, qd_cmd, qdd_cmd = self.traj(t)
        q, qd = y[:N_RIGID], y[N_RIGID:12]
        qdd = self.dyn.closed_loop_acceleration(self.body, self.gains, q, qd, q_cmd[:N_RIGID],
                                                qd_cmd[:N_RIGID], qdd_cmd[:N_RIGID])
        P_r, P_1, V_in = y[12], y[13], y[14]
        pres = self.pressures(P_r, P_1)
        q_in = self.control(t, pres["Q_out"])
        e = self.ext_params
        free = e.V0r - V_in
        if free <= 0.0:
            raise MonolithicReferenceError(f"extruder reservoir empty at t = {t:.6g} s (V_in = {V_in:.6g} m3)")
        dy = np.empty_like(y)
        dy[:N_RIGID] = qd
        dy[N_RIGID:12] = qdd
        dy[12] = e.beta / free * (q_in - pres["Q_prime"])
        dy[13] = e.beta / e.V1 * (pres["Q_prime"] - pres["Q_out"])
        dy[14] = q_in
        if self.dynamic_wrist:
            th, om = y[15:18], y[18:21]
            for j in range(3):
                R, L = self._RL(j)
                tau = 0.0 if j == 0 else disturbance_torque(th[j], self._p(j, pres), R, L)
                dy[15 + j] = om[j]
                dy[18 + j] = (tau - self.wrist_damping * om[j] - self.K[j] * (th[j] - q_cmd[6 + j])) / self.wrist_inertia
        return dy

    def scales(self, y0: np.ndarray) -> np.ndarray:
        """Typical magnitude of each state (atol = rtol * scale)."""
        p_scale = max(self.extruder.steady_state(self.path_params.q_nominal)["P_r"], 1.0)
        s = [1.0] * N_RIGID + [1.0] * N_RIGID + [p_scale, p_scale, self.ext_params.V0r]
        if self.dynamic_wrist:
            s += [1.0] * 6
        return np.array(s)

    def jump_times(self, t0: float, t1: float) -> List[float]:
        """Times in (t0, t1) where the flow reference jumps (units.path.FlowSchedule: located
        by bisection to 1e-12 s; Q_ref itself is still evaluated exactly by RasterPath)."""
        return self.flow_jumps.jumps_between(t0, t1)

    def solve(self, times: np.ndarray, opts: ReferenceOptions = ReferenceOptions()) -> np.ndarray:
        """States at the given (increasing) times, integrated piecewise between jumps."""
        t0, t1 = float(times[0]), float(times[-1])
        y = self.initial_state(t0)
        atol = opts.rtol * self.scales(y)
        edges = [t0] + self.jump_times(t0, t1) + [t1]
        out = np.empty((len(times), y.size))
        out[0] = y
        filled = 1
        for a, b in zip(edges[:-1], edges[1:]):
            inside = times[(times > a) & (times <= b)]
            if b <= a:
                continue
            t_eval = inside if inside.size and inside[-1] == b else np.append(inside, b)
            sol = solve_ivp(self.rhs, (a, b), y, method=opts.method, t_eval=t_eval,
                            rtol=opts.rtol, atol=atol)
            if not sol.success:
                raise MonolithicReferenceError(f"reference integration failed in [{a:.6g}, {b:.6g}] s: {sol.message}")
            if inside.size:
                out[filled:filled + inside.size] = sol.y.T[:inside.size]
                filled += inside.size
            y = sol.y[:, -1]
        return out

    # -- every output the units would report ------------------------------------------------
    def outputs(self, times: np.ndarray, states: np.ndarray) -> Dict[Tuple[str, str], np.ndarray]:
        """(role, variable) -> values at the times, for every port of the five units."""
        disturbance_torque = self.tau
        n = len(times)
        cols: Dict[Tuple[str, str], np.ndarray] = {}

        def put(role, var, k, value):
            cols.setdefault((role, var), np.full(n, np.nan))[k] = value

        for k, (t, y) in enumerate(zip(times, states)):
            q_cmd, qd_cmd, qdd_cmd = self.traj(t)
            position, rotation, normal, _ = self.path.pose(t)
            qr = self.q_ref(t)
            for i, name in enumerate(JOINT_NAMES):
                for role in ("path", "arm"):
                    put(role, f"{name}_cmd", k, q_cmd[i])
                    put(role, f"{name}_dot_cmd", k, qd_cmd[i])
                    put(role, f"{name}_ddot_cmd", k, qdd_cmd[i])
            for c, v in zip("xyz", position):
                put("path", f"{c}_des", k, v)
            for c, v in zip("xyz", normal):
                put("path", f"n_{c}", k, v)
            for i in range(3):
                for j in range(3):
                    put("path", f"R{i + 1}{j + 1}_des", k, rotation[i, j])
            put("path", "Q_ref", k, qr)
            pres = self.pressures(y[12], y[13])
            if self.dynamic_wrist:
                wrist = y[15:18]
            else:
                wrist = [self.wrist_angle(q_cmd[6 + j], self._p(j, pres), self.K[j], *self._RL(j))
                         for j in range(3)]
            q = np.concatenate([y[:N_RIGID], wrist])
            for i, name in enumerate(JOINT_NAMES):
                put("arm", name, k, q[i])
            p_tip, r_tip = forward_kinematics(q)
            for c, v in zip("xyz", p_tip):
                put("arm", f"{c}_tip", k, v)
            for i in range(3):
                for j in range(3):
                    put("arm", f"R{i + 1}{j + 1}", k, r_tip[i, j])
            p8, p9 = self._p(1, pres), self._p(2, pres)
            tau8 = disturbance_torque(q[7], p8, self.R8, self.L8)
            tau9 = disturbance_torque(q[8], p9, self.R9, self.L9)
            for role in ("arm", "coupling"):
                put(role, "tau_dis8", k, tau8)
                put(role, "tau_dis9", k, tau9)
            put("coupling", "theta8", k, q[7])
            put("coupling", "theta9", k, q[8])
            put("coupling", "p8", k, p8)
            put("coupling", "p9", k, p9)
            for var in ("P_r", "P_1", "P_2", "Q_prime", "Q_out"):
                put("extruder", var, k, pres[var])
            put("extruder", "V_in", k, y[14])
            q_in = self.control(t, pres["Q_out"])
            put("extruder", "Q_in", k, q_in)
            put("controller", "Q_in", k, q_in)
            put("controller", "Q_ref", k, qr)
            put("controller", "Q_out", k, pres["Q_out"])
        return cols


# ----------------------------------------------------------------------------- files
def write_reference_results(folder: Path, sc, times: np.ndarray, cols: Dict[Tuple[str, str], np.ndarray],
                  roles: Dict[str, str]) -> Tuple[Path, List[str]]:
    """results.csv + results_units.csv with the scenario's recorded columns; returns the
    path and the columns the reference cannot compute (written empty, NaN)."""
    folder.mkdir(parents=True, exist_ok=True)
    role_of = {unit: role for role, unit in roles.items()}
    header, data, missing = ["time"], [times], []
    for unit, var in sc.recording.variables:
        header.append(f"{unit}.{var}")
        values = cols.get((role_of.get(unit), var))
        if values is None:
            missing.append(f"{unit}.{var}")
            values = np.full(len(times), np.nan)
        data.append(values)
    path = results.write_results(folder, header[1:], np.column_stack(data))
    infos = [(f"{unit}.{var}", sc.infos[unit].variables[var]) for unit, var in sc.recording.variables]
    results.write_units(folder, [(col, results.variable_unit(v), v.causality, f"monolithic reference: {v.description or ''}")
                         for col, v in infos], time_description="output time")
    return path, missing


def output_times(sc, every: int) -> np.ndarray:
    """The communication points the run records: t0 + k h for k multiple of interval*every."""
    stride = sc.recording.interval * every
    ks = np.arange(0, sc.n_steps + 1, stride)
    if ks[-1] != sc.n_steps:
        ks = np.append(ks, sc.n_steps)
    return sc.start + ks * sc.step


def reference(sc, out: Optional[Path] = None, opts: ReferenceOptions = ReferenceOptions(), log=print) -> dict:
    """Integrate the scenario monolithically; write results and reference.json to out."""
    wall0 = time.perf_counter()
    model = EndoAmReference(sc)
    times = output_times(sc, opts.every)
    states = model.solve(times, opts)
    cols = model.outputs(times, states)
    folder = Path(out) if out is not None else sc.output.parent / (sc.output.name + "_reference")
    path, missing = write_reference_results(folder, sc, times, cols, model.roles)
    info = {"scenario": str(sc.source), "results": str(path), "rtol": opts.rtol, "method": opts.method,
            "start": sc.start, "stop": sc.stop, "grid": sc.step * sc.recording.interval * opts.every,
            "rows": len(times), "wall_time": time.perf_counter() - wall0, "roles": model.roles,
            "max_wrist_loop_gain": model.max_loop_gain, "columns_not_computed": missing,
            "parameters": {u.name: dict(u.parameters) for u in sc.units}}
    (folder / "reference.json").write_text(json.dumps(info, indent=2, default=str) + "\n")
    if missing:
        log(f"warning: the reference does not compute {', '.join(missing)} (written empty)")
    return info
