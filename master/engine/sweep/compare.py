"""Comparing the runs of a sweep: errors against a reference table, observed orders,
stability, and the finest-step comparison with a Richardson estimate when there is no
reference. The profile (:class:`master.engine.batch.Profile`) says how a compared
output is computed from a results table and when an error means "unstable"."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, Iterable, List, Tuple

import numpy as np

from master.engine.results import read_results


def by_algorithm(rows: Iterable[dict]) -> Dict[str, List[dict]]:
    """Rows grouped by algorithm label (first-seen order), each group sorted by step."""
    groups: Dict[str, List[dict]] = {}
    for r in rows:
        groups.setdefault(r["algorithm"], []).append(r)
    for group in groups.values():
        group.sort(key=lambda r: r["step"])
    return groups


def errors_against(run: Dict[str, np.ndarray], ref: Dict[str, np.ndarray], names, profile) -> Dict[str, Tuple[float, float]]:
    """name -> (max |e|, RMS e) on the common times (the run may have stopped early)."""
    out = {}
    t_run, t_ref = run["time"], ref["time"]
    n = min(len(t_run), len(t_ref))
    if n and np.max(np.abs(t_run[:n] - t_ref[:n])) > 1e-9 * max(1.0, abs(t_ref[n - 1])):
        raise ValueError("run and reference are not on the same time grid")
    for name in names:
        a, b = profile.series(run, name), profile.series(ref, name)
        if a is None or b is None:
            out[name] = (math.nan, math.nan)
            continue
        e = a[:n] - b[:n]
        if not np.all(np.isfinite(e)):
            out[name] = (math.inf, math.inf)
        else:
            out[name] = (float(np.max(np.abs(e))), float(np.sqrt(np.mean(e * e))))
    return out


def observed_orders(rows: List[dict], names) -> None:
    """Add order_<name> between neighbouring steps of the same algorithm (from max errors)."""
    for group in by_algorithm(rows).values():
        for prev, cur in zip(group[:-1], group[1:]):
            for name in names:
                e0, e1 = prev.get(f"max_{name}", math.nan), cur.get(f"max_{name}", math.nan)
                ok = all(np.isfinite([e0, e1])) and e0 > 0 and e1 > 0 and cur["status"] == prev["status"] == "ok"
                cur[f"order_{name}"] = math.log(e1 / e0) / math.log(cur["step"] / prev["step"]) if ok else math.nan


def classify(row: dict, ref: Dict[str, np.ndarray], names, profile) -> None:
    """ok -> unstable when an output is non-finite or its error exceeds its
    floor in the profile (or, without one, max |reference|: an error as large as the signal)."""
    if row["status"] != "ok":
        return
    for name in names:
        e = row.get(f"max_{name}", math.nan)
        series = profile.series(ref, name)
        if series is None or (isinstance(e, float) and math.isnan(e)):
            continue
        scale = profile.unstable_floor.get(name, float(np.max(np.abs(series))))
        if not np.isfinite(e) or e > scale:
            row["status"] = "unstable"
            row["reason"] = f"{name}: error {e:.3g} exceeds {scale:.3g}"
            return


def against_finest(rows, names, profile):
    """Errors of each algorithm's runs against its finest ok run."""
    for group in by_algorithm(rows).values():
        ok = [r for r in group if r["status"] == "ok"]
        if not ok:
            continue
        finest = read_results(Path(ok[0]["folder"], "results.csv"))
        for r in group:
            if r["status"] != "ok" or r is ok[0]:
                continue
            for name, (emax, erms) in errors_against(read_results(Path(r["folder"], "results.csv")),
                                                     finest, names, profile).items():
                r[f"max_{name}"], r[f"rms_{name}"] = emax, erms
            classify(r, finest, names, profile)


def richardson(rows, names):
    """Estimated error of the finest run: e(h2) / ((h2/h1)^p - 1) from the next step's
    difference and the observed order p (written in the reason column of that row)."""
    for group in by_algorithm(rows).values():
        if len(group) < 3 or group[0]["status"] != "ok":
            continue
        notes = []
        for name in names:
            e2, p = group[1].get(f"max_{name}", math.nan), group[2].get(f"order_{name}", math.nan)
            if np.isfinite(e2) and np.isfinite(p) and p > 0:
                ratio = group[1]["step"] / group[0]["step"]
                notes.append(f"{name} ~ {e2 / (ratio ** p - 1):.3g} (Richardson, p = {p:.2f})")
        if notes:
            group[0]["reason"] = "finest (reference); estimated error: " + "; ".join(notes)
