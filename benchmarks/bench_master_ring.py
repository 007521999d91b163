"""Cost of the master per unit per communication step, on a ring of pythonfmu units and
on a ring of C FMUs.

    python benchmarks/bench_master_ring.py [--units N] [--steps S] [--c-steps S] [--repeat R]

Ring of pythonfmu units (tests/helpers/fmus/ring_fmu.py): three inputs and three outputs
each; ring of C FMUs (benchmarks/c/hold.c, built with the FMU kit's C slave): two Reals in,
two out, y = u after each step (the Reference FMU Feedthrough's values, declared without
direct feedthrough so that every master makes the same calls). Unit i's outputs feed unit
i+1's inputs (the last feeds the first). The same FMU file runs, in this one invocation,
under

  (a) our master (``master.execution.run``, no recording) on its Python loop and on its
      compiled core (``loop: python`` / ``compiled``), Jacobi (and Gauss-Seidel for the
      pythonfmu ring),
  (b) a bare fmpy loop: FMU2Slave with one batched setReal / doStep / getReal per unit
      per step (fmpy's list-based calls), Jacobi,
  (c) libcosim's fixed-step algorithm through libcosimpy (``CosimExecution.from_step_size``,
      ``connect_real_variables``, ``step(S)``),
  (d) for the C ring, a plain C loop (benchmarks/c/plain_loop.c, compiled here) that
      dlopens the same binary and makes the same FMI calls: what the calls themselves cost.

Cost = wall time of the stepping loop / (N * S); the best of R repeats. The unit's own
work is the same in all, so the differences are the masters' overheads.
Last line: ``compiled_core_over_plain_c = X x`` (C ring, Jacobi: the compiled core's cost
per unit-step over the plain C loop's; aim: within 3x).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script from anywhere: the project and its tests package

H = 1e-3
#: libcosim objects are kept until the process exits: with them destroyed right after use
#: (libcosimpy 0.0.6, the same pythonfmu binary also loaded by fmpy) the process died at
#: exit with "corrupted double-linked list" in our runs
_KEEP: list = []


HERE = Path(__file__).resolve().parent


def build(dest: Path) -> Path:
    from tests.helpers import build_python_fmu
    return build_python_fmu("ring_fmu", dest)


def build_c(dest: Path) -> Path:
    from fmukit.c_slave import build_c_fmu
    return build_c_fmu("hold", [HERE / "c" / "hold.c"], HERE / "c" / "hold.xml", dest / "hold.fmu")


def ring_scenario(folder: Path, fmu: Path, n: int, steps: int, algorithm: str, loop: str) -> Path:
    data = {
        "name": f"ring{n}",
        "units": {f"n{i}": {"fmu": str(fmu)} for i in range(n)},
        "connections": [f"n{i}.y* -> n{(i + 1) % n}.u*" for i in range(n)],
        "algorithm": algorithm, "loop": loop,
        "stop": steps * H, "step": H,
        "recording": {"variables": [], "interval": steps},
        "output": str(folder / "out"),
    }
    path = folder / f"ring_{fmu.stem}_{algorithm}_{loop}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def run_master(folder, fmu, n, steps, algorithm, loop="compiled") -> float:
    from master.engine import execution, scenario
    sc = scenario.load(ring_scenario(folder, fmu, n, steps, algorithm, loop))
    result = execution.run(sc, [])
    assert result.status == "ok", result.message
    assert result.loop == loop, result.loop_reason
    return result.stepping_time


def run_plain_c(folder: Path, fmu: Path, n: int, steps: int) -> float:
    """benchmarks/c/plain_loop.c over the FMU's binary (seconds of its stepping loop)."""
    from fmpy import extract, platform, read_model_description
    exe = folder / "plain_loop"
    if not exe.exists():
        import fmpy
        headers = Path(fmpy.__file__).resolve().parent / "c-code"
        cc = os.environ.get("CC") or "gcc"
        subprocess.run([cc, "-O2", "-std=c99", f"-I{headers}", str(HERE / "c" / "plain_loop.c"), "-o", str(exe),
                        "-ldl"], check=True)
    md = read_model_description(str(fmu))
    unzip = Path(extract(str(fmu)))
    binary = unzip / "binaries" / platform / (md.coSimulation.modelIdentifier + ".so")
    out = subprocess.run([str(exe), str(binary), md.guid, (unzip / "resources").as_uri(), str(n), str(steps),
                          repr(H)], check=True, capture_output=True, text=True).stdout
    shutil.rmtree(unzip, ignore_errors=True)
    return float(out)


def run_fmpy(fmu: Path, n: int, steps: int, width: int = 3) -> float:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(fmu))
    ins = [vr[f"u{a}"] for a in range(1, width + 1)]
    outs = [vr[f"y{a}"] for a in range(1, width + 1)]
    fmus = []
    for i in range(n):
        f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"n{i}")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        fmus.append(f)
    values = [f.getReal(outs) for f in fmus]
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * H
        for i, f in enumerate(fmus):
            f.setReal(ins, values[i - 1])
            f.doStep(t, H)
        values = [f.getReal(outs) for f in fmus]
    elapsed = time.perf_counter() - t0
    for f in fmus:
        f.terminate()
        f.fmi2FreeInstance(f.component)
    shutil.rmtree(unzip, ignore_errors=True)
    return elapsed


