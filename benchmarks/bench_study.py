"""A study of 8 runs on 1 and on 2 Dask worker processes: parallel speed-up and Dask's
overhead per task.

    python benchmarks/bench_study.py [--stop T]

The grid: arm.K (4 values) x extruder.radius2 (2 values) of scenarios/quick.yaml, stopped
at ``--stop`` (default 8 s, the whole of quick.yaml), the Endo AM default metrics. For each worker count a fresh
LocalCluster is started first (not timed); the study is then timed from submission to the
last row written (plots and summary included), so the first run on each worker pays the
FMU loading, as in any study. Reported:

* the wall time of each study and the speed-up, wall(1 worker) / wall(2 workers), the
  headline; and the speed-up of the runs alone (the plots and the summary are drawn by
  the client after the runs, in series);
* Dask's overhead per task in the study: (R x workers - sum of the runs' own wall times)
  / runs, R the time from the first submission to the last row, i.e. the time a worker
  was not inside a run (scheduling, transfer, reading the scenario, computing the metrics
  from results.csv, appending the row, idle while the last run finishes);
* the round trip of an empty task on the 2-worker cluster (200 tasks, one at a time
  and all at once).

Last line: ``study_parallel_speedup = X``.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def noop(x):
    return x


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stop", type=float, default=8.0, help="stop time of each run [s] (default 8)")
    args = p.parse_args(argv)

    from distributed import Client, LocalCluster

    from master.endo_am.profile import ENDO_AM
    from master.engine.study import StudyOptions, study
    from tests.helpers import unit_fmus

    unit_fmus.build(log=lambda *_: None)
    walls, runs_walls = {}, {}
    with tempfile.TemporaryDirectory(prefix="bench_study_") as tmp:
        spec = Path(tmp) / "bench.yaml"
        spec.write_text(yaml.safe_dump({
            "scenario": str(ROOT / "scenarios" / "quick.yaml"),
            "grid": {"arm.K": [0.003, 0.01, 0.03, 0.249], "extruder.radius2": [0.000205, 0.000305]},
            "stop": args.stop}))
        for workers in (1, 2):
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                              memory_limit=0, silence_logs=40) as cluster:
                t0 = time.perf_counter()
                summary = study(spec, ENDO_AM, StudyOptions(scheduler=cluster.scheduler_address,
                                                                  progress=False, output=Path(tmp) / f"w{workers}"),
                                log=lambda *_: None)
                wall = time.perf_counter() - t0
                bad = [r for r in summary["rows"] if r["status"] != "ok"]
                if bad:
                    print(f"runs failed: {[r['reason'] for r in bad]}")
                    return 1
                runs = sum(r["wall_time"] for r in summary["rows"])
                walls[workers], runs_walls[workers] = wall, summary["runs_wall"]
                print(f"{workers} worker(s): study {wall:.2f} s, of which runs {summary['runs_wall']:.2f} s "
                      f"(the runs' own wall time {runs:.2f} s); Dask overhead per task "
                      f"{(summary['runs_wall'] * workers - runs) / 8:.3f} s")
                if workers == 2:
                    with Client(cluster) as client:
                        client.submit(noop, 0, pure=False).result()
                        t = time.perf_counter()
                        for i in range(200):
                            client.submit(noop, i, pure=False).result()
                        serial = (time.perf_counter() - t) / 200
                        t = time.perf_counter()
                        client.gather(client.map(noop, range(200), pure=False))
                        batch = (time.perf_counter() - t) / 200
                    print(f"empty task round trip: {serial * 1e3:.2f} ms one at a time, "
                          f"{batch * 1e3:.2f} ms per task in a batch of 200")
    print(f"speed-up of the runs alone: {runs_walls[1] / runs_walls[2]:.2f}")
    print(f"cores: {os.cpu_count()}, load average (1 min) at the end: {os.getloadavg()[0]:.2f} "
          f"(other processes on the cores lower the speed-up)")
    print(f"study_parallel_speedup = {walls[1] / walls[2]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
