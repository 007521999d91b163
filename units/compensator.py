"""Wrist compensator: corrects the theta8, theta9 commands for the channel's disturbance torque.

The arm's compliant wrist (docs/arm-dynamics.md, arm sign convention) settles where the
cable spring balances the channel's torque (paper Sec. II-C, ``units.coupling``):

    K (theta - theta_cmd) = tau_dis(theta, P),   tau_dis = c P b(theta),  c = 4 R^2 L,
    b(theta) = (cos(theta) - 1) / theta + sin(theta) / 2   (odd, < 0 for theta > 0)

so a command theta_cmd = theta_d leaves the wrist straightened by tau_dis / K. The
compensator wants the wrist AT the desired angle theta_d (the path's inverse kinematics),
so the torque it must pre-load is the one at theta_d itself, and the model's equilibrium
solved for the command is explicit:

    theta_cmd = theta_d - tau_hat(theta_d, P_hat) / K_hat,   tau_hat = 4 R_hat^2 L_hat P_hat b(theta_d)

with the compensator's own estimates R_hat, L_hat, K_hat (a user studies model error by
setting them off the plant's values) and P_hat = s P_meas (s = ``pressure_scale``, 1 for
a sensor in the channel). This is the consistent solution: the angle the model predicts
for this command, the root of K_hat (theta - theta_cmd) = tau_hat(theta) found by Newton's
method (:func:`reached_angle`), is theta_d. Iteration is only needed for that forward
question (where does a command take the wrist); the inverse needs none. Since tau_hat
enters only as R_hat^2 L_hat / K_hat, an error of R_hat by a factor (1 + e) acts as one of
K_hat by 1 / (1 + e)^2.

**Rates.** The arm extrapolates the wrist command over each step with its rate (and an
acceleration it estimates from successive rates), so the corrected command's rate is
given consistently, by the chain rule:

    theta_cmd' = theta_d' (1 - c_hat P_hat b'(theta_d) / K_hat) - c_hat b(theta_d) P_hat' / K_hat

theta_d' from the path; P_hat' from the pressure filter below (or, with no filter, the
backward difference of P_meas over the last step; 0 on the first step).

**Pressure filter.** Optional first-order low-pass of P_meas with time constant T_f [s]
(``pressure_filter``), exact for the held input; its rate is (P_meas - P_f) / T_f. White
measurement noise of standard deviation sigma per step h leaves sigma sqrt((1 - a) / (1 + a)),
a = exp(-h / T_f), about sigma sqrt(h / (2 T_f)); the price is a lag T_f behind pressure
changes (P_2 changes by at most tens of kPa/s along the paper's cases).

**Feedback (optional).** With a joint sensor, integral action on the measured angle:
z' = k_i (theta_d - theta_meas), |z| <= z_max, added to the command (and k_i (theta_d -
theta_meas) to its rate). With the massless wrist, theta follows the command with the gain
1 / (1 + g), g = -tau'(theta) / K, so the error decays at about k_i / (1 + g) [1/s]; it removes
the steady part of a model error that the feedforward leaves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from units.arm_parameters import ARM_DYNAMICS
from units.coupling import COUPLING, bend_bracket
from units.fmu_parameters import replace_from_ports


#: below this |theta| [rad] b' is summed as its series (the closed form cancels to O(theta^2))
DERIVATIVE_SERIES_THRESHOLD = 0.3
#: coefficients (-1)^j j (2j+1) / (2j+2)! of theta^(2j), j = 1..8 (the next term is < 1e-17 b'
#: for |theta| < 0.3)
_DERIVATIVE_SERIES = tuple((-1) ** j * j * (2 * j + 1) / math.factorial(2 * j + 2) for j in range(1, 9))


def bend_bracket_derivative(theta: float) -> float:
    """b'(theta) = -sin(theta)/theta + 2 sin^2(theta/2)/theta^2 + cos(theta)/2 [1/rad]
    (cos(theta) - 1 written as -2 sin^2(theta/2), without its cancellation).

    Near 0 the term-wise derivative of the series of ``units.coupling.bend_bracket``:
    sum_j (-1)^j j (2j+1) / (2j+2)! theta^(2j) = -theta^2/8 + theta^4/72 - ...
    """
    if abs(theta) < DERIVATIVE_SERIES_THRESHOLD:
        t2 = theta * theta
        acc = 0.0
        for c in reversed(_DERIVATIVE_SERIES):
            acc = acc * t2 + c
        return acc * t2
    s = math.sin(0.5 * theta) / theta
    return -math.sin(theta) / theta + 2.0 * s * s + 0.5 * math.cos(theta)


@dataclass(frozen=True)
class CompensatorParameters:
    """The compensator's model and options (FMU parameter names in brackets).

    radius [R_hat] m, length [L_hat] m: the channel's estimated radius and bent length
        (defaults: the coupling unit's, ``units.coupling.COUPLING``).
    stiffness [K_hat] N m/rad: the estimated wrist spring constant (default: the arm's).
    pressure_scale [pressure_scale] 1: P_hat = pressure_scale P_meas (1: the sensor is in
        the channel; a reservoir sensor needs the model's P_2 / P_r ratio, right only at
        steady flow).
    feedforward [feedforward]: apply the feedforward correction.
    pressure_filter [pressure_filter] s: low-pass time constant of P_meas (0: none).
    feedback_gain [feedback_gain] 1/s: integral gain k_i on theta_d - theta_meas (0: off).
    feedback_limit [feedback_limit] rad: bound z_max of the integral.
    """

    radius: float = COUPLING.radius8
    length: float = COUPLING.length8
    stiffness: float = ARM_DYNAMICS.spring_K
    pressure_scale: float = 1.0
    feedforward: bool = True
    pressure_filter: float = 0.0
    feedback_gain: float = 0.0
    feedback_limit: float = 0.3

    def __post_init__(self):
        units = {"radius": ("R_hat", "m"), "length": ("L_hat", "m"), "stiffness": ("K_hat", "N.m/rad")}
        for field, (port, unit) in units.items():
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"compensator parameter {port} must be a finite number > 0 [{unit}], got {value!r}")
        for field, unit in (("pressure_scale", "1"), ("pressure_filter", "s"), ("feedback_gain", "1/s"),
                            ("feedback_limit", "rad")):
            value = getattr(self, field)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"compensator parameter {field} must be a finite number >= 0 [{unit}], "
                                 f"got {value!r}")

    @property
    def torque_factor(self) -> float:
        """c_hat = 4 R_hat^2 L_hat [m^3]: tau_hat = c_hat P b(theta)."""
        return 4.0 * self.radius * self.radius * self.length


COMPENSATOR = CompensatorParameters()
#: CompensatorParameters field -> FMU parameter port
PARAMETER_PORTS = {"radius": "R_hat", "length": "L_hat", "stiffness": "K_hat", "pressure_scale": "pressure_scale",
                   "feedforward": "feedforward", "pressure_filter": "pressure_filter",
                   "feedback_gain": "feedback_gain", "feedback_limit": "feedback_limit"}


def parameters_from_ports(values, base: CompensatorParameters = COMPENSATOR) -> CompensatorParameters:
    """The compensator's parameters from FMU parameter values by port name."""
    return replace_from_ports(base, values, PARAMETER_PORTS)


def feedforward_command(theta_d: float, pressure: float, params: CompensatorParameters) -> float:
    """theta_cmd [rad] that puts the model's wrist at theta_d [rad] under pressure [Pa]."""
    return theta_d - params.torque_factor * pressure * bend_bracket(theta_d) / params.stiffness


def feedforward_rate(theta_d: float, theta_d_dot: float, pressure: float, pressure_dot: float,
                     params: CompensatorParameters) -> float:
    """d/dt of :func:`feedforward_command` [rad/s] for theta_d' [rad/s] and P' [Pa/s]."""
    c_k = params.torque_factor / params.stiffness
    return (theta_d_dot * (1.0 - c_k * pressure * bend_bracket_derivative(theta_d))
            - c_k * bend_bracket(theta_d) * pressure_dot)


def reached_angle(theta_cmd: float, pressure: float, params: CompensatorParameters) -> float:
    """The model's wrist angle [rad] for a command theta_cmd [rad]: the root of
    K_hat (theta - theta_cmd) - c_hat P b(theta) = 0 (Newton; the left side has slope
    K_hat - c_hat P b'(theta) >= K_hat > 0 for P >= 0, so the root is unique)."""
    c, k = params.torque_factor * pressure, params.stiffness
    theta = theta_cmd
    for _ in range(50):
        f = k * (theta - theta_cmd) - c * bend_bracket(theta)
        step = f / (k - c * bend_bracket_derivative(theta))
        theta -= step
        if abs(step) <= 1e-13 * max(1.0, abs(theta)):
            return theta
    raise RuntimeError(f"compensator: no wrist equilibrium for theta_cmd = {theta_cmd!r} rad, "
                       f"pressure = {pressure!r} Pa")


class PressureEstimate:
    """P_hat [Pa] and its rate [Pa/s] from successive measurements (module doc)."""

    def __init__(self, params: CompensatorParameters, p_meas: float):
        self.scale, self.time_constant = params.pressure_scale, params.pressure_filter
        self.value = self.scale * p_meas
        self.rate = 0.0
        self._last_input = self.value

    def update(self, p_meas: float, h: float) -> None:
        """Advance by h [s] > 0 with the measurement p_meas [Pa] held over the step."""
        u = self.scale * p_meas
        if self.time_constant > 0.0:
            self.value = u + (self.value - u) * math.exp(-h / self.time_constant)
            self.rate = (u - self.value) / self.time_constant
        else:
            self.rate = (u - self._last_input) / h
            self.value = u
        self._last_input = u
