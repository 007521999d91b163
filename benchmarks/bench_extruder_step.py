"""Cost of one communication step of the extruder physics (units.extruder.Extruder.step).

    python benchmarks/bench_extruder_step.py [--steps N]

Steps the extruder in a closed flow loop (units.flow_controller.control_flow, Q_ref =
Q_nominal) from rest, so the state moves through the start-up transient and the steady
flow. Reports CPU time per step for the linear model (exact matrix exponential) at 0.1, 1
and 20 ms communication steps, and for the nonlinear model (Radau + Eq. (1) solve) at
1 ms. Min over 5 blocks (the reservoir is refilled between blocks). Last line: ``extruder_linear_step_cost = X us`` (1 ms step).
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

from units.extruder import EXTRUDER, Extruder
from units.flow_controller import control_flow


def cost(model: str, h: float, steps: int) -> float:
    """Min over 5 blocks of the CPU time per step [s]."""
    ext = Extruder(replace(EXTRUDER, resistance_model=model))
    best = float("inf")
    for _ in range(5):
        ext.set_state(ext.P_r, ext.P_1, 0.0)  # refill: long blocks would empty the reservoir
        t0 = time.process_time()
        for _ in range(steps):
            ext.step(control_flow(EXTRUDER.Q_nominal, ext.Q_out), h)
        best = min(best, (time.process_time() - t0) / steps)
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="steps per block (linear)")
    args = parser.parse_args(argv)
    for h in (1e-4, 2e-2):
        print(f"linear    h = {h * 1e3:5.1f} ms: {cost('linear', h, args.steps) * 1e6:8.2f} us/step")
    print(f"nonlinear h =   1.0 ms: {cost('nonlinear', 1e-3, max(1, args.steps // 100)) * 1e6:8.1f} us/step")
    print(f"extruder_linear_step_cost = {cost('linear', 1e-3, args.steps) * 1e6:.2f} us")


if __name__ == "__main__":
    main()
