"""The study's Markdown summary and plots.

* ``study.md``: what was run, how many runs ended ok / diverged / failed, the table (metrics
  in the profile's display units, the profile's verdicts), the reasons of the runs that did
  not end ok, for a grid of two axes a pivot of each metric, and the plots;
* ``metric_<name>.png``: each metric against each axis of the grid (one line per
  combination of the other axes);
* ``heatmap_<name>.png``: for a grid of exactly two axes, each metric over both;
* ``map_<run>.png``: the profile's workspace map of chosen runs (drawn by the caller).
"""
from __future__ import annotations

import itertools
import math
import re
from pathlib import Path
from typing import List, Sequence

import numpy as np

from master.engine.plotting import headless_pyplot

SUMMARY = "study.md"


def fmt(x, digits: int = 4) -> str:
    if isinstance(x, float):
        return "-" if math.isnan(x) else f"{x:.{digits}g}"
    return str(x)


def safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_")


def axis_values(study, axis: str) -> list:
    if axis == "step":
        return list(study.steps)
    if axis == "algorithm":
        return list(study.algorithms)
    return list(dict(study.grid)[axis])


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _log(values) -> bool:
    return _numeric(values) and min(values) > 0 and max(values) / min(values) >= 10


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and a == b)


def _metric_value(row, name, factor):
    v = row.get(name)
    return v * factor if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def plot_metrics(folder: Path, study, rows: List[dict], profile) -> List[Path]:
    """metric_<name>.png and, for two axes, heatmap_<name>.png (see the module doc)."""
    plt = headless_pyplot()
    axes = [a for a in study.axes if len(axis_values(study, a)) > 1] or study.axes[:1]
    ok = [r for r in rows if r.get("status") == "ok"]
    paths = []
    for name in study.metrics:
        unit, factor = profile.display(name)
        fig, subs = plt.subplots(1, len(axes), figsize=(5.2 * len(axes), 4), squeeze=False)
        for ax, axis in zip(subs[0], axes):
            xs = axis_values(study, axis)
            others = [a for a in axes if a != axis]
            for combo in itertools.product(*[axis_values(study, o) for o in others]):
                pts = []
                for i, x in enumerate(xs):
                    match = [r for r in ok if _same(r.get(axis), x)
                             and all(_same(r.get(o), c) for o, c in zip(others, combo))]
                    if match:
                        pts.append((x if _numeric(xs) else i, _metric_value(match[0], name, factor)))
                if pts:
                    label = ", ".join(f"{o}={fmt(c)}" for o, c in zip(others, combo)) or None
                    ax.plot(*zip(*pts), "o-", label=label)
            if _log(xs):
                ax.set_xscale("log")
            if not _numeric(xs):
                ax.set_xticks(range(len(xs)), [str(x) for x in xs])
            ax.set_xlabel(axis)
            ax.set_ylabel(f"{name} [{unit}]" if unit else name)
            ax.grid(True, alpha=0.3)
            if others and len(ax.get_lines()) <= 10:
                ax.legend(fontsize=7)
        fig.suptitle(f"{study.name}: {name}")
        fig.tight_layout()
        path = Path(folder) / f"metric_{safe(name)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
        if len(axes) == 2:
            paths.append(_heatmap(plt, folder, study, ok, name, axes, unit, factor))
    return paths


def _heatmap(plt, folder, study, ok, name, axes, unit, factor) -> Path:
    ys, xs = axis_values(study, axes[0]), axis_values(study, axes[1])
    z = np.full((len(ys), len(xs)), np.nan)
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            match = [r for r in ok if _same(r.get(axes[0]), y) and _same(r.get(axes[1]), x)]
            if match:
                z[i, j] = _metric_value(match[0], name, factor)
    fig, ax = plt.subplots(figsize=(1.3 * len(xs) + 3, 0.7 * len(ys) + 2.5))
    im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
    for i, j in itertools.product(range(len(ys)), range(len(xs))):
        if np.isfinite(z[i, j]):
            ax.text(j, i, f"{z[i, j]:.3g}", ha="center", va="center", fontsize=8, color="w")
    ax.set_xticks(range(len(xs)), [fmt(x) for x in xs])
    ax.set_yticks(range(len(ys)), [fmt(y) for y in ys])
    ax.set_xlabel(axes[1])
    ax.set_ylabel(axes[0])
    fig.colorbar(im, ax=ax, label=f"{name} [{unit}]" if unit else name)
    ax.set_title(f"{study.name}: {name}")
    fig.tight_layout()
    path = Path(folder) / f"heatmap_{safe(name)}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _header(name, profile) -> str:
    unit, _ = profile.display(name)
    return f"{name} [{unit}]" if unit else name