def run_libcosim(fmu: Path, n: int, steps: int, width: int = 3) -> float:
    from libcosimpy import CosimConstants
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.WARNING)  # its debug log would be timed too
    execution = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
    slaves, index = [], []
    for i in range(n):
        slave = CosimLocalSlave(fmu_path=str(fmu), instance_name=f"n{i}")
        slaves.append(slave)  # keep alive
        index.append(execution.add_local_slave(local_slave=slave))
    ref = {v.name.decode(): v.reference for v in execution.slave_variables(index[0])}
    for i in range(n):
        for a in range(1, width + 1):
            rc = execution.connect_real_variables(index[i], ref[f"y{a}"], index[(i + 1) % n], ref[f"u{a}"])
            assert rc == CosimConstants.success, f"libcosim refused a connection (code {rc})"
    execution.step(1)  # initialisation happens in the first step
    t0 = time.perf_counter()
    assert execution.step(steps), "libcosim step failed"
    elapsed = time.perf_counter() - t0
    execution.stop()
    _KEEP.append((execution, slaves))  # see _KEEP
    return elapsed


def best_of(repeat: int, runs: dict, unit_steps: int) -> dict:
    """name -> the least microseconds per unit-step of ``repeat`` rounds of every run in
    ``runs`` (name -> a call returning its seconds), the runs interleaved in each round."""
    results: dict = {}
    for _ in range(repeat):
        for name, run in runs.items():
            results[name] = min(results.get(name, float("inf")), run() / unit_steps * 1e6)
    return results


def python_ring(folder: Path, n: int, steps: int, repeat: int, libcosim: bool) -> dict:
    fmu = build(folder)
    runs = {
        "master jacobi, python loop": lambda: run_master(folder, fmu, n, steps, "jacobi", "python"),
        "master jacobi, compiled": lambda: run_master(folder, fmu, n, steps, "jacobi"),
        "master gauss-seidel, compiled": lambda: run_master(folder, fmu, n, steps, "gauss-seidel"),
        "bare fmpy loop": lambda: run_fmpy(fmu, n, steps),
    }
    if libcosim:
        runs["libcosim fixed-step"] = lambda: run_libcosim(fmu, n, steps)
    return best_of(repeat, runs, n * steps)


def c_ring(folder: Path, n: int, steps: int, repeat: int, libcosim: bool) -> dict:
    fmu = build_c(folder)
    runs = {
        "master jacobi, python loop": lambda: run_master(folder, fmu, n, steps, "jacobi", "python"),
        "master jacobi, compiled": lambda: run_master(folder, fmu, n, steps, "jacobi"),
        "bare fmpy loop": lambda: run_fmpy(fmu, n, steps, width=2),
        "plain C loop": lambda: run_plain_c(folder, fmu, n, steps),
    }
    if libcosim:
        runs["libcosim fixed-step"] = lambda: run_libcosim(fmu, n, steps, width=2)
    return best_of(repeat, runs, n * steps)


def show(title: str, results: dict) -> None:
    print(title)
    for name, us in results.items():
        print(f"  {name:<30} {us:8.3f} us per unit-step")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--units", type=int, default=10)
    p.add_argument("--steps", type=int, default=2000, help="steps of the pythonfmu ring")
    p.add_argument("--c-steps", type=int, default=100000,
                   help="steps of the C ring (a step of its loops takes microseconds: enough that a run outlasts "
                        "the machine's noise)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--no-libcosim", action="store_true")
    args = p.parse_args(argv)
    n = args.units
    with tempfile.TemporaryDirectory(prefix="bench_ring_") as tmp:
        py = python_ring(Path(tmp), n, args.steps, args.repeat, not args.no_libcosim)
        c = c_ring(Path(tmp), n, args.c_steps, args.repeat, not args.no_libcosim)
    show(f"ring of {n} pythonfmu units (3 in, 3 out), {args.steps} steps, best of {args.repeat}", py)
    show(f"ring of {n} C FMUs (2 in, 2 out), {args.c_steps} steps, best of {args.repeat}", c)
    print(f"  pythonfmu ring: master jacobi compiled / bare fmpy loop = "
          f"{py['master jacobi, compiled'] / py['bare fmpy loop']:.3f}")
    print(f"  C ring: python loop / plain C loop = {c['master jacobi, python loop'] / c['plain C loop']:.1f}; "
          f"bare fmpy loop / plain C loop = {c['bare fmpy loop'] / c['plain C loop']:.1f}"
          + (f"; libcosim / plain C loop = {c['libcosim fixed-step'] / c['plain C loop']:.1f}"
             if "libcosim fixed-step" in c else ""))
    print(f"master_cost_per_unit_step = {py['master jacobi, compiled']:.2f} us (pythonfmu ring, compiled core)")
    print(f"compiled_core_cost_per_unit_step = {c['master jacobi, compiled']:.3f} us (C ring)")
    print(f"compiled_core_over_plain_c = {c['master jacobi, compiled'] / c['plain C loop']:.2f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
