"""Plots of a run's results as PNG (matplotlib, Agg), axes in display units.

Figures (selected by ``plots:`` in the scenario; ``auto`` = every figure whose columns
were recorded). Columns are found by the unit names our scenarios use (path, arm,
extruder, flow_controller) and the variable names of docs/interfaces.md.

* ``fig4`` (paper Fig. 4): Q_out against Q_ref [mm^3/s]; P_r, P_1, P_2 [kPa] over time.
* ``fig5`` (paper Fig. 5): nozzle path in the Y0-Z0 plane, desired vs actual [mm]; signed
  stand-off error along X0, x_tip - x_des [mm], over time (the paper's definition, Sec. III:
  the dome's outward axis is +X0, so positive is away from the dome), with the distance
  along the local surface normal n.(p_tip - p_des) beside it; orientation error
  ||R - R_des||_F [1] over time.

Only :func:`standoff_error` and :func:`orientation_error` compute anything; they are
shared with reports and tests.
"""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

MM = 1e3          # m -> mm
MM3_S = 1e9       # m^3/s -> mm^3/s
KPA = 1e-3        # Pa -> kPa

FIG4_COLUMNS = ("extruder.Q_out", "extruder.P_r", "extruder.P_1", "extruder.P_2")
FIG4_QREF = ("path.Q_ref", "flow_controller.Q_ref")
_R = [f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
FIG5_COLUMNS = (("path.x_des", "path.y_des", "path.z_des", "arm.x_tip", "arm.y_tip", "arm.z_tip",
                 "path.n_x", "path.n_y", "path.n_z")
                + tuple(f"arm.{r}" for r in _R) + tuple(f"path.{r}_des" for r in _R))


def read_results(path: Path) -> Dict[str, np.ndarray]:
    """results.csv -> column name -> array."""
    with open(path) as f:
        header = next(csv.reader(f))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


def standoff_error(c: Dict[str, np.ndarray]) -> np.ndarray:
    """Signed stand-off error along X0, x_tip - x_des [m] (paper Sec. III; MODEL-NOTES).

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
    return np.sqrt(sum((c[f"arm.{r}"] - c[f"path.{r}_des"]) ** 2 for r in _R))


def headless_pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path: Path, dpi: int = 120) -> Path:
    """Lay out, write the PNG, release the figure; returns path."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def fig4(c: Dict[str, np.ndarray], out: Path, title: str = "") -> Optional[Path]:
    qref = next((q for q in FIG4_QREF if q in c), None)
    if any(k not in c for k in FIG4_COLUMNS) or qref is None:
        return None
    plt = headless_pyplot()
    t = c["time"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a.plot(t, c[qref] * MM3_S, "k--", label="Q_ref")
    a.plot(t, c["extruder.Q_out"] * MM3_S, label="Q_out")
    if "extruder.Q_in" in c or "flow_controller.Q_in" in c:
        a.plot(t, c.get("flow_controller.Q_in", c.get("extruder.Q_in")) * MM3_S, alpha=0.6, label="Q_in")
    a.set_ylabel("flow rate [mm$^3$/s]")
    a.legend(loc="best")
    a.grid(alpha=0.3)
    for name, style in (("P_r", "-"), ("P_1", "-"), ("P_2", "-")):
        b.plot(t, c[f"extruder.{name}"] * KPA, style, label=name)
    b.set_ylabel("pressure [kPa]")
    b.set_xlabel("time [s]")
    b.legend(loc="best")
    b.grid(alpha=0.3)
    fig.suptitle(title or "Flow rates and pressures (paper Fig. 4)")
    return save_figure(fig, Path(out) / "fig4.png")


def fig5(c: Dict[str, np.ndarray], out: Path, title: str = "") -> Optional[Path]:
    if any(k not in c for k in FIG5_COLUMNS):
        return None
    plt = headless_pyplot()
    t = c["time"]
    fig = plt.figure(figsize=(11, 5))
    a = fig.add_subplot(1, 2, 1)
    a.plot(c["path.y_des"] * MM, c["path.z_des"] * MM, "k--", lw=0.8, label="desired")
    a.plot(c["arm.y_tip"] * MM, c["arm.z_tip"] * MM, lw=0.8, label="actual")
    a.set_xlabel("Y$_0$ [mm]")
    a.set_ylabel("Z$_0$ [mm]")
    a.set_aspect("equal", adjustable="datalim")
    a.legend(loc="best")
    a.grid(alpha=0.3)
    b = fig.add_subplot(2, 2, 2)
    b.plot(t, standoff_error(c) * MM, label="along X$_0$ (paper)")
    b.plot(t, normal_standoff_error(c) * MM, lw=0.7, ls="--", label="along the surface normal")
    b.axhline(-0.4, color="r", ls=":", lw=0.8, label="surface (-0.4 mm)")
    b.set_ylabel("stand-off error [mm]")
    b.legend(loc="best")
    b.grid(alpha=0.3)
    d = fig.add_subplot(2, 2, 4, sharex=b)
    d.plot(t, orientation_error(c))
    d.set_ylabel("||R - R$_{des}$||$_F$ [1]")
    d.set_xlabel("time [s]")
    d.grid(alpha=0.3)
    fig.suptitle(title or "Nozzle position and orientation (paper Fig. 5)")
    return save_figure(fig, Path(out) / "fig5.png")


FIGURES = {"fig4": fig4, "fig5": fig5}


def make_plots(results_csv: Path, names: Sequence[str], out: Path, title: str = "") -> List[Path]:
    """Draw the named figures (or all for 'auto') whose columns exist; returns the PNGs."""
    if not names:
        return []
    c = read_results(results_csv)
    if len(c.get("time", ())) < 2:
        return []
    wanted = list(FIGURES) if "auto" in names else list(names)
    made = []
    for name in wanted:
        p = FIGURES[name](c, Path(out), title)
        if p is not None:
            made.append(p)
    return made
