"""Desired nozzle path of the Endo AM study (seed paper Sec. III) and its joint commands.

A 50 mm x 50 mm raster over a spherical convex dome 5 mm tall; the nozzle axis is normal to
the dome, pointing into it, and the tip sits ``standoff`` (0.4 mm) above the surface along
the outward normal. Everything the paper leaves open is in :class:`PathParameters`.

Geometry (base frame, SI units):
* The dome's apex is at ``rcm + apex_from_rcm``; its outward normal there is +x0, so the
  raster lies in the y0-z0 plane ("looking down at the dome" = looking along -x0).
* Sphere radius from the half-diagonal: the raster's corners are on the dome's rim, so every
  raster point lies on the 5 mm cap: R_s = (c^2 + h^2) / (2 h), c = 25 sqrt(2) mm, h = 5 mm,
  R_s = 127.5 mm. (From the 25 mm half-width, R_s = 65 mm, the corners would fall 5.5 mm
  below the rim.)
* Raster in the (y, z) projection: rows along y0 stepping by ``pitch`` in +z0, from
  (y, z) = (-25, -25) mm to the last row at z = +25 mm. A row's straight part is joined to
  the next by a U-turn of constant speed whose heading turns by pi with a quintic
  smoothstep in arc length, psi(u) = pi S(u), S = 10u^3 - 15u^4 + 6u^5: curvature and its
  derivative are zero where the turn meets the rows, so the tip acceleration is continuous
  (no curvature jump as with a semicircle) and joint accelerations stay bounded. The turns
  reach y = +-25 mm exactly; the straight parts are shortened accordingly.
* Orientation: z_tip = -n (into the dome). The nozzle is axisymmetric, so the spin about its
  axis is a choice: y_tip is the unit projection of -z0 on the plane normal to n, fixed by
  the dome alone (as in 5-axis machining), and puts the bend into theta8 on the raster's
  centre line z = 0. See docs/arm-kinematics-and-path.md for the resulting theta8/theta9.

Time law: dwell at the start point for ``dwell`` (the flow rises under the flow controller
while the nozzle waits), then the speed along the projected path rises to ``speed`` with a
quintic smoothstep over ``ramp``, stays constant, and falls to 0 over ``ramp`` at the end.
The speed is measured along the y0-z0 projection; along the dome it is up to 4 % higher.

Flow reference Q_ref: ``q_nominal`` while the path runs (dwell included), 0 after the end.
Pulsed pattern (flow_pattern = 1): 0 while the projected point is strictly inside the
centre square of side ``centre_square`` (a step, as printed "no material" regions are).

Joint commands: at initialisation the IK (units.arm_kinematics) is solved on a uniform time
grid of step ``sample_spacing / speed``; a C2 cubic spline (clamped: zero rate at both ends,
where the path is at rest) interpolates it, and joint rates and accelerations are its
derivatives. The desired pose is splined on the same grid for cheap FMU steps.

    python -m units.path plot docs/img/path.png     (plot of the path and theta8 along it)
"""
from __future__ import annotations

import bisect
import functools
import math
import sys
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from units.arm_kinematics import inverse_kinematics
from units.arm_parameters import ARM_GEOMETRY, ArmGeometry
from units.fmu_parameters import replace_from_ports

FLOW_CONSTANT = 0
FLOW_PULSED = 1

#: Gauss-Legendre nodes/weights on [0, 1] for the U-turn position integrals (the integrand
#: cos(psi0 + pi S(u)) is entire with |psi'| < 6: 24 nodes reach machine precision)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


def smoothstep5(u):
    """Quintic smoothstep S(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] [1]; S', S'' = 0 at 0 and 1."""
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def smoothstep5_integral(u):
    """Integral of S from 0 to u [1]: u^6 - 3u^5 + 2.5u^4 (equals 1/2 at u = 1)."""
    return u ** 4 * (2.5 + u * (-3.0 + u))


