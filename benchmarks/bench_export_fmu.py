"""Paper case I with every unit as its C twin (scenarios/case1_native.yaml) as one FMU: the
FMU of ``master export-fmu`` (the compiled core as its master) beside fmu-manipulation-
toolbox's FMU container built from the same scenario's ``master export-ssp`` archive
(its C master), both simulated by fmpy's ``simulate_fmu`` over the same stop time with the
same output interval (10 ms) and the same recorded output, in one run.

    python benchmarks/bench_export_fmu.py [--stop T] [--repeat N]

Prints for each FMU the wall time of ``simulate_fmu`` on the unpacked FMU (best of N,
the two taking turns; instantiation and initialisation included, unpacking not) and its
real-time factor, the largest difference of the two in
x_tip (the peer steps Jacobi without propagation, the scenario Gauss-Seidel: they are
not the same scheme), and last the headline
``export_fmu_speedup = X x`` (real-time factor of ours over the peer's).

Needs ``fmu_manipulation_toolbox`` (the ``test`` extra).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script from anywhere

import fmpy  # noqa: E402

from master.engine import loading  # noqa: E402
from master.engine.export import export_fmu  # noqa: E402
from master.engine.request import RunRequest  # noqa: E402
from master.engine.ssp import export_ssp  # noqa: E402

SCENARIO = ROOT / "scenarios" / "case1_native.yaml"
INTERVAL = 0.01
OURS, PEER = "master export-fmu (compiled core)", "fmu-manipulation-toolbox container"


def peer_container(ssp: Path, step: float) -> Path:
    """fmu-manipulation-toolbox's container of an SSP archive (its FMUs' unconnected
    outputs exposed, the scenario's step inside)."""
    from fmu_manipulation_toolbox.assembly import Assembly

    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.ERROR)
    with contextlib.redirect_stdout(io.StringIO()):
        assembly = Assembly(ssp.name, fmu_directory=ssp.parent, default_step_size=step)
        assembly.root.auto_output = True
        assembly.make_fmu()
    return ssp.with_suffix(".fmu")


def timed(fmus, stop: float, repeat: int):
    """label -> (best wall time, result) of fmpy's simulate_fmu on each unpacked FMU
    (fmus: label -> (folder, recorded output)), the FMUs taking turns so that a change of
    the machine's load falls on both."""
    best = {label: (float("inf"), None) for label in fmus}
    for _ in range(repeat):
        for label, (folder, output) in fmus.items():
            t = time.perf_counter()
            result = fmpy.simulate_fmu(str(folder), stop_time=stop, output_interval=INTERVAL, output=[output])
            seconds = time.perf_counter() - t
            if seconds < best[label][0]:
                best[label] = (seconds, result)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stop", type=float, default=112.0, help="stop time [s] (default: the whole raster)")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each FMU; the best is reported")
    args = parser.parse_args()
    sc = loading.load(RunRequest(source=SCENARIO))
    with tempfile.TemporaryDirectory(prefix="bench_export_fmu_") as tmp:
        tmp = Path(tmp)
        ours = export_fmu(sc, tmp / "case1_native_system.fmu").path
        peer = peer_container(export_ssp(sc, tmp / "peer" / "case1_native.ssp"), sc.step)
        print(f"case I native, {args.stop:g} s, inner step {sc.step * 1e3:g} ms, fmpy output interval "
              f"{INTERVAL * 1e3:g} ms, best of {args.repeat}; cores: {os.cpu_count()}")
        fmus = {OURS: (fmpy.extract(str(ours), str(tmp / "ours")), "arm.x_tip"),
                PEER: (fmpy.extract(str(peer), str(tmp / "peer_fmu")), "x_tip")}
        best = timed(fmus, args.stop, args.repeat)
        for label, (seconds, _) in best.items():
            print(f"  {label:<36} {seconds:8.3f} s  real-time factor {args.stop / seconds:8.1f}")
        (ours_s, ours_r), (peer_s, peer_r) = best[OURS], best[PEER]
        diff = np.max(np.abs(ours_r["arm.x_tip"] - peer_r["x_tip"]))
        print(f"  x_tip: largest difference {diff:.3g} m (Gauss-Seidel against the peer's Jacobi)")
    print(f"export_fmu_speedup = {peer_s / ours_s:.2f} x")


if __name__ == "__main__":
    main()
