"""The Endo AM metrics, defined once: the stand-off error and the orientation error of the
nozzle, computed from results columns (``arm.*_tip``, ``arm.R*``, ``path.*_des``,
``path.n_*``; docs/interfaces.md).

The flow tracking error is Q_out - Q_ref from the end of the path's dwell to the path's end
(the flow rises from rest during the dwell, and after the end Q_ref is 0 for good while the
instrument empties over its ~10 s time constant: either would measure the start-up or the
stop, not the tracking).

The stand-off error is the paper's (Sec. III and IV: "errors in the stand-off height -
axis X0 in the base frame - as simple differences"): x_tip - x_des along X0, signed,
positive away from the dome. The distance along the local dome normal is a second metric
with its own name, :func:`normal_standoff_error`.
"""
from __future__ import annotations

from typing import Dict

import numpy as np

from units.path import PATH_PARAMETERS

DWELL = PATH_PARAMETERS.dwell        # s, the path waits at its start point while the flow rises
STANDOFF = PATH_PARAMETERS.standoff   # m, the nominal stand-off (Sec. III): an error below -STANDOFF is in the surface
ROTATION = tuple(f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))


def standoff_error(c: Dict[str, np.ndarray]) -> np.ndarray:
    """Signed stand-off error along X0, x_tip - x_des [m] (paper Sec. III).

    X0 is the dome's outward axis, so negative means into the printing surface. On the
    dome's flanks a tangential slip of the tip shows here too, as it does in the paper.
    """
    return c["arm.x_tip"] - c["path.x_des"]


def normal_standoff_error(c: Dict[str, np.ndarray]) -> np.ndarray:
    """Signed error along the local outward dome normal, n.(p_tip - p_des) [m]."""
    d = [c[f"arm.{a}_tip"] - c[f"path.{a}_des"] for a in "xyz"]
    return c["path.n_x"] * d[0] + c["path.n_y"] * d[1] + c["path.n_z"] * d[2]


def orientation_error(c: Dict[str, np.ndarray]) -> np.ndarray:
    """Frobenius norm ||R - R_des||_F [1] per row."""
    return np.sqrt(sum((c[f"arm.{r}"] - c[f"path.{r}_des"]) ** 2 for r in ROTATION))


def flow_error(c: Dict[str, np.ndarray]) -> np.ndarray:
    """Q_out - Q_ref [m^3/s] per row from the dwell's end (``time`` >= DWELL) to the last row
    with Q_ref > 0 (the path's end; all rows after the dwell if Q_ref never returns to 0)."""
    t, q_ref = c["time"], c["path.Q_ref"]
    flowing = np.flatnonzero(q_ref > 0.0)
    end = t[flowing[-1]] if len(flowing) else t[-1]
    rows = (t >= DWELL) & (t <= end)
    return c["extruder.Q_out"][rows] - q_ref[rows]
