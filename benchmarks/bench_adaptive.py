"""Error-controlled communication step against fixed steps on paper case II (C twins).

    python benchmarks/bench_adaptive.py [--stop 20]

Case II (compliant wrist, K = 0.003 N m/rad), every unit as its C twin, the first STOP
seconds, all recorded on a 10 ms grid and compared with the monolithic reference
(master.endo_am.reference): Gauss-Seidel in the scenario's order (arm first) at fixed
steps of 1, 2 and 5 ms, and the ``adaptive`` algorithm on the same Gauss-Seidel stepping
at three tolerances. For each: the worst stand-off error (the paper's metric), its largest
difference from the reference's, the communication steps taken and the wall time.
Last line: ``adaptive_wall_time_ratio`` = wall time of the loosest adaptive run that is
at least as accurate as the 1 ms fixed step, over that fixed step's wall time.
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
from master.endo_am.reference import reference  # noqa: E402
from master.engine import execution, loading, observers  # noqa: E402
from master.engine.request import RunRequest  # noqa: E402
from master.engine.results import read_results  # noqa: E402

CASE = ROOT / "scenarios" / "case2_native.yaml"
GRID = 0.01
ORDER = ["arm", "path", "flow_controller", "extruder", "coupling"]
ATOL = {"coupling.tau_dis*": 1e-7, "arm.*": 1e-7, "extruder.*": 1.0}


def case(folder: Path, stop: float, step: float, algorithm: dict):
    """Case II at this step and algorithm, recorded on the GRID."""
    options = {k: v for k, v in algorithm.items() if k != "name"}
    return loading.load(RunRequest(CASE, step=step, stop=stop, algorithm=algorithm["name"],
                                   algorithm_options=options or None, recording_interval=round(GRID / step),
                                   output=folder))


def run(folder: Path, stop: float, step: float, algorithm: dict) -> dict:
    sc = case(folder, stop, step, algorithm)
    rec = observers.CsvRecorder(sc.output)
    result = execution.run(sc, [rec])
    assert result.status == "ok", result.message
    stats = result.algorithm_stats
    return {"table": read_results(rec.path), "wall": result.wall_time,
            "steps": stats.get("accepted_steps", sc.n_steps), "rejected": stats.get("rejected_steps", 0)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=20.0, help="simulated time [s]")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_adaptive_"))
    ref_sc = case(tmp / "ref", args.stop, GRID, {"name": "jacobi"})  # the algorithm is not used
    ref = read_results(Path(reference(ref_sc, tmp / "ref", log=lambda *_: None)["results"]))
    e_ref = standoff_error(ref)
    assert np.allclose(np.diff(ref["time"]), GRID)
    runs = {}
    for h in (0.001, 0.002, 0.005):
        runs[f"gauss-seidel {h * 1e3:g} ms"] = run(tmp / f"gs{h}", args.stop, h, {"name": "gauss-seidel", "order": ORDER})
    for rtol in (1e-3, 1e-4, 1e-5):
        runs[f"adaptive rtol {rtol:g}"] = run(tmp / f"ad{rtol}", args.stop, GRID, {
            "name": "adaptive", "base": "gauss-seidel", "order": ORDER, "rtol": rtol, "atol": ATOL})
    print(f"case II (C twins), 0-{args.stop:g} s; reference: worst stand-off error {e_ref.min() * 1e3:.4f} mm")
    print(f"{'run':<24} {'worst stand-off [mm]':>20} {'max |e - e_ref| [um]':>21} {'steps':>8} {'rejected':>9} {'wall [s]':>9}")
    for label, r in runs.items():
        e = standoff_error(r["table"])
        n = min(len(e), len(e_ref))
        r["diff"] = float(np.max(np.abs(e[:n] - e_ref[:n])))
        print(f"{label:<24} {e.min() * 1e3:>20.4f} {r['diff'] * 1e6:>21.3f} {r['steps']:>8} {r['rejected']:>9} "
              f"{r['wall']:>9.2f}")
    best = runs["gauss-seidel 1 ms"]
    good = [r for label, r in runs.items() if label.startswith("adaptive") and r["diff"] <= best["diff"]]
    ratio = good[0]["wall"] / best["wall"] if good else float("nan")
    print(f"adaptive_wall_time_ratio = {ratio:.3g} (adaptive at least as accurate as the 1 ms step / 1 ms step)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
