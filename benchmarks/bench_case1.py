"""Case 1 of the paper at a 1 ms communication step: real-time factor and where the time goes.

    python benchmarks/bench_case1.py [--stop T] [--step H] [--record]

Runs scenarios/case1.yaml (built FMUs in fmus/, rebuilt if stale) through the master,
by default without recording (``--record`` keeps the scenario's recording), and
reports, for the stepping loop alone:

* the real-time factor = simulated time / wall time;
* the wall time inside each unit's fmi2DoStep (measured by the master around every call);
* the master's share = stepping wall time - sum of doStep times, split into the time
  inside the units' fmi2Get/SetReal calls of the exchange (for pythonfmu units that is
  Python code in the FMU: pythonfmu's get_real/set_real) and the master's own work
  (ctypes calls, numpy gathers, timers, loop).

Last line: ``case1_realtime_factor = X``.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stop", type=float, default=None, help="stop time [s] (default: the whole raster)")
    p.add_argument("--step", type=float, default=1e-3, help="communication step [s] (default 1 ms)")
    p.add_argument("--record", action="store_true", help="keep the scenario's recording (CSV I/O)")
    args = p.parse_args(argv)

    from tests.helpers import unit_fmus
    unit_fmus.build(log=lambda *_: None)
    from master.engine import execution, observers, scenario

    with tempfile.TemporaryDirectory(prefix="bench_case1_") as tmp:
        sc = scenario.load(ROOT / "scenarios" / "case1.yaml", scenario.LoadOptions(step=args.step, stop=args.stop, output=tmp))
        obs = [observers.CsvRecorder(sc.output)] if args.record else []
        result = execution.run(sc, obs)
    if result.status != "ok":
        print(f"run failed: {result.message}")
        return 3
    simulated = result.time_reached - sc.start
    loop = result.stepping_time
    dostep = {name: ns / 1e9 for name, ns in result.dostep_ns.items()}
    exchange = {name: ns / 1e9 for name, ns in result.io_ns.items()}
    units_total = sum(dostep.values())
    exchange_total = sum(exchange.values())
    master = loop - units_total
    own = master - exchange_total
    n = result.steps_taken
    print(f"case 1: {n} steps of {sc.step * 1e3:g} ms, {simulated:g} s simulated, algorithm {sc.algorithm.name}"
          f", recording {'on' if args.record else 'off'}")
    print(f"  initialisation (load, instantiate, init): {result.init_time:8.2f} s")
    print(f"  stepping loop wall time:                  {loop:8.2f} s")
    for name, seconds in sorted(dostep.items(), key=lambda kv: -kv[1]):
        print(f"    {name + ' doStep':<22} {seconds:8.2f} s  {100 * seconds / loop:5.1f} %  "
              f"{seconds / n * 1e6:7.1f} us/step")
    print(f"    {'units doStep total':<22} {units_total:8.2f} s  {100 * units_total / loop:5.1f} %")
    print(f"    {'master (all but doStep)':<22} {master:8.2f} s  {100 * master / loop:5.1f} %  "
          f"{master / (n * len(sc.units)) * 1e6:7.2f} us per unit-step (aim: share < 33 %)")
    print("      of which inside the units' fmi2Get/SetReal (pythonfmu Python code):")
    for name, seconds in sorted(exchange.items(), key=lambda kv: -kv[1]):
        print(f"        {name:<20} {seconds:8.2f} s  {100 * seconds / loop:5.1f} %")
    print(f"      and the master's own work  {own:8.2f} s  {100 * own / loop:5.1f} %  "
          f"{own / (n * len(sc.units)) * 1e6:7.2f} us per unit-step")
    print(f"case1_realtime_factor = {simulated / loop:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