@dataclass(frozen=True)
class PathParameters:
    """Path and flow reference of the Endo AM study. SI units.

    side [m] 0.050, dome_height [m] 0.005, standoff [m] 0.4e-3: paper Sec. III.
    pitch [m] 2.5e-3: not in the paper. A printed sheet would use about the filament width
        (~0.5 mm, the nozzle-2 bore), i.e. 101 rows and ~9 min per case; the paper's Fig. 3a
        shows a coarse raster. 2.5 mm gives 21 rows and, with the speed, a case of about
        2 minutes of simulated time. side/pitch must be an integer (last row on the edge).
    speed [m/s] 10e-3: not in the paper; a typical direct-write speed for 0.5 mm nozzles
        at ~2 mm^3/s (filament section ~0.2 mm^2).
    dwell [s] 3.0: wait at the start so the closed-loop flow can rise before moving.
    ramp [s] 0.5: smooth start and stop of the speed (quintic smoothstep).
    flow_pattern [1] 0 constant (cases I, II) / 1 pulsed (cases III, IV).
    centre_square [m] 0.020: side of the unprinted centre square of the pulsed pattern; the
        paper's Fig. 3b shows a centre square of roughly 40 % of the side.
    q_nominal [m^3/s] 2e-9 (2 mm^3/s): nominal flow, the extruder's operating point
        (docs/parameters-extruder.md, Q_nominal).
    apex_from_rcm [m] (-0.036, -0.036, 0): dome apex relative to the RCM, base axes. The RCM
        is 36 mm above the apex (along the normal +x0) and 36 mm to the +y0 side, 11 mm
        beyond the raster edge: it gives theta8 = 1.3 rad at the path centre and 0.2 rad at
        the near edge (see the docs for the reasoning).
    sample_spacing [m] 50e-6: IK grid of the precomputed joint trajectory, as path length
        per time step (5 ms at 10 mm/s): the spline's deviation from the exact IK then does
        not depend on the speed (< 1e-10 m at the tip, see tests/units/test_path.py).
    """

    side: float = 0.050
    dome_height: float = 0.005
    standoff: float = 0.4e-3
    pitch: float = 2.5e-3
    speed: float = 10e-3
    dwell: float = 3.0
    ramp: float = 0.5
    flow_pattern: int = FLOW_CONSTANT
    centre_square: float = 0.020
    q_nominal: float = 2e-9
    apex_from_rcm: Tuple[float, float, float] = (-0.036, -0.036, 0.0)
    sample_spacing: float = 50e-6

    def __post_init__(self):
        for name, unit in (("side", "m"), ("dome_height", "m"), ("pitch", "m"), ("speed", "m/s"),
                           ("ramp", "s"), ("sample_spacing", "m")):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"PathParameters.{name} must be > 0 {unit}, got {getattr(self, name)!r}")
        for name, unit in (("standoff", "m"), ("dwell", "s"), ("centre_square", "m"), ("q_nominal", "m3/s")):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"PathParameters.{name} must be >= 0 {unit}, got {getattr(self, name)!r}")
        rows = self.side / self.pitch
        if abs(rows - round(rows)) > 1e-6 or round(rows) < 1:
            raise ValueError(f"PathParameters.pitch = {self.pitch} m must divide side = {self.side} m")
        if self.flow_pattern not in (FLOW_CONSTANT, FLOW_PULSED):
            raise ValueError(f"PathParameters.flow_pattern must be 0 (constant) or 1 (pulsed), got {self.flow_pattern!r}")
        if not self.dome_height < 0.5 * self.side * math.sqrt(2.0):
            raise ValueError("PathParameters.dome_height must be below the half-diagonal [m]")

    @property
    def sphere_radius(self) -> float:
        """Dome sphere radius [m] from the half-diagonal c and the height h: (c^2 + h^2) / (2h)."""
        c2 = 0.5 * self.side ** 2
        return (c2 + self.dome_height ** 2) / (2.0 * self.dome_height)

    @property
    def n_rows(self) -> int:
        return int(round(self.side / self.pitch)) + 1


PATH_PARAMETERS = PathParameters()
#: PathParameters field -> FMU parameter port
PARAMETER_PORTS = {"pitch": "pitch", "speed": "speed", "standoff": "standoff", "dwell": "dwell",
                   "flow_pattern": "flow_pattern", "centre_square": "centre_square", "q_nominal": "Q_nominal"}


