"""Paper case I at a 1 ms step with the Python units and with their C twins, in one run.

    python benchmarks/bench_native.py [--stop T]

Runs scenarios/case1.yaml (Python FMUs) and scenarios/case1_native.yaml (every unit as its
C twin, otherwise the same scenario) without recording, one after the other, and prints
for each: the real-time factor of the stepping loop, each unit's doStep time per step,
and the master's share (the stepping time not inside a doStep) per unit-step, split into
the time inside the units' own fmi2Get/SetReal and the master's own work. Then the
stand-off error of both runs (recorded once more, at the scenarios' 10 ms interval) to
show they are the same run.

Last line: ``native_speedup = X`` (real-time factor of the C twins over the Python units').
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script from anywhere

from master.endo_am.metrics import standoff_error  # noqa: E402
from master.engine import execution, observers, scenario  # noqa: E402
from master.engine.results import read_results  # noqa: E402
from tests.helpers import unit_fmus  # noqa: E402

CASES = {"python": ROOT / "scenarios" / "case1.yaml", "native": ROOT / "scenarios" / "case1_native.yaml"}


def timed(path: Path, stop, folder: Path):
    sc = scenario.load(path, scenario.LoadOptions(stop=stop, output=str(folder)))
    result = execution.run(sc, [])
    assert result.status == "ok", result.message
    return sc, result


def report(label: str, sc, result) -> float:
    loop, n, units = result.stepping_time, result.steps_taken, len(sc.units)
    dostep = {name: ns / 1e9 for name, ns in result.dostep_ns.items()}
    exchange = sum(ns / 1e9 for ns in result.io_ns.values())
    master = loop - sum(dostep.values())
    rtf = (result.time_reached - sc.start) / loop
    print(f"{label}: {n} steps of {sc.step * 1e3:g} ms, real-time factor {rtf:.3g}, stepping loop {loop:.2f} s")
    for name, seconds in sorted(dostep.items(), key=lambda kv: -kv[1]):
        print(f"    {name + ' doStep':<24} {seconds / n * 1e6:8.2f} us/step  {100 * seconds / loop:5.1f} %")
    print(f"    {'master (all but doStep)':<24} {master / (n * units) * 1e6:8.2f} us per unit-step  "
          f"{100 * master / loop:5.1f} %: inside the units' fmi2Get/SetReal {exchange / (n * units) * 1e6:.2f} us, "
          f"the master's own work {(master - exchange) / (n * units) * 1e6:.2f} us")
    return rtf


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=None, help="stop time [s] (default: the whole raster)")
    args = parser.parse_args()
    unit_fmus.build(log=lambda *_: None)
    rtf = {}
    with tempfile.TemporaryDirectory(prefix="bench_native_") as tmp:
        for label, path in CASES.items():
            sc, result = timed(path, args.stop, Path(tmp) / label)
            rtf[label] = report(label, sc, result)
        errors = {}
        for label, path in CASES.items():
            sc = scenario.load(path, scenario.LoadOptions(stop=args.stop, output=str(Path(tmp) / f"{label}_rec")))
            rec = observers.CsvRecorder(sc.output)
            execution.run(sc, [rec])
            errors[label] = standoff_error(read_results(rec.path))
    diff = float(np.max(np.abs(errors["native"] - errors["python"])))
    print(f"worst stand-off error: python {errors['python'].min() * 1e3:.4f} mm, native "
          f"{errors['native'].min() * 1e3:.4f} mm; largest difference {diff * 1e9:.3g} nm")
    print(f"native_speedup = {rtf['native'] / rtf['python']:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
