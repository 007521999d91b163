"""The workspace map of one run: the signed stand-off error at every recorded point of the
printed raster over the dome (Y0-Z0 of the desired path), and the same error against the
wrist angle theta8 (where in the joint space the error is large)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict

import numpy as np

from master.endo_am.metrics import STANDOFF, standoff_error
from master.engine.plotting import headless_pyplot

#: the columns a map needs
MAP_COLUMNS = ("path.y_des", "path.z_des", "path.x_des", "arm.x_tip", "arm.theta8")


def workspace_map(c: Dict[str, np.ndarray], path: Path, title: str) -> Path:
    """PNG at path: (left) the raster coloured by the stand-off error [mm], the points where
    the nozzle is in the surface (error below -0.4 mm) outlined in black; (right) the error
    against theta8. Only printing points (Q_ref > 0) when the flow reference is recorded."""
    from matplotlib.colors import TwoSlopeNorm  # matplotlib loads only when a map is drawn

    plt = headless_pyplot()
    e = standoff_error(c) * 1e3
    keep = c["path.Q_ref"] > 0 if "path.Q_ref" in c else np.ones_like(e, dtype=bool)
    if not keep.any():
        keep = np.ones_like(e, dtype=bool)
    y, z, e, th = c["path.y_des"][keep] * 1e3, c["path.z_des"][keep] * 1e3, e[keep], c["arm.theta8"][keep]
    lim = max(float(np.nanmax(np.abs(e))), STANDOFF * 1e3, 1e-9)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1.2, 1]})
    hit = e < -STANDOFF * 1e3
    if hit.any():  # a black halo under the points in the surface
        ax.scatter(y[hit], z[hit], s=40, color="k", label=f"in the surface ({hit.sum()} of {len(e)} points)")
        ax.legend(loc="upper right", fontsize=8)
    sc = ax.scatter(y, z, c=e, s=6, cmap="RdBu", norm=TwoSlopeNorm(0.0, -lim, lim))
    ax.set_aspect("equal")
    ax.set_xlabel("Y0 desired [mm]")
    ax.set_ylabel("Z0 desired [mm]")
    fig.colorbar(sc, ax=ax, label="stand-off error x_tip - x_des [mm]")
    bx.scatter(th, e, c=e, s=4, cmap="RdBu", norm=TwoSlopeNorm(0.0, -lim, lim))
    bx.axhline(-STANDOFF * 1e3, color="k", lw=0.8, ls="--", label="surface (-0.4 mm)")
    bx.set_xlabel("wrist angle theta8 [rad]")
    bx.set_ylabel("stand-off error [mm]")
    bx.grid(True, alpha=0.3)
    bx.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
