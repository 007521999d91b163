"""The two monolithic references of paper case I: from the C twins' model exchange in one
integrator against the hand-written scipy model.

    python benchmarks/bench_monolithic.py [--stop 112] [--solver cvode|rk45]

``scenarios/case1_monolithic.yaml`` (every C twin through its model-exchange interface,
CVODE at rtol 1e-10 over the 24 states, connections resolved at every evaluation,
results taken every 10 ms) and
``master reference scenarios/case1_native.yaml`` (master.endo_am.reference: the units'
Python physics, scipy's LSODA at rtol 1e-10, the wrist's root solved exactly), both over
the first STOP seconds (default: the whole raster) on the scenario's 10 ms grid. Printed:
the wall time of each, the integrator's counts, the largest stand-off difference [mm]
and the largest difference of every column relative to its scale. Last line:
``monolithic_over_reference_wall_time`` = the model-exchange run's wall time over the
hand-written reference's.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script from anywhere

from master.endo_am.metrics import standoff_error  # noqa: E402
from master.endo_am.reference import reference  # noqa: E402
from master.engine import execution, loading, observers  # noqa: E402
from master.engine.request import RunRequest  # noqa: E402
from master.engine.results import read_results  # noqa: E402

SCENARIOS = ROOT / "scenarios"


def monolithic(folder: Path, stop: float, solver: str):
    sc = loading.load(RunRequest(SCENARIOS / "case1_monolithic.yaml", stop=stop, output=folder))
    if solver != "cvode":
        from dataclasses import replace
        sc = replace(sc, units=tuple(replace(u, solver=solver) for u in sc.units))
    recorder = observers.CsvRecorder(sc.output)
    wall = time.perf_counter()
    result = execution.run(sc, [recorder])
    wall = time.perf_counter() - wall
    if result.status != "ok":
        raise SystemExit(f"monolithic run failed: {result.failure}")
    return read_results(recorder.path), wall, result.algorithm_stats


def hand_written(folder: Path, stop: float):
    sc = loading.load(RunRequest(SCENARIOS / "case1_native.yaml", stop=stop, output=folder))
    wall = time.perf_counter()
    info = reference(sc, folder, log=lambda *_: None)
    return read_results(Path(info["results"])), time.perf_counter() - wall


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=112.0)
    parser.add_argument("--solver", default="cvode", choices=("cvode", "rk45"))
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_monolithic_") as tmp:
        mono, wall_mono, stats = monolithic(Path(tmp) / "mono", args.stop, args.solver)
        ref, wall_ref = hand_written(Path(tmp) / "ref", args.stop)
    standoff = np.max(np.abs(standoff_error(mono) - standoff_error(ref))) * 1e3
    columns = [c for c in ref if c != "time"]
    # relative to each column's scale (a column that is 0 but for rounding, such as a pose entry
    # of the dome's apex, on a scale of 1e-9)
    relative = {c: np.max(np.abs(mono[c] - ref[c])) / max(np.max(np.abs(ref[c])), 1e-9) for c in columns}
    worst = max(relative, key=relative.get)
    rel = relative[worst]
    print(f"case I, 0 -> {args.stop:g} s, {len(ref['time'])} rows")
    print(f"model exchange, one integrator ({args.solver}): wall {wall_mono:.1f} s, {stats}")
    print(f"hand-written reference (scipy LSODA): wall {wall_ref:.1f} s")
    print(f"stand-off difference: {standoff:.3g} mm; largest column difference: {worst} {rel:.2g} of its scale")
    print(f"monolithic_over_reference_wall_time = {wall_mono / wall_ref:.2f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
