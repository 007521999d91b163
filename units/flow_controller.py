"""Flow controller: proportional feedback of Q_out to a reference Q_ref (paper Sec. III).

The paper feeds back the measured output flow Q_out (not realisable in practice; its
proposed next step is pressure feedback, which a group can drop in as another FMU with
the same ports). The law here is proportional feedback with a feedforward term:

    Q_in = f Q_ref + k_p (Q_ref - Q_out),   clipped at 0 unless retraction is allowed

k_p [1] gain, f [1] feedforward gain. The open-loop extruder has unit static gain
(Q_out = Q_in at steady state), so the closed-loop fixed point is

    Q_out = Q_in = (f + k_p) / (1 + k_p) Q_ref

f = 1 (default) gives zero steady-state error for a constant reference; f = 0 is pure
proportional feedback with the classic steady-state error Q_ref / (1 + k_p).
It is algebraic: Q_in depends only on the current inputs.

No instrument measures Q_out. The second mode (``mode = "observer"``) feeds back an
estimate instead: a Luenberger observer of the linear (paper) extruder model driven by the
controller's own Q_in and corrected by a measured pressure y (P_2 in the channel or P_r at
the reservoir, ``measured``):

    x = [P_r, P_1],  x' = A x + B Q_in,  y = C x,  Q_out = P_1 / (R_12 + R_2)
    A = [[-1/(C_r R_11), 1/(C_r R_11)], [1/(C_1 R_11), -(1/R_11 + 1/(R_12 + R_2))/C_1]],
    B = [1/C_r, 0],  C = [1, 0] (P_r) or [0, R_2/(R_12 + R_2)] (P_2),
    C_r = (V_0r - V_in)/beta,  C_1 = V_1/beta   (units.extruder)

    x_hat' = A x_hat + B Q_in + L (y - C x_hat),   Q_in = f Q_ref + k_p (Q_ref - C_q x_hat)

L places the eigenvalues of A - L C at -omega and -2 omega (Ackermann's formula; the pair
(A, C) is observable for either sensor), so with the model exact the estimate error decays
as exp(-omega t) once the faster mode has gone, whatever Q_in does, and the closed loop
has the poles of the Q_out feedback plus those of the observer (separation). Over a step
with Q_in and y held the observer ODE is solved exactly (matrix exponential); the reservoir
capacitance follows the observer's own displaced volume (re-discretised when it changed by
0.1 %). The observer starts at the steady state that explains the first measurement.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from units.extruder import EXTRUDER, ExtruderParameters, linearised_resistances
from units.fmu_parameters import replace_from_ports

MODES = ("flow", "observer")
MEASURED = ("P_2", "P_r")


@dataclass(frozen=True)
class FlowControllerParameters:
    """Flow controller parameters (the paper gives no gain).

    gain [1] k_p = 5: with the Table III extruder linearised at 2 mm^3/s (open-loop
        time constants 9.9 s and 0.33 s) the continuous closed loop has poles at
        about -0.78 and -2.35 1/s: overdamped (no overshoot of Q_out), settling within
        a few seconds instead of the open loop's tens of seconds, and far from the
        stability limit of a 1-20 ms sampled loop. k_p ~ 7 would be critically damped.
    feedforward [1] f = 1: zero steady-state error (see module docstring).
    allow_retraction: False keeps Q_in >= 0 (the plunger only pushes).
    mode: "flow" (feedback of the Q_out input, the paper's) or "observer" (feedback of the
        observer's estimate from a measured pressure).
    measured: the pressure the observer is given, "P_2" or "P_r" (as the sensor's source).
    observer_omega [1/s] omega = 10: observer poles at -10 and -20 1/s, 13 times faster than
        the fastest closed-loop pole of the flow loop (-0.78, -2.35), slow enough not to pass
        much of a sensor's noise (each 1 kPa of P_2 noise is 9 um^3/s of estimated Q_out).
    """

    gain: float = 5.0
    feedforward: float = 1.0
    allow_retraction: bool = False
    mode: str = "flow"
    measured: str = "P_2"
    observer_omega: float = 10.0

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"flow controller parameter mode must be one of {MODES}, got {self.mode!r}")
        if self.measured not in MEASURED:
            raise ValueError(f"flow controller parameter measured must be one of {MEASURED}, got {self.measured!r}")
        if not (math.isfinite(self.observer_omega) and self.observer_omega > 0):
            raise ValueError(f"flow controller parameter observer_omega must be a finite number > 0 [1/s], "
                             f"got {self.observer_omega!r}")
        for name in ("gain", "feedforward"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"flow controller parameter {name} must be a finite number >= 0 [1], "
                                 f"got {value!r}")


FLOW_CONTROLLER = FlowControllerParameters()
#: FlowControllerParameters field -> FMU parameter port
PARAMETER_PORTS = {"gain": "gain", "feedforward": "feedforward", "allow_retraction": "allow_retraction",
                   "mode": "mode", "measured": "measured", "observer_omega": "observer_omega"}


def parameters_from_ports(values, base: FlowControllerParameters = FLOW_CONTROLLER) -> FlowControllerParameters:
    """The flow controller's parameters from FMU parameter values by port name."""
    return replace_from_ports(base, values, PARAMETER_PORTS)


def control_flow(Q_ref: float, Q_out: float, gain: float = FLOW_CONTROLLER.gain,
                 feedforward: float = FLOW_CONTROLLER.feedforward,
                 allow_retraction: bool = FLOW_CONTROLLER.allow_retraction) -> float:
    """Commanded input flow Q_in [m^3/s] for the reference Q_ref and output Q_out [m^3/s].

    gain [1] proportional gain k_p, feedforward [1] gain f on Q_ref. Negative results
    are clipped to 0 unless allow_retraction.
    """
    q_in = feedforward * Q_ref + gain * (Q_ref - Q_out)
    return q_in if allow_retraction else max(q_in, 0.0)


def closed_loop_flow(Q_ref: float, gain: float = FLOW_CONTROLLER.gain,
                     feedforward: float = FLOW_CONTROLLER.feedforward) -> float:
    """Steady-state Q_out = Q_in [m^3/s] of the loop with a unit-static-gain plant.

    Q_ref [m^3/s] constant reference; valid while the fixed point is not clipped.
    """
    return (feedforward + gain) / (1.0 + gain) * Q_ref


def observer_gain(a: np.ndarray, c: np.ndarray, poles) -> np.ndarray:
    """L (2,) with eigenvalues of A - L C at ``poles`` (two real values [1/s]), Ackermann:
    L = phi(A) O^-1 [0, 1]^T, phi(s) = (s - p1)(s - p2), O = [C; C A]."""
    p1, p2 = poles
    phi = a @ a - (p1 + p2) * a + p1 * p2 * np.eye(2)
    obs = np.vstack((c, c @ a))
    return phi @ np.linalg.solve(obs, np.array([0.0, 1.0]))


class FlowObserver:
    """Luenberger observer of the linear extruder from a measured pressure (module doc).

    params: the extruder model (Table III by default); measured: "P_2" or "P_r"; omega [1/s]
    slowest observer pole; y0 [Pa] first measurement; V_in [m^3] displaced volume at start.
    """

    #: relative change of the reservoir volume after which the model is re-discretised
    VOLUME_TOLERANCE = 1e-3

    def __init__(self, measured: str, omega: float, y0: float, params: ExtruderParameters = EXTRUDER,
                 V_in: float = 0.0):
        r = linearised_resistances(params)
        self.R_11, self.R_out, self.R_2 = r["R_11"], r["R_12"] + r["R_2"], r["R_2"]
        self.params, self.omega, self.V_in = params, omega, V_in
        self.c = np.array([1.0, 0.0]) if measured == "P_r" else np.array([0.0, self.R_2 / self.R_out])
        q = y0 / (self.R_11 + self.R_out) if measured == "P_r" else y0 / self.R_2
        self.x = np.array([q * (self.R_11 + self.R_out), q * self.R_out])  # steady state explaining y0
        self._h = None

    def matrices(self, V_in: float):
        """(A, B) [1/s, Pa s/m^3 / s] of the linear model with V_in [m^3] displaced."""
        p = self.params
        cr, c1 = (p.V0r - V_in) / p.beta, p.V1 / p.beta
        a = np.array([[-1.0 / (cr * self.R_11), 1.0 / (cr * self.R_11)],
                      [1.0 / (c1 * self.R_11), -(1.0 / self.R_11 + 1.0 / self.R_out) / c1]])
        return a, np.array([1.0 / cr, 0.0])

    def _discretise(self, h: float) -> None:
        from scipy.linalg import expm

        a, b = self.matrices(self.V_in)
        self.gain = observer_gain(a, self.c, (-self.omega, -2.0 * self.omega))
        m = np.zeros((4, 4))
        m[:2, :2] = a - np.outer(self.gain, self.c)
        m[:2, 2], m[:2, 3] = b, self.gain
        e = expm(m * h)
        self._phi, self._gamma = e[:2, :2], e[:2, 2:]
        self._h, self._V_model = h, self.V_in

    def step(self, q_in: float, y: float, h: float) -> None:
        """Advance the estimate by h [s] with Q_in [m^3/s] and the measurement y [Pa] held."""
        free = self.params.V0r - self.V_in
        if h != self._h or abs(self.V_in - self._V_model) > self.VOLUME_TOLERANCE * free:
            self._discretise(h)
        self.x = self._phi @ self.x + self._gamma @ np.array([q_in, y])
        self.V_in += q_in * h

    @property
    def q_out(self) -> float:
        """Estimated Q_out [m^3/s]."""
        return float(self.x[1]) / self.R_out

    @property
    def p_2(self) -> float:
        """Estimated P_2 [Pa]."""
        return float(self.x[1]) * self.R_2 / self.R_out
