"""Paper case I and the compensated case II at a 1 ms step with the Python units and with
their C twins, in one run.

    python benchmarks/bench_native.py [--stop T]

For each case runs its Python scenario (scenarios/case1.yaml, case2_compensated.yaml: the
baseline) and its native one (case1_native.yaml, case2_compensated_native.yaml: every unit
as its C twin, the sensor and the compensator included, otherwise the same scenario)
without recording, one after the other, the native one twice: on the master's Python loop
and on its compiled core (``loop: python`` / ``compiled``; the Python scenario on the
default loop). For each run it prints the real-time factor of the stepping loop, each
unit's doStep time per step, and the master's share (the stepping time not inside a
doStep) per unit-step and of the stepping loop, split into the time inside the units' own
fmi2Get/SetReal and the master's own work. Then the stand-off error of the Python and the
native run (recorded once more, at the scenarios' 10 ms interval) to show they are the
same run.

Last lines: ``native_speedup = X x`` (case I) and ``native_speedup_compensated = X x``
(real-time factor of the C twins on the compiled core over the Python units' in the
compensated case II), ``core_speedup_case1_native = X x`` (the compiled core's real-time
factor over the Python loop's, case I native) and, the headline,
``core_master_share_case1_native = X %`` (the master's share of case I native's stepping
loop on the compiled core; aim: below 25 %).
"""
from __future__ import annotations

import argparse
import dataclasses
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

#: headline name -> {"python": baseline scenario, "native": the same with every unit a C twin}
CASES = {
    "native_speedup": {"python": ROOT / "scenarios" / "case1.yaml",
                       "native": ROOT / "scenarios" / "case1_native.yaml"},
    "native_speedup_compensated": {"python": ROOT / "scenarios" / "case2_compensated.yaml",
                                   "native": ROOT / "scenarios" / "case2_compensated_native.yaml"},
}


def timed(path: Path, stop, folder: Path, loop: str = "compiled"):
    sc = scenario.load(path, scenario.LoadOptions(stop=stop, output=str(folder)))
    sc = dataclasses.replace(sc, loop=loop)
    result = execution.run(sc, [])
    assert result.status == "ok", result.message
    return sc, result


def report(label: str, sc, result):
    """Prints the run's numbers; (real-time factor, the master's share of the stepping loop)."""
    loop, n, units = result.stepping_time, result.steps_taken, len(sc.units)
    dostep = {name: ns / 1e9 for name, ns in result.dostep_ns.items()}
    exchange = sum(ns / 1e9 for ns in result.io_ns.values())
    master = loop - sum(dostep.values())
    rtf = (result.time_reached - sc.start) / loop
    print(f"{label}: {n} steps of {sc.step * 1e3:g} ms, real-time factor {rtf:.3g}, stepping loop {loop:.2f} s "
          f"({result.loop} loop)")
    for name, seconds in sorted(dostep.items(), key=lambda kv: -kv[1]):
        print(f"    {name + ' doStep':<24} {seconds / n * 1e6:8.2f} us/step  {100 * seconds / loop:5.1f} %")
    print(f"    {'master (all but doStep)':<24} {master / (n * units) * 1e6:8.2f} us per unit-step  "
          f"{100 * master / loop:5.1f} %: inside the units' fmi2Get/SetReal {exchange / (n * units) * 1e6:.2f} us, "
          f"the master's own work {(master - exchange) / (n * units) * 1e6:.2f} us")
    return rtf, master / loop


def compare(name: str, pair, stop, tmp: Path):
    """Time both scenarios of a pair (the native one on both loops), then record both and
    compare their stand-off error; (the native run's real-time factor on the compiled core
    over the Python run's, {run: (real-time factor, master's share)})."""
    numbers = {}
    for label, path, loop in (("python", pair["python"], "compiled"), ("native", pair["native"], "python"),
                              ("native", pair["native"], "compiled")):
        sc, result = timed(path, stop, tmp / f"{name}_{label}_{loop}", loop)
        numbers[(label, loop)] = report(f"{sc.name} ({label}, {result.loop} loop)", sc, result)
    rtf = {label: numbers[(label, "compiled")][0] for label in ("python", "native")}
    errors = {}
    for label, path in pair.items():
        sc = scenario.load(path, scenario.LoadOptions(stop=stop, output=str(tmp / f"{name}_{label}_rec")))
        rec = observers.CsvRecorder(sc.output)
        execution.run(sc, [rec])
        errors[label] = standoff_error(read_results(rec.path))
    diff = float(np.max(np.abs(errors["native"] - errors["python"])))
    print(f"worst stand-off error: python {errors['python'].min() * 1e3:.4f} mm, native "
          f"{errors['native'].min() * 1e3:.4f} mm; largest difference {diff * 1e9:.3g} nm")
    return rtf["native"] / rtf["python"], numbers


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=None, help="stop time [s] (default: the whole raster)")
    args = parser.parse_args()
    unit_fmus.build(log=lambda *_: None)
    with tempfile.TemporaryDirectory(prefix="bench_native_") as tmp:
        runs = {name: compare(name, pair, args.stop, Path(tmp)) for name, pair in CASES.items()}
    (py_rtf, py_share), (core_rtf, core_share) = (runs["native_speedup"][1][("native", loop)]
                                                  for loop in ("python", "compiled"))
    print(f"case I native: real-time factor {py_rtf:.3g} on the Python loop, {core_rtf:.3g} on the compiled core; "
          f"the master's share of the stepping loop {100 * py_share:.1f} % and {100 * core_share:.1f} %")
    for name, (speedup, _) in runs.items():
        print(f"{name} = {speedup:.3g} x")
    print(f"core_speedup_case1_native = {core_rtf / py_rtf:.3g} x")
    print(f"core_master_share_case1_native = {100 * core_share:.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
