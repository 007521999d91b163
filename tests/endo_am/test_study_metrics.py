"""The Endo AM study metrics (master.endo_am.profile) on a synthetic results table of four
rows whose answers are worked out by hand: stand-off error e = x_tip - x_des, its RMS
sqrt(mean(e^2)) (not the mean of |e|), the Frobenius norm of R - R_des per row, the flow
error Q_out - Q_ref from the end of the 3 s dwell to the last row with Q_ref > 0, and the
largest magnitudes of the torques and of the wrist angle."""
from __future__ import annotations

import math

import numpy as np
import pytest

from master.endo_am.profile import ENDO_AM, METRICS
from master.engine.batch import compute_metrics

DWELL = 3.0  # s, the path's dwell at its start point (units.path)
ROTATION = [f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]


def synthetic_table(e):
    """Four rows at t = 2, 3, 4, 5 s with stand-off errors e [m] (x_des = 0.05 m)."""
    x_des = np.full(4, 0.05)
    table = {"time": np.array([DWELL - 1.0, DWELL, DWELL + 1.0, DWELL + 2.0]),
             "path.x_des": x_des, "arm.x_tip": x_des + np.asarray(e)}
    eye = dict(zip(ROTATION, [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]))
    for r, v in eye.items():
        table[f"path.{r}_des"] = np.full(4, v)
        table[f"arm.{r}"] = np.full(4, v)
    # R - R_des: row 0 has 0.3 and 0.4 (norm 0.5), row 1 has 1.2 and -0.5 (norm 1.3), rows 2, 3 none
    table["arm.R11"] = table["arm.R11"] + [0.3, 0.0, 0.0, 0.0]
    table["arm.R22"] = table["arm.R22"] + [0.4, 0.0, 0.0, 0.0]
    table["arm.R13"] = table["arm.R13"] + [0.0, 1.2, 0.0, 0.0]
    table["arm.R31"] = table["arm.R31"] + [0.0, -0.5, 0.0, 0.0]
    table["extruder.P_2"] = np.array([1.0e5, 2.5e5, 2.0e5, 0.0])
    # Q_ref > 0 up to t = 4 s: the flow error counts the rows at t = 3 and 4 s: +0.3 and -0.4 mm^3/s
    table["path.Q_ref"] = np.array([1.0e-9, 2.0e-9, 2.0e-9, 0.0])
    table["extruder.Q_out"] = np.array([0.5e-9, 2.3e-9, 1.6e-9, 0.1e-9])
    table["coupling.tau_dis8"] = np.array([1e-3, -5e-3, 2e-3, 0.0])
    table["coupling.tau_dis9"] = np.array([-2e-3, 1e-3, 0.0, 0.0])
    table["arm.theta8"] = np.array([1.2, -1.4, 0.3, 0.0])
    return table


#: metric -> its value on synthetic_table(E), by hand
E = np.array([4e-4, -2e-4, 2e-4, -1e-4])  # sum of squares 25e-8 over 4 rows; sum of |e| 9e-4
EXPECTED = {
    "standoff_min": -2e-4,
    "standoff_max": 4e-4,
    "standoff_rms": 2.5e-4,                        # sqrt(25e-8 / 4); the mean of |e| would be 2.25e-4
    "orientation_max": 1.3,
    "orientation_rms": math.sqrt((0.25 + 1.69) / 4),
    "P_2_max": 2.5e5,
    "Q_out_max": 2.3e-9,
    "Q_out_error_rms": math.sqrt((0.09 + 0.16) / 2) * 1e-9,
    "Q_out_error_max": 0.4e-9,
    "tau_dis8_max": 5e-3,
    "tau_dis9_max": 2e-3,
    "theta8_max": 1.4,
}


def test_every_endo_am_metric_is_listed_here():
    assert set(METRICS) == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_endo_am_metric_on_a_table_with_hand_worked_answers(name):
    (value,) = compute_metrics(ENDO_AM, [name], synthetic_table(E)).values()
    assert value == pytest.approx(EXPECTED[name], rel=1e-12, abs=0), name


def test_clear_of_the_surface_means_no_stand_off_error_below_minus_0_4_mm():
    (clear,) = ENDO_AM.verdicts
    for e, expected in ((E, True), (E - 3.5e-4, False)):        # min -0.2 mm, then -0.55 mm
        row = compute_metrics(ENDO_AM, ["standoff_min"], synthetic_table(e))
        assert clear.fn(row) is expected, row
