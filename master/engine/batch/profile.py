"""What a system adds to the generic batch of runs (studies, sweeps): one :class:`Profile`.

For a study: named metrics, verdicts, a divergence rule, a workspace map. The base knows
only column metrics, ``OP:unit.variable`` with OP one of ``max``, ``min``, ``absmax``,
``rms``, ``mean``, ``final`` (over the recorded rows), and calls a run diverged when a
recorded value is not finite.

For a sweep: algorithm presets (:class:`Variant`), compared outputs, display units,
accuracy targets, stability floors and an optional reference solution. The base knows
registered algorithm names and ``name:key=value;key=value``, compares results columns,
and compares errors with the finest step of each algorithm.

A system subclasses it (the Endo AM profile: :mod:`master.endo_am.profile`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from master.engine.algorithms import REGISTRY, canonical_names
from master.engine.request import parse_algorithm

Table = Dict[str, np.ndarray]


@dataclass(frozen=True)
class Metric:
    """A number computed from a run's results columns (SI). columns: what it needs recorded;
    unit: (display unit, factor from SI) for the Markdown summary and the plots."""

    name: str
    fn: Callable[[Table], float]
    columns: Tuple[str, ...]
    description: str = ""
    unit: Tuple[str, float] = ("", 1.0)


@dataclass(frozen=True)
class Variant:
    """One algorithm of a sweep: label in the table, registered name, options."""

    label: str
    name: str
    options: dict = field(default_factory=dict)


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


COLUMN_OPS: Mapping[str, Tuple[Callable[[np.ndarray], float], str]] = {
    "max": (lambda x: float(np.max(x)), "largest value"),
    "min": (lambda x: float(np.min(x)), "smallest value"),
    "absmax": (lambda x: float(np.max(np.abs(x))), "largest magnitude"),
    "rms": (_rms, "root mean square"),
    "mean": (lambda x: float(np.mean(x)), "mean"),
    "final": (lambda x: float(x[-1]), "value at the last recorded time"),
}


class _ColumnOp:
    """op applied to one column (a class, not a closure, so that tasks pickle it)."""

    def __init__(self, op: str, column: str):
        self.op, self.column = op, column

    def __call__(self, table: Table) -> float:
        return COLUMN_OPS[self.op][0](table[self.column])


@dataclass(frozen=True)
class Verdict:
    """A yes/no question about a row's metrics, shown in the Markdown summary."""

    name: str
    description: str
    fn: Callable[[dict], bool]
    needs: Tuple[str, ...] = ()   # the metrics it reads (shown only when the study computes them)


class Profile:
    # -- studies ---------------------------------------------------------------------
    #: named metrics of the system
    metrics: Mapping[str, Metric] = {}
    #: metrics when the study file names none
    default_metrics: Sequence[str] = ()
    #: verdicts added to the summary (name -> Verdict)
    verdicts: Sequence[Verdict] = ()
    #: the metric that ranks runs for ``maps: [worst]`` / ``[best]`` and its sense:
    #: (name, +1 if larger is worse, -1 if smaller is worse)
    headline: Optional[Tuple[str, int]] = None
    #: draw(table, png path, title) of one run over the system's workspace, or None
    workspace_map: Optional[Callable[[Table, object, str], None]] = None
    #: results columns a workspace map needs
    map_columns: Sequence[str] = ()
    # -- sweeps ----------------------------------------------------------------------
    #: compared outputs when the caller names none
    compare: Sequence[str] = ()
    #: compared output -> (display unit, factor from SI)
    units: Mapping[str, Tuple[str, float]] = {}
    #: output -> accuracy target [SI] drawn in the plots and summarised in sweep.md
    targets: Mapping[str, float] = {}
    #: output -> error [SI] beyond which a run counts as unstable
    unstable_floor: Mapping[str, float] = {}
    #: reference(scenario, output folder) -> info dict with 'results' (a results.csv on
    #: the comparison grid), run on a worker; None: compare with the finest step
    reference_job: Optional[Callable[[object, object], dict]] = None

    def metric(self, name: str) -> Optional[Metric]:
        if name in self.metrics:
            return self.metrics[name]
        op, colon, column = name.partition(":")
        if colon and op in COLUMN_OPS and column:
            return Metric(name, _ColumnOp(op, column), (column,), f"{COLUMN_OPS[op][1]} of {column}")
        return None

    def diverged(self, table: Table) -> Optional[str]:
        """Why a finished run counts as diverged (None: it did not). Generic: a recorded
        value is not finite."""
        for name, col in table.items():
            bad = ~np.isfinite(col)
            if bad.any():
                t = table["time"][np.argmax(bad)] if "time" in table else float("nan")
                return f"{name} is not finite from t = {t:g} s"
        return None

    def verdicts_for(self, metrics: Sequence[str]) -> Tuple[Verdict, ...]:
        """The verdicts a study computing ``metrics`` can answer."""
        return tuple(v for v in self.verdicts if all(m in metrics for m in v.needs))

    def display(self, name: str) -> Tuple[str, float]:
        """(display unit, factor from SI) of a compared output or a metric."""
        if name in self.units:
            return self.units[name]
        m = self.metric(name)
        return m.unit if m is not None else ("SI", 1.0)

    def presets(self, sc) -> Dict[str, Variant]:
        """Named algorithm variants for this scenario (none in the generic profile)."""
        return {}

    def variant(self, label: str, sc) -> Variant:
        """The Variant of a preset label, a registered name, or 'name:key=value;...'."""
        presets = self.presets(sc)
        if label in presets:
            return presets[label]
        try:
            name, options = parse_algorithm(label)
        except ValueError as exc:
            raise ValueError(f"--algorithms {exc}") from None
        if name not in REGISTRY:
            known = f"presets: {', '.join(presets)}; " if presets else ""
            raise ValueError(f"--algorithms: unknown algorithm or preset '{name}' ({known}"
                             f"registered: {', '.join(canonical_names())})")
        return Variant(label, name, options)

    def series(self, table: Table, name: str) -> Optional[np.ndarray]:
        """The compared output ``name`` from a results table (None if it is not there)."""
        return table.get(name)

    def reference_kind(self, info: dict) -> str:
        """How the reference of ``info`` (the reference job's answer) is described in sweep.md."""
        return "the reference solution"