def parameters_from_ports(values, base: PathParameters = PATH_PARAMETERS) -> PathParameters:
    """The path's parameters from FMU parameter values by port name."""
    return replace_from_ports(base, values, PARAMETER_PORTS)


class RasterPath:
    """Analytic desired path: arc length s(t), projected point (y, z), tip pose, Q_ref.

    All methods accept scalar or array time t [s] (array -> leading axis).
    """

    def __init__(self, params: PathParameters = PATH_PARAMETERS, geometry: ArmGeometry = ARM_GEOMETRY):
        self.params = params
        self.geometry = geometry
        p = params
        half = 0.5 * p.side
        # U-turn: lateral shift pitch = L_t * int_0^1 sin(pi S); overshoot = L_t * int_0^1/2 cos(pi S)
        shift = float(_GL_W @ np.sin(math.pi * smoothstep5(_GL_X)))
        over = 0.5 * float(_GL_W @ np.cos(math.pi * smoothstep5(0.5 * _GL_X)))
        self.turn_length = p.pitch / shift            # [m]
        self.turn_overshoot = self.turn_length * over  # [m] beyond the end of a straight part
        self.row_length = p.side - 2.0 * self.turn_overshoot
        if self.row_length <= 0.0:
            raise ValueError("PathParameters.pitch too large for the side: the U-turns would overlap [m]")
        # segments: straight rows and turns, each with start arc length, start point, heading
        kinds, starts, points, headings, signs = [], [], [], [], []
        s, y, z, heading = 0.0, -half + self.turn_overshoot, -half, 0.0
        for row in range(p.n_rows):
            # the first row starts and the last row ends on the edge of the square
            length = self.row_length + self.turn_overshoot * ((row == 0) + (row == p.n_rows - 1))
            if row == 0:
                y -= self.turn_overshoot
            kinds.append(0); starts.append(s); points.append((y, z)); headings.append(heading); signs.append(0.0)
            s += length
            y += length * math.cos(heading)
            if row == p.n_rows - 1:
                break
            sign = 1.0 if row % 2 == 0 else -1.0      # always turn towards +z
            kinds.append(1); starts.append(s); points.append((y, z)); headings.append(heading); signs.append(sign)
            s += self.turn_length
            z += p.pitch
            heading = math.pi - heading
        self.seg_kind = np.array(kinds)
        self.seg_start = np.array(starts)
        self.seg_point = np.array(points)
        self.seg_heading = np.array(headings)
        self.seg_sign = np.array(signs)
        self.length = s                                 # projected path length [m]
        if self.length < p.speed * p.ramp:
            raise ValueError("PathParameters.ramp too long for the path length at this speed [s]")
        self.t_start = p.dwell                          # motion starts [s]
        self.duration = p.dwell + self.length / p.speed + p.ramp  # motion ends [s]
        self.sphere_radius = p.sphere_radius
        self.apex = geometry.rcm_position + np.asarray(p.apex_from_rcm, dtype=float)
        self.sphere_centre = self.apex - np.array([self.sphere_radius, 0.0, 0.0])

    # -- time law ----------------------------------------------------------------------------
    def arc_length(self, t):
        """Arc length s [m] along the projected path at time t [s]."""
        p = self.params
        t = np.asarray(t, dtype=float)
        tau = t - self.t_start
        v, T, L = p.speed, p.ramp, self.length
        t_end = self.duration - self.t_start
        s = np.where(tau <= 0.0, 0.0, 0.0)
        up = (tau > 0.0) & (tau < T)
        s = np.where(up, v * T * smoothstep5_integral(np.clip(tau / T, 0.0, 1.0)), s)
        cruise = (tau >= T) & (tau <= t_end - T)
        s = np.where(cruise, 0.5 * v * T + v * (tau - T), s)
        down = (tau > t_end - T) & (tau < t_end)
        s = np.where(down, L - v * T * smoothstep5_integral(np.clip((t_end - tau) / T, 0.0, 1.0)), s)
        return np.where(tau >= t_end, L, s)

    # -- geometry ----------------------------------------------------------------------------
    def planar_point(self, s):
        """Projected point (y, z) [m] relative to the apex at arc length s [m]: shape (..., 2)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        shape = s.shape
        s = s.reshape(-1)
        idx = np.clip(np.searchsorted(self.seg_start, s, side="right") - 1, 0, len(self.seg_start) - 1)
        local = s - self.seg_start[idx]
        y0, z0 = self.seg_point[idx, 0], self.seg_point[idx, 1]
        heading = self.seg_heading[idx]
        y = y0 + local * np.cos(heading)     # straight parts
        z = z0 + local * np.sin(heading)
        turn = self.seg_kind[idx] == 1
        if np.any(turn):
            # y, z = start + L_t int_0^u (cos, sin)(psi0 + sign pi S(w)) dw, Gauss-Legendre on [0, u]
            u = local[turn] / self.turn_length
            w = u[:, None] * _GL_X
            psi = heading[turn][:, None] + self.seg_sign[idx][turn][:, None] * math.pi * smoothstep5(w)
            scale = self.turn_length * u
            y[turn] = y0[turn] + scale * (np.cos(psi) @ _GL_W)
            z[turn] = z0[turn] + scale * (np.sin(psi) @ _GL_W)
        return np.stack([y, z], axis=-1).reshape(shape + (2,))

    def surface(self, yz):
        """Dome point [m] and outward unit normal [1] above projected points yz (..., 2) [m]."""
        yz = np.asarray(yz, dtype=float)
        Rs = self.sphere_radius
        x = np.sqrt(Rs * Rs - np.sum(yz * yz, axis=-1))
        normal = np.concatenate([x[..., None], yz], axis=-1) / Rs
        return self.sphere_centre + Rs * normal, normal

    def tip_pose(self, yz):
        """Desired tip position [m], rotation (..., 3, 3) [1] and outward normal [1] at yz [m]."""
        point, n = self.surface(yz)
        position = point + self.params.standoff * n
        z_tip = -n
        down = np.zeros_like(n)
        down[..., 2] = -1.0
        y_tip = down - np.sum(down * n, axis=-1, keepdims=True) * n
        y_tip /= np.linalg.norm(y_tip, axis=-1, keepdims=True)
        x_tip = np.cross(y_tip, z_tip)
        return position, np.stack([x_tip, y_tip, z_tip], axis=-1), n

    def pose(self, t):
        """Desired tip position [m], rotation [1], outward normal [1] and (y, z) [m] at t [s]."""
        yz = self.planar_point(self.arc_length(t))
        position, rotation, n = self.tip_pose(yz)
        return position, rotation, n, yz

    def q_ref(self, t):
        """Flow reference Q_ref [m^3/s] at time t [s]."""
        p = self.params
        t = np.asarray(t, dtype=float)
        q = np.where(t < self.duration, p.q_nominal, 0.0)
        if p.flow_pattern == FLOW_PULSED:
            yz = self.planar_point(self.arc_length(t))
            inside = np.all(np.abs(yz) < 0.5 * p.centre_square, axis=-1)
            q = np.where(inside, 0.0, q)
        return q


class JointTrajectory:
    """Joint commands q(t) [rad, m] with rates and accelerations: C2 cubic spline of the IK.

    The IK is solved on a uniform time grid 0..duration of step <= sample_spacing / speed;
    past the end the
    commands hold the final value with zero rate. The desired pose (tip position, rotation,
    normal) is tabulated on the same grid and splined too, so that one cheap table look-up
    per FMU step gives every output (RasterPath.pose costs ~250 us per scalar call in
    numpy); the tests bound the deviation of the interpolated pose from the exact one.
    """

    #: channel layout of the table: q (9), tip position (3), rotation row-major (9), normal (3)
    _Q, _P, _R, _N = slice(0, 9), slice(9, 12), slice(12, 21), slice(21, 24)

    def __init__(self, path: RasterPath):
        self.path = path
        g = path.geometry
        n = max(2, int(math.ceil(path.duration * path.params.speed / path.params.sample_spacing)))
        self.t0 = 0.0
        self.dt = path.duration / n
        self.times = np.linspace(0.0, path.duration, n + 1)
        positions, rotations, normals, _ = path.pose(self.times)
        q = inverse_kinematics(positions, rotations, g)   # batch: theta7 continuous along t
        self.samples = q
        table = np.concatenate([q, positions, rotations.reshape(-1, 9), normals], axis=1)
        from scipy.interpolate import CubicSpline  # here: importing units.path for START_COMMAND stays light

        spline = CubicSpline(self.times, table, axis=0, bc_type="clamped")
        self.coefficients = np.ascontiguousarray(spline.c.transpose(1, 0, 2))  # (n, 4, 24)
        self.end = table[-1].copy()

    def evaluate(self, t: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Table channels (24,), their first and second time derivatives at t [s]."""
        if t >= self.path.duration:
            return self.end.copy(), np.zeros(24), np.zeros(24)
        k = min(max(int((t - self.t0) / self.dt), 0), len(self.coefficients) - 1)
        c3, c2, c1, c0 = self.coefficients[k]   # highest power first
        x = max(t - self.times[k], 0.0)
        value = ((c3 * x + c2) * x + c1) * x + c0
        rate = (3.0 * c3 * x + 2.0 * c2) * x + c1
        accel = 6.0 * c3 * x + 2.0 * c2
        return value, rate, accel

    def __call__(self, t: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q (9,) [rad, m], q_dot (9,) [rad/s, m/s], q_ddot (9,) [rad/s^2, m/s^2] at t [s]."""
        value, rate, accel = self.evaluate(t)
        return value[self._Q], rate[self._Q], accel[self._Q]

    def pose(self, t: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interpolated desired tip position (3,) [m], rotation (3, 3) [1], normal (3,) [1]."""
        value = self.evaluate(t)[0]
        return value[self._P], value[self._R].reshape(3, 3), value[self._N]


class FlowSchedule:
    """Q_ref(t) of a RasterPath as a table of its jumps: one bisect per call (0.3 us) instead
    of RasterPath.q_ref's vectorised geometry (~3 us per scalar call constant, ~115 us pulsed).

    Q_ref is piecewise constant. Its jumps are found on a grid of `grid` [s] (the centre
    square is crossed along rows tens of mm long, so no inside/outside interval is shorter
    than a grid step) and located by bisection to `tol` [s]; the end of the path is exact.
    Equal to RasterPath.q_ref except within tol of a jump (tested).
    """

    def __init__(self, path: RasterPath, grid: float = 1e-3, tol: float = 1e-12):
        times = np.append(np.arange(0.0, path.duration, grid), path.duration)
        q = path.q_ref(times)
        jumps = []
        for i in np.flatnonzero(np.diff(q[:-1]) != 0.0):  # inside the path; its end is added exactly
            a, b = float(times[i]), float(times[i + 1])
            qa = float(path.q_ref(a))
            while b - a > tol:
                m = 0.5 * (a + b)
                a, b = (m, b) if float(path.q_ref(m)) == qa else (a, m)
            jumps.append(b)
        jumps.append(path.duration)
        #: jump times [s], increasing; Q_ref is values[k] on [times[k-1], times[k])
        self.times = jumps
        self.values = [float(path.q_ref(0.0))] + [float(path.q_ref(t)) for t in jumps]

    def __call__(self, t: float) -> float:
        """Q_ref [m^3/s] at t [s]."""
        return self.values[bisect.bisect_right(self.times, t)]

    def jumps_between(self, t0: float, t1: float):
        """Jump times [s] strictly inside (t0, t1)."""
        return [t for t in self.times if t0 < t < t1]


@functools.lru_cache(maxsize=8)
def flow_schedule(params: PathParameters = PATH_PARAMETERS, geometry: ArmGeometry = ARM_GEOMETRY) -> FlowSchedule:
    """The FlowSchedule of one parameter set, computed once and cached."""
    return FlowSchedule(planned_path(params, geometry)[0])


@functools.lru_cache(maxsize=8)
def planned_path(params: PathParameters = PATH_PARAMETERS,
                 geometry: ArmGeometry = ARM_GEOMETRY) -> Tuple[RasterPath, JointTrajectory]:
    """The path and its joint trajectory for one parameter set, computed once and cached
    (both are deterministic functions of the frozen parameters)."""
    path = RasterPath(params, geometry)
    return path, JointTrajectory(path)


def start_values(params: PathParameters = PATH_PARAMETERS,
                 geometry: ArmGeometry = ARM_GEOMETRY) -> Tuple[Tuple[float, ...], float, float]:
    """(joint command q (9,) [rad, m], Q_ref [m^3/s]) of the path at t = 0, and its duration [s].

    q is the IK of the start pose, the first sample of JointTrajectory, which the clamped
    spline passes through with zero rate and (the path at rest during the dwell) zero
    acceleration: the path FMU's first output, without planning the whole path.
    """
    path = RasterPath(params, geometry)
    position, rotation, _, _ = path.pose(0.0)
    q = inverse_kinematics(position[None], rotation[None], geometry)[0]
    return tuple(float(v) for v in q), float(path.q_ref(0.0)), float(path.duration)


#: joint commands theta1..theta5, d6, theta7..theta9 [rad, m] and flow reference [m^3/s] of
#: the default path at t = 0: the start values of the inputs fed by the path (arm, coupling,
#: flow controller), so that each of those units alone starts where the path starts; and
#: the default path's duration [s]
START_COMMAND, START_Q_REF, PATH_DURATION = start_values()


def plot(filename: str, params: PathParameters = PATH_PARAMETERS, geometry: ArmGeometry = ARM_GEOMETRY) -> None:
    """PNG of the desired nozzle path over the dome and of theta8 (and theta9) along it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path, traj = planned_path(params, geometry)
    t = traj.times
    q = traj.samples
    yz = path.planar_point(path.arc_length(t)) * 1e3
    fig, axes = plt.subplots(1, 3, figsize=(19, 6.2))
    ax = axes[0]
    g = np.linspace(-0.5 * params.side, 0.5 * params.side, 101)
    Y, Z = np.meshgrid(g, g)
    point, _ = path.surface(np.stack([Y, Z], axis=-1))
    height = (point[..., 0] - path.apex[0] + params.dome_height) * 1e3
    cs = ax.contourf(Y * 1e3, Z * 1e3, height, levels=20, cmap="Greys")
    fig.colorbar(cs, ax=ax, label="dome height above its rim [mm]")
    ax.plot(yz[:, 0], yz[:, 1], "C0", lw=0.8, label="desired nozzle path")
    a = 0.5 * params.centre_square * 1e3
    ax.plot([-a, a, a, -a, -a], [-a, -a, a, a, -a], "C3--", lw=1, label="pulsed pattern: no flow inside")
    rcm = -np.asarray(params.apex_from_rcm) * 1e3
    ax.plot(rcm[1], rcm[2], "k^", label="RCM (projected)")
    ax.set_xlabel("y0 - y_apex [mm]"); ax.set_ylabel("z0 - z_apex [mm]")
    ax.set_aspect("equal"); ax.legend(loc="lower left", fontsize=8)
    ax.set_title("desired path over the dome (looking along -x0)")
    ax = axes[1]
    sc = ax.scatter(yz[::4, 0], yz[::4, 1], c=q[::4, 7], s=2, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="theta8 [rad]")
    ax.set_aspect("equal"); ax.set_xlabel("y0 - y_apex [mm]"); ax.set_ylabel("z0 - z_apex [mm]")
    ax.set_title("wrist pitch theta8 along the path")
    ax = axes[2]
    ax.plot(t, q[:, 7], label="theta8")
    ax.plot(t, q[:, 8], label="theta9", lw=0.7)
    ax.set_xlabel("t [s]"); ax.set_ylabel("[rad]"); ax.legend(); ax.grid(alpha=0.3)
    ax.set_title(f"theta8 in [{q[:, 7].min():.2f}, {q[:, 7].max():.2f}] rad, centre "
                 f"{traj(path.t_start + 0.5 * (path.duration - path.t_start))[0][7]:.2f} rad")
    fig.tight_layout()
    fig.savefig(filename, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2 or argv[0] != "plot":
        print("usage: python -m units.path plot FILE.png", file=sys.stderr)
        return 2
    plot(argv[1])
    print(f"wrote {argv[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
