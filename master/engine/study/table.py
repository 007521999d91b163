"""The study's tidy table: one row per run, written as runs finish.

``study.csv``: ``run`` (a stable id of the point), one column per grid key, ``step``,
``algorithm``, ``status`` (ok / diverged / failed), ``reason``, one column per metric
(SI), ``wall_time`` [s], ``time_reached`` [s], ``folder`` (the kept results, if any).
Each finished row is appended and flushed to disk at once, so an interrupted study keeps
every row it finished; at the end the table is rewritten in grid order (atomically) and,
if pyarrow is installed, also written as ``study.parquet``.
"""
from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Dict, List, Sequence

TABLE = "study.csv"
PARQUET = "study.parquet"
FIXED_BEFORE = ("run",)
FIXED_MIDDLE = ("step", "algorithm", "status", "reason")
FIXED_AFTER = ("wall_time", "time_reached", "folder")
TEXT = ("run", "algorithm", "status", "reason", "folder")


def columns(grid_keys: Sequence[str], metrics: Sequence[str]) -> List[str]:
    return [*FIXED_BEFORE, *grid_keys, *FIXED_MIDDLE, *metrics, *FIXED_AFTER]


def _cell(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    return "" if v is None else str(v)


def _value(text: str, column: str):
    if column in TEXT:
        return text
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text) if text.lstrip("-").isdigit() else float(text)
    except ValueError:
        return text if text else math.nan


class TableHeaderError(ValueError):
    pass


def read_table(path: Path) -> List[dict]:
    """The rows of a study.csv (numbers as numbers)."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return [{k: _value(v, k) for k, v in r.items()} for r in reader]


class StudyTable:
    """study.csv opened for appending (see the module doc). resume: keep the rows already
    there (the header must be the same: same grid keys and metrics)."""

    def __init__(self, folder: Path, header: Sequence[str], resume: bool):
        self.path = Path(folder) / TABLE
        self.header = list(header)
        self.rows: Dict[str, dict] = {}
        if resume and self.path.exists() and self.path.stat().st_size:
            with open(self.path, newline="") as f:
                found = next(csv.reader(f), [])
            if found != self.header:
                raise TableHeaderError(f"{self.path} has other columns than this study ({found} against "
                                       f"{self.header}): choose another output folder or run without --resume")
            for r in read_table(self.path):
                self.rows[r["run"]] = r
            self._file = open(self.path, "a", newline="")
        else:
            self._file = open(self.path, "w", newline="")
            csv.writer(self._file).writerow(self.header)
            self._sync()
        self._writer = csv.writer(self._file)

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: dict) -> None:
        self.rows[row["run"]] = row
        self._writer.writerow([_cell(row.get(c)) for c in self.header])
        self._sync()

    def release(self) -> None:
        """Close the file without rewriting it (an interrupted study: the rows stay)."""
        if not self._file.closed:
            self._file.close()

    def close(self, order: Sequence[str]) -> List[dict]:
        """Rewrite the table in the order of the run ids ``order`` (rows of other runs,
        from an earlier study into the same folder, last); returns the rows."""
        self._file.close()
        rank = {rid: i for i, rid in enumerate(order)}
        rows = sorted(self.rows.values(), key=lambda r: rank.get(r["run"], len(rank)))
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.header)
            for r in rows:
                w.writerow([_cell(r.get(c)) for c in self.header])
        os.replace(tmp, self.path)
        write_parquet(self.path.parent / PARQUET, self.header, rows)
        return rows


def write_parquet(path: Path, header: Sequence[str], rows: List[dict]) -> bool:
    """study.parquet beside the CSV when pyarrow is installed (False otherwise)."""
    try:  # pyarrow is optional
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    data = {c: [r.get(c) for r in rows] for c in header}
    for c in header:
        if c in TEXT:
            data[c] = [None if v is None else str(v) for v in data[c]]
    pq.write_table(pa.table(data), path)
    return True
