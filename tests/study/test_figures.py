"""Plots: stand-off and orientation error from independent formulas; PNGs only when the
columns exist."""
from __future__ import annotations

import math

import numpy as np

from master.endo_am import metrics
from master.endo_am.figures import FIGURES
from master.engine.plotting import draw


def synthetic(n=50):
    t = np.linspace(0.0, 5.0, n)
    a = 0.3 * t                           # rotation angle of R about z0 [rad]
    normal = np.stack([np.ones(n), np.zeros(n), np.zeros(n)])  # outward normal +x0
    c = {"time": t, "path.n_x": normal[0], "path.n_y": normal[1], "path.n_z": normal[2]}
    des = np.stack([0.1 + 0 * t, 0.01 * np.sin(t), 0.002 * t])
    offset = -2e-4 * t                    # tip below the desired point along the normal [m]
    tip = des + offset * normal + np.stack([0 * t, 1e-4 + 0 * t, 0 * t])  # plus a tangential shift
    for i, ax in enumerate("xyz"):
        c[f"path.{ax}_des"], c[f"arm.{ax}_tip"] = des[i], tip[i]
    ca, sa = np.cos(a), np.sin(a)
    R = [[ca, -sa, 0 * t], [sa, ca, 0 * t], [0 * t, 0 * t, 1 + 0 * t]]
    for i in range(3):
        for j in range(3):
            c[f"arm.R{i + 1}{j + 1}"] = R[i][j]
            c[f"path.R{i + 1}{j + 1}_des"] = np.full(n, float(i == j))
    return c, offset, a


def test_standoff_and_orientation_error_formulas():
    c, offset, a = synthetic()
    # normal +x0: both stand-off errors are the offset; the tangential shift does not count
    assert np.allclose(metrics.standoff_error(c), offset, rtol=0, atol=1e-15)  # 0.1 m + 1e-4 m rounding
    assert np.allclose(metrics.normal_standoff_error(c), offset, rtol=0, atol=1e-15)
    # ||Rz(a) - I||_F = 2 sqrt(2) |sin(a/2)|
    assert np.allclose(metrics.orientation_error(c), 2 * math.sqrt(2) * np.abs(np.sin(a / 2)), rtol=1e-12)


def test_standoff_on_a_tilted_normal():
    # normal tilted by 30 deg towards +y0; tip displaced by 1 mm along y0 only
    c, _, _ = synthetic()
    c["path.n_x"][:], c["path.n_y"][:] = math.cos(math.pi / 6), math.sin(math.pi / 6)
    for ax in "xyz":
        c[f"arm.{ax}_tip"] = c[f"path.{ax}_des"] + (1e-3 if ax == "y" else 0.0)
    assert np.allclose(metrics.standoff_error(c), 0.0, atol=1e-15)                 # no X0 change
    assert np.allclose(metrics.normal_standoff_error(c), 0.5e-3, rtol=1e-12)       # 1 mm * sin 30


def test_pngs_written_only_for_recorded_columns(tmp_path):
    c, _, _ = synthetic()
    cols = list(c)
    csv = tmp_path / "results.csv"
    np.savetxt(csv, np.column_stack([c[k] for k in cols]), delimiter=",", header=",".join(cols), comments="")
    made = draw(csv, ["auto"], FIGURES, tmp_path)
    assert [p.name for p in made] == ["fig5.png"]            # no extruder columns: no fig4
    assert (tmp_path / "fig5.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    n = len(c["time"])
    c.update({"extruder.Q_out": np.full(n, 2e-9), "path.Q_ref": np.full(n, 2e-9),
              "extruder.P_r": np.full(n, 3e5), "extruder.P_1": np.full(n, 2.6e5), "extruder.P_2": np.full(n, 2.2e5)})
    cols = list(c)
    np.savetxt(csv, np.column_stack([c[k] for k in cols]), delimiter=",", header=",".join(cols), comments="")
    made = draw(csv, ["fig4"], FIGURES, tmp_path)
    assert [p.name for p in made] == ["fig4.png"]
