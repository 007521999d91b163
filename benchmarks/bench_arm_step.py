"""Cost of one 1 ms communication step of the arm FMU (internal integration included).

    python benchmarks/bench_arm_step.py [--steps N]

Drives fmus/arm.fmu through fmpy's FMU2Slave along a moving joint command (a sinusoid
about a reachable pose of the raster region, with its exact rates and accelerations, and
a moving tau_dis8/9). One step = setReal of all 26 inputs + doStep(h = 1 ms) + getReal of
all 21 outputs. The bare doStep of the trivial coupling FMU, measured in the same run, is
the pythonfmu floor for comparison. Costs are CPU time per step (min over blocks; wall
time printed too, it includes waiting for a core on a busy machine). Last line:
``arm_step_cost = X us``.
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run as a script from anywhere

from tests.helpers import unit_fmus  # noqa: E402
from units.arm_kinematics import inverse_kinematics  # noqa: E402
from units.arm_parameters import ARM_GEOMETRY, JOINT_NAMES  # noqa: E402

H = 1e-3
SETTLE = 0.5  # [s] start transient excluded from the tracking-error figure


def _open(unit: str):
    path = unit_fmus.fmu_path(unit)
    md = read_model_description(str(path))
    unzipdir = extract(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=unit)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return slave, vr, unzipdir


def _start(slave, start_values=None, vr=None, strings=None):
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    if start_values:
        slave.setReal([vr[k] for k in start_values], list(start_values.values()))
    if strings:
        slave.setString([vr[k] for k in strings], list(strings.values()))
    slave.exitInitializationMode()


def _command(t: float, q0: np.ndarray):
    """Joint command q(t), q'(t), q''(t) (9,) of a 0.5 Hz sinusoid, 0.05 rad / 20 mm."""
    w = 2.0 * np.pi * 0.5
    amp = np.array([0.05, 0.05, 0.05, 0.05, 0.05, 0.02, 0.05, 0.05, 0.05])
    phase = np.arange(9.0)
    s = np.sin(w * t + phase)
    c = np.cos(w * t + phase)
    return q0 + amp * s, amp * w * c, -amp * w * w * s


def _pose() -> np.ndarray:
    """A working pose: tip 150 mm below the RCM, 60 mm off the axis, nozzle along -x0."""
    tip = ARM_GEOMETRY.rcm_position + np.array([-0.06, 0.0, -0.15])
    rotation = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    return inverse_kinematics(tip, rotation, check_limits=False)  # cost does not depend on limits


def _timed(blocks, step):
    """Per-step (wall, CPU) seconds of each block of steps.

    The machine is shared (2 cores, other jobs): wall time then includes waiting for a
    core, CPU time (time.process_time, this process only) does not, so it is the figure.
    """
    costs = []
    for block in blocks:
        wall, cpu = time.perf_counter(), time.process_time()
        for k in block:
            step(k)
        costs.append(((time.perf_counter() - wall) / len(block), (time.process_time() - cpu) / len(block)))
    return costs


def bench_arm(steps: int, repeats: int, integrator: str = "exact"):
    q0 = _pose()
    slave, vr, unzipdir = _open("arm")
    pos = [f"{n}_cmd" for n in JOINT_NAMES]
    vel = [f"{n}_dot_cmd" for n in JOINT_NAMES]
    acc = [f"{n}_ddot_cmd" for n in JOINT_NAMES[:6]]
    inputs = [vr[n] for n in pos + vel + acc + ["tau_dis8", "tau_dis9"]]
    outputs = [vr[n] for n in list(JOINT_NAMES) + ["x_tip", "y_tip", "z_tip"]
               + [f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]]
    q, qd, qdd = _command(0.0, q0)
    _start(slave, dict(zip(pos, q)), vr, {"integrator": integrator})
    values = []
    for k in range(steps):  # command series precomputed: only the FMU is timed
        q, qd, qdd = _command(k * H, q0)
        values.append(q.tolist() + qd.tolist() + qdd[:6].tolist() + [-1e-3 * (1.0 + math.sin(k * H)), -5e-4])
    out = []
    err = [0.0]

    def step(k):
        slave.setReal(inputs, values[k])
        slave.doStep(k * H, H)
        out[:] = slave.getReal(outputs)
        # after the step the arm is at t = (k + 1) h; compare with the command there once
        # the start transient (rest vs a moving command, time constant 1/omega) has gone
        if (k + 1) * H > SETTLE:
            err[0] = max(err[0], float(np.max(np.abs(np.array(out[:6]) - exact[k + 1]))))

    exact = [_command(k * H, q0)[0][:6] for k in range(steps + 1)]
    blocks = np.array_split(np.arange(steps), repeats)
    def timed_step(k):  # the same step without the tracking check
        slave.setReal(inputs, values[k])
        slave.doStep(k * H, H)
        slave.getReal(outputs)

    _timed(blocks[:1], step)  # first block: warm-up with the tracking check
    costs = _timed(blocks[1:], timed_step)
    # worst case: a 0.3 rad / 30 mm command jump held, the controller saturates and every
    # step falls back to RK4 on the full dynamics (first 100 steps: still saturated)
    jump = list(values[-1])
    jump[:6] = [v + (0.03 if i == 5 else 0.3) for i, v in enumerate(jump[:6])]
    jump[9:24] = [0.0] * 15
    t_end = steps * H

    def saturated_step(k):
        slave.setReal(inputs, jump)
        slave.doStep(t_end + k * H, H)
        slave.getReal(outputs)

    saturated = _timed([range(100)], saturated_step)
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
    return costs, err[0], saturated


def bench_peer(steps: int, repeats: int):
    slave, vr, unzipdir = _open("coupling")
    _start(slave)
    costs = _timed(np.array_split(np.arange(steps), repeats), lambda k: slave.doStep(k * H, H))
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
    return costs


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6000, help="communication steps of 1 ms (default 6000)")
    parser.add_argument("--blocks", type=int, default=6, help="timed blocks; the first is a warm-up (default 6)")
    args = parser.parse_args(argv)
    unit_fmus.build(["arm", "coupling"], log=lambda *_: None)
    peer = bench_peer(args.steps, args.blocks)
    costs, err, saturated = bench_arm(args.steps, args.blocks)
    rk4_costs, rk4_err, _ = bench_arm(args.steps // 2, max(2, args.blocks // 2), "rk4")
    def us(c):
        wall, cpu = np.array(c).T * 1e6
        return f"CPU min {cpu.min():.1f} us, median {np.median(cpu):.1f} us; wall min {wall.min():.1f} us"

    def cpu(c):
        return min(x[1] for x in c)

    print(f"steps: {args.steps} x h = {H * 1e3:g} ms in {args.blocks} blocks; os.getloadavg() = "
          f"{', '.join(f'{x:.1f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    print(f"coupling.fmu bare doStep (pythonfmu floor): {us(peer)}")
    print(f"arm.fmu setReal(26) + doStep + getReal(21): {us(costs)}  ({cpu(costs) / cpu(peer):.1f} x floor)")
    print(f"arm.fmu with integrator='rk4' (full dynamics every step): {us(rk4_costs)}; tracking {rk4_err:.2e}")
    print(f"arm.fmu saturated steps (command jump, RK4 fallback): {us(saturated)}")
    print(f"arm tracking max |q - q_cmd(t + h)| over theta1..d6, t in [{SETTLE:g} s, warm-up end] = {err:.2e} rad|m")
    print(f"arm_step_cost = {cpu(costs) * 1e6:.1f} us")


if __name__ == "__main__":
    main()
