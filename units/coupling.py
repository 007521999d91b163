"""Coupling between the pressurised fluid channel and the wrist joints (paper Sec. II-C).

The channel bent with a joint angle theta produces a torque that straightens the joint:

    tau_dis = 4 R^2 L P ((cos(theta) - 1) / theta + sin(theta) / 2)

R [m] channel radius, L [m] bent channel length, P [Pa] gauge pressure in the channel.
The bracket is odd in theta, ~ -theta^3/24 near 0, so the torque always opposes the bend.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from units.fmu_parameters import replace_from_ports

#: below this |theta| [rad] the bracket is evaluated by its Taylor series (no 0/0)
SERIES_THRESHOLD = 0.1


def bend_bracket(theta: float) -> float:
    """(cos(theta) - 1)/theta + sin(theta)/2 [1] for a joint angle theta [rad].

    Near 0 the closed form cancels catastrophically; there we use the series
    sum_j (-1)^j j / (2j+2)! theta^(2j+1) = -theta^3/24 + theta^5/360 - theta^7/13440 + ...
    (truncated after theta^11: relative error < 1e-16 for |theta| < 0.1).
    """
    if abs(theta) < SERIES_THRESHOLD:
        t2 = theta * theta
        # Horner form of the series above, j = 1..5
        return theta * t2 * (-1.0 / 24 + t2 * (1.0 / 360 + t2 * (-1.0 / 13440
                                      + t2 * (1.0 / 907200 + t2 * (-1.0 / 95800320)))))
    return (math.cos(theta) - 1.0) / theta + 0.5 * math.sin(theta)


def disturbance_torque(theta: float, pressure: float, radius: float, length: float) -> float:
    """Disturbance torque tau_dis [N m] on a wrist joint at angle theta [rad].

    pressure [Pa] gauge pressure in the channel at the joint, radius [m] channel radius,
    length [m] bent length of the channel. Negative for positive theta (straightens).
    """
    return 4.0 * radius * radius * length * pressure * bend_bracket(theta)


@dataclass(frozen=True)
class CouplingParameters:
    """Fluid channel through the wrist (Sec. II-C). The paper gives no R or L per joint.

    radius8/9 [m]: the channel through the wrist is nozzle 1 itself, so R = R_1 = 1.15 mm
    (Table III). length8/9 [m]: the bent length of the channel across one EndoWrist
    joint; a da Vinci 8 mm wrist joint spans roughly its own diameter, so L = 8 mm.
    """

    radius8: float = 1.15e-3
    length8: float = 8.0e-3
    radius9: float = 1.15e-3
    length9: float = 8.0e-3


COUPLING = CouplingParameters()
#: CouplingParameters field -> FMU parameter port
PARAMETER_PORTS = {"radius8": "R8", "length8": "L8", "radius9": "R9", "length9": "L9"}


def parameters_from_ports(values, base: CouplingParameters = COUPLING) -> CouplingParameters:
    """The coupling's channel geometry from FMU parameter values by port name."""
    return replace_from_ports(base, values, PARAMETER_PORTS)
