"""Figure helpers: matplotlib without a display, PNG writing, and drawing named figures.

A figure is a function ``figure(columns, folder, title) -> Path | None`` that draws from
the columns of a results table (:func:`master.engine.results.read_results`) and returns
the PNG it wrote, or None when the columns it needs were not recorded. Which figures
exist is the caller's business (a study registers its own); the engine only draws them.
matplotlib is imported on first use, so a run without plots never loads it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence

import numpy as np

from master.engine.results import read_results

Figure = Callable[[Dict[str, np.ndarray], Path, str], Optional[Path]]


def headless_pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    # imported here, not at the top: matplotlib costs about a second and most runs draw nothing
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path: Path, dpi: int = 120) -> Path:
    """Lay out, write the PNG, release the figure; returns path."""
    plt = headless_pyplot()
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def draw(results_csv: Path, names: Sequence[str], figures: Mapping[str, Figure], out: Path,
         title: str = "") -> List[Path]:
    """Draw the named figures ('auto': every one in ``figures``) whose columns exist;
    returns the PNGs written. An unknown name raises KeyError naming it."""
    if not names:
        return []
    unknown = [n for n in names if n != "auto" and n not in figures]
    if unknown:
        raise KeyError(f"unknown figure(s) {unknown}; known: {', '.join(figures) or 'none'}")
    columns = read_results(results_csv)
    if len(columns.get("time", ())) < 2:
        return []
    wanted = list(figures) if "auto" in names else list(names)
    made = []
    for name in wanted:
        path = figures[name](columns, Path(out), title)
        if path is not None:
            made.append(path)
    return made