def write_summary(folder: Path, study, rows: List[dict], profile, wall_time: float, plots: Sequence[Path],
                  maps: Sequence[Path], workers: str) -> Path:
    verdicts = profile.verdicts_for(study.metrics)
    counts = {s: sum(r.get("status") == s for r in rows) for s in ("ok", "diverged", "failed")}
    keys = [k for k, _ in study.grid]
    lines = [f"# Study {study.name}", ""]
    if study.description:
        lines += [study.description, ""]
    lines += [f"Base scenario: `{study.scenario}`" + (f", stop {study.stop:g} s" if study.stop else ""),
              "Grid: " + "; ".join(f"`{k}` = {', '.join(fmt(v) for v in vs)}" for k, vs in study.grid),
              f"Steps: {', '.join(f'{h:g}' for h in study.steps)} s; algorithms: {', '.join(study.algorithms)}",
              f"{len(rows)} runs: {counts['ok']} ok, {counts['diverged']} diverged, {counts['failed']} failed; "
              f"{wall_time:.1f} s of wall time on {workers}.",
              "Metrics are computed from the recorded rows of each run; table: `study.csv` (SI units).", ""]
    for v in verdicts:
        lines.append(f"* **{v.name}**: {v.description}")
    if verdicts:
        lines.append("")
    head = ["run", *keys, "step [ms]", "algorithm", "status", *(_header(m, profile) for m in study.metrics),
            *(v.name for v in verdicts), "wall [s]"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["run"], *(fmt(r.get(k)) for k in keys), fmt(r["step"] * 1e3), r["algorithm"], r["status"]]
        cells += [fmt(_metric_value(r, m, profile.display(m)[1])) for m in study.metrics]
        cells += [("yes" if v.fn(r) else "no") if r["status"] == "ok" else "-" for v in verdicts]
        cells.append(fmt(r.get("wall_time"), 3))
        lines.append("| " + " | ".join(cells) + " |")
    bad = [r for r in rows if r.get("status") != "ok"]
    if bad:
        lines += ["", "Runs that did not end ok:", ""]
        lines += [f"* `{r['run']}` ({', '.join(f'{k}={fmt(r.get(k))}' for k in keys)}, step {r['step']:g} s, "
                  f"{r['algorithm']}): {r['status']}: {r.get('reason') or '-'}" for r in bad]
    axes = [a for a in study.axes if len(axis_values(study, a)) > 1]
    if len(axes) == 2:
        lines += _pivots(study, rows, profile, axes)
    if plots or maps:
        lines += ["", "## Plots", ""] + [f"![{p.stem}]({p.name})" for p in [*plots, *maps]]
    path = Path(folder) / SUMMARY
    path.write_text("\n".join(lines) + "\n")
    return path


def _pivots(study, rows, profile, axes) -> List[str]:
    ys, xs = axis_values(study, axes[0]), axis_values(study, axes[1])
    verdicts = profile.verdicts_for(study.metrics)
    out = []

    def cell(y, x, fn):
        match = [r for r in rows if _same(r.get(axes[0]), y) and _same(r.get(axes[1]), x)]
        if not match:
            return ""
        r = match[0]
        return fn(r) if r["status"] == "ok" else r["status"]

    for name in study.metrics:
        _, factor = profile.display(name)
        out += ["", f"{_header(name, profile)} ({axes[0]} down, {axes[1]} across):", "",
                "| " + " | ".join([axes[0], *(fmt(x) for x in xs)]) + " |", "|" + "---|" * (len(xs) + 1)]
        for y in ys:
            out.append("| " + " | ".join([fmt(y), *(cell(y, x, lambda r: fmt(_metric_value(r, name, factor)))  # noqa: B023
                                                   for x in xs)]) + " |")  # (called at once, in this loop)
    for v in verdicts:
        out += ["", f"{v.name} ({axes[0]} down, {axes[1]} across):", "",
                "| " + " | ".join([axes[0], *(fmt(x) for x in xs)]) + " |", "|" + "---|" * (len(xs) + 1)]
        for y in ys:
            out.append("| " + " | ".join([fmt(y), *(cell(y, x, lambda r: "yes" if v.fn(r) else "no")  # noqa: B023
                                                   for x in xs)]) + " |")  # (called at once, in this loop)
    return out
