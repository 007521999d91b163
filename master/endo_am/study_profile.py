"""The Endo AM profile of the study: named metrics of the nozzle (stand-off and
orientation error, from :mod:`master.endo_am.metrics`), of the instrument (nozzle-2
pressure, disturbance torques) and of the wrist; the verdict "clear of the surface"; a
divergence limit; and the workspace map (:mod:`master.endo_am.workspace`).

Every metric is computed over the recorded rows of a run, in SI units.
"""
from __future__ import annotations

from typing import Dict

import numpy as np

from master.endo_am.metrics import STANDOFF, flow_error, orientation_error, standoff_error
from master.endo_am.workspace import MAP_COLUMNS, workspace_map
from master.engine.study import Metric, StudyProfile, Verdict

STANDOFF_COLUMNS = ("arm.x_tip", "path.x_des")
ORIENTATION_COLUMNS = tuple(f"arm.R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)) + tuple(
    f"path.R{i}{j}_des" for i in (1, 2, 3) for j in (1, 2, 3))
#: a stand-off error beyond this [m] means the coupled run went off (25 times the stand-off)
DIVERGED = 25 * STANDOFF


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def standoff_min(c): return float(np.min(standoff_error(c)))
def standoff_max(c): return float(np.max(standoff_error(c)))
def standoff_rms(c): return _rms(standoff_error(c))
def orientation_max(c): return float(np.max(orientation_error(c)))
def orientation_rms(c): return _rms(orientation_error(c))
def p2_max(c): return float(np.max(c["extruder.P_2"]))
def q_out_max(c): return float(np.max(c["extruder.Q_out"]))
def q_out_error_rms(c): return _rms(flow_error(c))
def q_out_error_max(c): return float(np.max(np.abs(flow_error(c))))
def tau_dis8_max(c): return float(np.max(np.abs(c["coupling.tau_dis8"])))
def tau_dis9_max(c): return float(np.max(np.abs(c["coupling.tau_dis9"])))
def theta8_max(c): return float(np.max(np.abs(c["arm.theta8"])))


METRICS: Dict[str, Metric] = {m.name: m for m in (
    Metric("standoff_min", standoff_min, STANDOFF_COLUMNS,
           "most negative stand-off error x_tip - x_des (below -0.4 mm: in the surface)", ("mm", 1e3)),
    Metric("standoff_max", standoff_max, STANDOFF_COLUMNS, "largest stand-off error (away from the dome)",
           ("mm", 1e3)),
    Metric("standoff_rms", standoff_rms, STANDOFF_COLUMNS, "RMS stand-off error", ("mm", 1e3)),
    Metric("orientation_max", orientation_max, ORIENTATION_COLUMNS, "largest ||R - R_des||_F", ("1", 1.0)),
    Metric("orientation_rms", orientation_rms, ORIENTATION_COLUMNS, "RMS ||R - R_des||_F", ("1", 1.0)),
    Metric("P_2_max", p2_max, ("extruder.P_2",), "largest nozzle-2 pressure (pressure spikes)", ("kPa", 1e-3)),
    Metric("Q_out_max", q_out_max, ("extruder.Q_out",), "largest outlet flow", ("mm3/s", 1e9)),
    Metric("Q_out_error_rms", q_out_error_rms, ("extruder.Q_out", "path.Q_ref"),
           "RMS of Q_out - Q_ref from the dwell to the path end (flow tracking)", ("mm3/s", 1e9)),
    Metric("Q_out_error_max", q_out_error_max, ("extruder.Q_out", "path.Q_ref"),
           "largest |Q_out - Q_ref| from the dwell to the path end", ("mm3/s", 1e9)),
    Metric("tau_dis8_max", tau_dis8_max, ("coupling.tau_dis8",), "largest |disturbance torque| on joint 8",
           ("mN m", 1e3)),
    Metric("tau_dis9_max", tau_dis9_max, ("coupling.tau_dis9",), "largest |disturbance torque| on joint 9",
           ("mN m", 1e3)),
    Metric("theta8_max", theta8_max, ("arm.theta8",), "largest |wrist angle theta8|", ("rad", 1.0)),
)}


def clear(row) -> bool:
    return row["standoff_min"] > -STANDOFF


class EndoAmStudyProfile(StudyProfile):
    metrics = METRICS
    default_metrics = ("standoff_min", "standoff_rms", "orientation_max", "P_2_max", "tau_dis8_max")
    verdicts = (Verdict("clear", "the nozzle stays clear of the surface: standoff_min above -0.4 mm", clear,
                        ("standoff_min",)),)
    headline = ("standoff_min", -1)   # the most negative stand-off error is the worst run
    map_columns = MAP_COLUMNS
    workspace_map = staticmethod(workspace_map)

    def diverged(self, table):
        why = super().diverged(table)
        if why is None and all(c in table for c in STANDOFF_COLUMNS):
            e = np.abs(standoff_error(table))
            if e.max() > DIVERGED:
                why = (f"stand-off error {e.max() * 1e3:.3g} mm at t = {table['time'][np.argmax(e)]:g} s, "
                       f"beyond {DIVERGED * 1e3:g} mm")
        return why


ENDO_AM_STUDY = EndoAmStudyProfile()
