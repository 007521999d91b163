"""Cost of the master per unit per communication step, on a ring of pythonfmu units.

    python benchmarks/bench_master_ring.py [--units N] [--steps S] [--repeat R]

Each unit (tests/helpers/fmus/ring_fmu.py) has three inputs and three outputs; unit i's
outputs y1..y3 feed unit i+1's inputs u1..u3 (the last feeds the first). The same FMU
file runs, in this one invocation, under

  (a) our master (``master.execution.run``, Jacobi and Gauss-Seidel, no recording),
  (b) a bare fmpy loop: FMU2Slave with one batched setReal / doStep / getReal per unit
      per step (fmpy's list-based calls), Jacobi,
  (c) libcosim's fixed-step algorithm through libcosimpy (``CosimExecution.from_step_size``,
      ``connect_real_variables``, ``step(S)``).

Cost = wall time of the stepping loop / (N * S); the best of R repeats. The unit's own
work is the same in all three, so the differences are the masters' overheads.
Last line: ``master_cost_per_unit_step = X us`` (Jacobi).
"""
from __future__ import annotations

import argparse
import shutil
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


def build(dest: Path) -> Path:
    from tests.helpers import build_python_fmu
    return build_python_fmu("ring_fmu", dest)


def ring_scenario(folder: Path, fmu: Path, n: int, steps: int, algorithm: str) -> Path:
    data = {
        "name": f"ring{n}",
        "units": {f"n{i}": {"fmu": str(fmu)} for i in range(n)},
        "connections": [f"n{i}.y* -> n{(i + 1) % n}.u*" for i in range(n)],
        "algorithm": algorithm,
        "stop": steps * H, "step": H,
        "recording": {"variables": [], "interval": steps},
        "output": str(folder / "out"),
    }
    path = folder / f"ring_{algorithm}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def run_master(folder, fmu, n, steps, algorithm) -> float:
    from master.engine import execution, scenario
    sc = scenario.load(ring_scenario(folder, fmu, n, steps, algorithm))
    result = execution.run(sc, [])
    assert result.status == "ok", result.message
    return result.stepping_time


def run_fmpy(fmu: Path, n: int, steps: int) -> float:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(fmu))
    ins = [vr["u1"], vr["u2"], vr["u3"]]
    outs = [vr["y1"], vr["y2"], vr["y3"]]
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


def run_libcosim(fmu: Path, n: int, steps: int) -> float:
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
        for a in "123":
            rc = execution.connect_real_variables(index[i], ref[f"y{a}"], index[(i + 1) % n], ref[f"u{a}"])
            assert rc == CosimConstants.success, f"libcosim refused a connection (code {rc})"
    execution.step(1)  # initialisation happens in the first step
    t0 = time.perf_counter()
    assert execution.step(steps), "libcosim step failed"
    elapsed = time.perf_counter() - t0
    execution.stop()
    _KEEP.append((execution, slaves))  # see _KEEP
    return elapsed


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--units", type=int, default=10)
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--no-libcosim", action="store_true")
    args = p.parse_args(argv)
    n, steps = args.units, args.steps
    with tempfile.TemporaryDirectory(prefix="bench_ring_") as tmp:
        folder = Path(tmp)
        fmu = build(folder)
        per = lambda seconds: seconds / (n * steps) * 1e6  # noqa: E731  [us per unit-step]
        results = {}
        for _ in range(args.repeat):
            timings = {
                "master jacobi": run_master(folder, fmu, n, steps, "jacobi"),
                "master gauss-seidel": run_master(folder, fmu, n, steps, "gauss-seidel"),
                "bare fmpy loop": run_fmpy(fmu, n, steps),
            }
            if not args.no_libcosim:
                timings["libcosim fixed-step"] = run_libcosim(fmu, n, steps)
            for name, seconds in timings.items():
                results[name] = min(results.get(name, float("inf")), per(seconds))
    print(f"ring of {n} pythonfmu units (3 in, 3 out), {steps} steps, best of {args.repeat}")
    for name, us in results.items():
        print(f"  {name:<22} {us:8.2f} us per unit-step")
    bare = results["bare fmpy loop"]
    print(f"  ratio master jacobi / bare fmpy loop      = {results['master jacobi'] / bare:.3f} (aim <= 1.25)")
    print(f"  ratio master gauss-seidel / bare fmpy loop = {results['master gauss-seidel'] / bare:.3f}")
    if "libcosim fixed-step" in results:
        print(f"  ratio libcosim / master jacobi            = {results['libcosim fixed-step'] / results['master jacobi']:.3f}")
    print(f"master_cost_per_unit_step = {results['master jacobi']:.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
