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
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from units.ports import replace_from_ports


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
    """

    gain: float = 5.0
    feedforward: float = 1.0
    allow_retraction: bool = False

    def __post_init__(self):
        for name in ("gain", "feedforward"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"flow controller parameter {name} must be a finite number >= 0 [1], "
                                 f"got {value!r}")


FLOW_CONTROLLER = FlowControllerParameters()
#: FlowControllerParameters field -> FMU parameter port
PARAMETER_PORTS = {"gain": "gain", "feedforward": "feedforward", "allow_retraction": "allow_retraction"}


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
