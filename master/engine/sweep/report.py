"""What a sweep writes: sweep.csv, sweep.md (with the summary per algorithm) and the
error and wall-time plots. Display units and accuracy targets come from the profile."""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import List, Tuple

import numpy as np

from master.engine.plotting import headless_pyplot, save_figure
from master.engine.sweep.compare import by_algorithm


def write_tables(out: Path, rows: List[dict], names, reference_kind: str, profile) -> Tuple[Path, Path]:
    cols = ["step", "algorithm", "status"]
    for n in names:
        cols += [f"max_{n}", f"rms_{n}", f"order_{n}"]
    cols += ["wall_time", "rtf", "iterations", "reason", "folder"]
    csv_path = out / "sweep.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([r.get(c, "") for c in cols])
    md = out / "sweep.md"

    def fmt(x, digits=3):
        if isinstance(x, str):
            return x
        if x is None or (isinstance(x, float) and math.isnan(x)):
            return "-"
        if isinstance(x, float) and math.isinf(x):
            return "inf"
        return f"{x:.{digits}g}"

    head = ["step [ms]", "algorithm", "status"]
    for n in names:
        unit, _ = profile.display(n)
        head += [f"{n} max [{unit}]", f"{n} RMS [{unit}]", "order"]
    head += ["wall [s]", "RTF", "iter/step", "reason"]
    lines = [f"Errors against {reference_kind}.", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    for r in rows:
        cells = [fmt(r["step"] * 1e3), r["algorithm"], r["status"]]
        for n in names:
            _, scale = profile.display(n)
            cells += [fmt(r.get(f"max_{n}", math.nan) * scale), fmt(r.get(f"rms_{n}", math.nan) * scale),
                      fmt(r.get(f"order_{n}", math.nan), 2)]
        cells += [fmt(r.get("wall_time"), 3), fmt(r.get("rtf"), 3), fmt(r.get("iterations"), 3),
                  (r.get("reason") or "").replace("|", "/")[:120]]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [""] + summary_lines(rows, names, profile)
    md.write_text("\n".join(lines) + "\n")
    return csv_path, md


def summary_lines(rows: List[dict], names, profile) -> List[str]:
    """Per algorithm: the largest step meeting each target, the largest stable step, the
    unstable/failed steps, and the cost at the target step."""
    targets = {n: t for n, t in profile.targets.items() if n in names}
    head_targets = [f"largest step with {n} error <= {t * profile.display(n)[1]:g} {profile.display(n)[0]} [ms]"
                    for n, t in targets.items()]
    head = ["algorithm", *head_targets, "largest ok step [ms]", "unstable / failed at [ms]",
            "wall time at the target step [s]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for alg, group in by_algorithm(rows).items():
        cells, wall = [], "-"
        for n, target in targets.items():
            good = [r for r in group if r["status"] == "ok" and r.get(f"max_{n}", math.inf) <= target]
            cells.append(f"{good[-1]['step'] * 1e3:g}" if good else "none")
            if good and wall == "-":
                wall = f"{good[-1]['wall_time']:.3g}"
        ok = [r for r in group if r["status"] == "ok"]
        bad = [f"{r['step'] * 1e3:g}" for r in group if r["status"] != "ok"]
        largest_ok = f"{ok[-1]['step'] * 1e3:g}" if ok else "none"
        lines.append(f"| {alg} | " + " | ".join(cells + [largest_ok, ", ".join(bad) or "-", wall]) + " |")
    return lines


def write_plots(out: Path, rows: List[dict], names, profile, prefix: str = "sweep") -> List[Path]:
    plt = headless_pyplot()
    algs = list(dict.fromkeys(r["algorithm"] for r in rows))
    made = []
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.8), squeeze=False)
    for ax, name in zip(axes[0], names):
        unit, scale = profile.display(name)
        for i, alg in enumerate(algs):
            pts = sorted((r["step"], r.get(f"max_{name}", math.nan) * scale, r["status"]) for r in rows
                         if r["algorithm"] == alg)
            h = np.array([p[0] for p in pts]) * 1e3
            e = np.array([p[1] for p in pts])
            good = np.array([p[2] == "ok" for p in pts]) & np.isfinite(e) & (e > 0)
            ax.loglog(h[good], e[good], "o-", color=f"C{i}", label=alg)
            bad = ~good
            if bad.any():
                top = np.nanmax(e[good]) if good.any() else 1.0
                ax.loglog(h[bad], np.full(bad.sum(), top * 3), "x", color=f"C{i}", ms=9)
        if name in profile.targets:
            target = profile.targets[name] * scale
            ax.axhline(target, color="k", ls="--", lw=0.8)
            ax.annotate(f"{target:g} {unit}", (0.02, target), fontsize=7,
                        xycoords=("axes fraction", "data"), va="bottom")
        ax.set_xlabel("communication step [ms]")
        ax.set_ylabel(f"max |error| [{unit}]")
        ax.set_title(name)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=8, title="x: unstable/failed", title_fontsize=7)
    made.append(save_figure(fig, out / f"{prefix}_error.png", dpi=110))
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for i, alg in enumerate(algs):
        pts = sorted((r["step"] * 1e3, r.get("wall_time", math.nan)) for r in rows if r["algorithm"] == alg)
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", color=f"C{i}", label=alg)
    ax.set_xlabel("communication step [ms]")
    ax.set_ylabel("wall time [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    made.append(save_figure(fig, out / f"{prefix}_walltime.png", dpi=110))
    return made
