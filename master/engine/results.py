"""The results files of a run, and their only reader and writer.

* ``results.csv``: ``time`` then one ``unit.variable`` column per recorded variable, one row
  per recorded communication point, every number written with ``repr`` (round-trips
  exactly), in the FMU's own unit of the variable;
* ``results_units.csv``: column, unit, causality, description of every column;
* ``report.json``: what the run did (written by :class:`master.engine.observers.JsonReport`;
  schema in docs/master.md).
"""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Dict, Iterable, Sequence, Tuple

import numpy as np

RESULTS = "results.csv"
UNITS = "results_units.csv"
REPORT = "report.json"
UNITS_HEADER = ("column", "unit", "causality", "description")


def variable_unit(var) -> str:
    """The unit written for a variable: its declared unit, "1" for a unitless Real."""
    return var.unit or ("1" if var.type == "Real" else "")


def write_units(folder: Path, rows: Iterable[Tuple[str, str, str, str]],
                time_description: str = "communication point t0 + k h") -> Path:
    """results_units.csv: the time column, then (column, unit, causality, description) rows."""
    path = Path(folder) / UNITS
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(UNITS_HEADER)
        w.writerow(["time", "s", "independent", time_description])
        for row in rows:
            w.writerow(row)
    return path


class ResultsFile:
    """results.csv written as it grows: the header at once, then blocks of rows."""

    def __init__(self, folder: Path, columns: Sequence[str], buffering: int = 1 << 16):
        self.path = Path(folder) / RESULTS
        self._file = open(self.path, "w", buffering=buffering)
        self._file.write(",".join(["time", *columns]) + "\n")
        self._file.flush()

    def append(self, block: np.ndarray) -> None:
        """Rows of block (time first) appended and flushed."""
        if len(block):
            self._file.write("\n".join(",".join(map(repr, r)) for r in block.tolist()) + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def write_results(folder: Path, columns: Sequence[str], table: np.ndarray) -> Path:
    """A whole results.csv at once (time in the first column of table)."""
    Path(folder).mkdir(parents=True, exist_ok=True)
    out = ResultsFile(folder, columns)
    out.append(table)
    out.close()
    return out.path


def read_results(path: Path) -> Dict[str, np.ndarray]:
    """results.csv -> column name -> array."""
    with open(path) as f:
        header = next(csv.reader(f))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}
