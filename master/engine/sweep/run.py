"""The sweep: one scenario, several communication steps and algorithms, compared.

Every (step, algorithm) pair is a task on dask.distributed (a LocalCluster of ``jobs``
worker processes, default every core, or an existing ``scheduler``), with the standard CSV recorder, on a common comparison grid (every
``compare_interval`` seconds, default the largest step, which every step must divide).
Each run is compared with the profile's reference solution when it has one, otherwise with
the finest step of the same algorithm (whose own error is then estimated by Richardson
extrapolation from the observed order). A run that fails or diverges is reported in its
row; the sweep goes on.

Written to the output folder: ``sweep.csv`` and ``sweep.md`` (step, algorithm, max and RMS
error of each compared output, observed order between neighbouring steps, wall time,
real-time factor, iterations per step, status ok / unstable / failed with the reason),
``study_error.png`` and ``study_walltime.png``, ``sweep.json``, the FMU snapshot every run
uses, and every run's own folder (results.csv, report.json).
"""
from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence

from master.engine import scenario
from master.engine.results import RESULTS, read_results
from master.engine.scenario import STEP_RTOL, LoadOptions, ScenarioError
from master.engine.sweep.compare import against_finest, classify, errors_against, observed_orders, richardson
from master.engine.sweep.report import write_plots, write_tables
from master.engine.sweep.jobs import Variant, call, load_variant, new_row, previous_row, run_one
from master.engine.study.cluster import TaskRunner
from master.engine.sweep.profile import Profile


@dataclass(frozen=True)
class SweepOptions:
    """steps [s]; algorithms: preset labels, registered names or 'name:key=value;...';
    jobs: worker processes of the local Dask cluster (None: every core); scheduler: address
    of an existing Dask scheduler instead (jobs is then ignored); stop [s] and sets (``unit.var=value``)
    override the scenario; out: output folder (default: the scenario's output + '_sweep');
    compare_interval [s]: comparison grid (default the largest step); compare: compared
    outputs (None: the profile's); use_reference: compare with the profile's reference;
    timeout [s] of wall time per co-simulation run; min_step: algorithm label -> smallest step run; resume: keep the
    finished runs (and the reference) of an earlier sweep into the same folder."""

    steps: Sequence[float]
    algorithms: Sequence[str] = ("jacobi", "gauss-seidel")
    jobs: Optional[int] = None
    stop: Optional[float] = None
    sets: Sequence[str] = ()
    out: Optional[Path] = None
    compare_interval: Optional[float] = None
    compare: Optional[Sequence[str]] = None
    use_reference: bool = True
    timeout: Optional[float] = None
    min_step: Mapping[str, float] = field(default_factory=dict)
    resume: bool = False
    scheduler: Optional[str] = None


def _checked_steps(opts: SweepOptions) -> List[float]:
    if not opts.steps:
        raise ValueError("sweep needs at least one step (--steps)")
    steps = sorted(float(h) for h in opts.steps)
    if steps[0] <= 0:
        raise ValueError(f"steps must be > 0 s, got {steps[0]}")
    interval = opts.compare_interval or max(steps)
    for h in steps:
        ratio = interval / h
        if abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise ValueError(f"step {h:g} s does not divide the comparison interval {interval:g} s "
                             f"(set --compare-interval to a common multiple of the steps)")
    return steps


def _snapshot(base, out: Path, resume: bool) -> Dict[str, str]:
    """Copies of the FMUs that every run uses, even if fmus/ is rebuilt during the sweep
    (absolute paths: a scenario resolves relative FMU paths from its own folder)."""
    folder = (out / "fmus").resolve()
    folder.mkdir(exist_ok=True)
    fmus = {}
    for spec in base.units:
        target = folder / f"{spec.name}.fmu"
        if not (resume and target.exists()):
            shutil.copy2(spec.fmu, target)
        fmus[spec.name] = str(target)
    return fmus


def _job_list(scenario_path, opts: SweepOptions, variants: List[Variant], steps, interval, fmus, out: Path):
    labels = [v.label for v in variants]
    unknown = sorted(set(opts.min_step) - set(labels))
    if unknown:
        raise ValueError(f"--min-step names algorithms not in the sweep: {unknown}")
    common = {"scenario": str(Path(scenario_path).resolve()), "stop": opts.stop, "sets": list(opts.sets),
              "compare_interval": interval, "fmus": fmus, "timeout": opts.timeout}
    jobs = [{**common, "variant": vars(v), "step": h, "output": str(out / f"{v.label}_h{h * 1e3:g}ms")}
            for v in variants for h in steps if h >= opts.min_step.get(v.label, 0.0) * (1 - STEP_RTOL)]
    return common, jobs


def _check_jobs(job_list: List[dict]) -> None:
    """Every (algorithm, step) pair checked as a scenario before any run starts; all
    problems raised at once as ValueError."""
    problems = []
    for job in job_list:
        try:
            load_variant(Path(job["scenario"]), Variant(**job["variant"]), job["step"], Path(job["output"]),
                         job["compare_interval"], LoadOptions(stop=job["stop"], sets=job["sets"]), job["fmus"])
        except (ScenarioError, ValueError) as exc:
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip() and not ln.strip().endswith("in scenario:")]
            problems += [f"{job['variant']['label']} at h = {job['step']:g} s: {ln.lstrip('- ')}" for ln in lines]
    if problems:
        raise ValueError(f"{len(problems)} problem(s) in the sweep, nothing was run:\n" +
                         "\n".join(f"  - {p}" for p in problems))


def _reusable_reference(out: Path, base, interval: float) -> Optional[dict]:
    """The reference of an earlier sweep into out, if it was computed for the same case."""
    ref_json = out / "reference" / "reference.json"
    if not ref_json.exists():
        return None
    info = {"ok": True, **json.loads(ref_json.read_text())}
    same_sets = info.get("parameters") == json.loads(json.dumps(
        {u.name: dict(u.parameters) for u in base.units}, default=str))
    if same_sets and abs(info.get("stop", -1) - base.stop) < 1e-9 and abs(info.get("grid", -1) - interval) < 1e-12:
        return info
    return None


def _execute(tasks, opts: SweepOptions, rows: List[dict], ref_info: dict, log) -> dict:
    """Run the (kind, fn, job) tasks on Dask; rows get the runs, the reference its info."""
    wrapped = [{"kind": kind, "fn": fn, "job": job} for kind, fn, job in tasks]
    key = lambda t: f"sweep-{t['kind']}-{Path(t['job']['output']).name}"  # noqa: E731
    with TaskRunner(opts.jobs, opts.scheduler, log=log) as runner:
        for task, result in runner.map(call, wrapped, label="sweep", key=key):
            job = task["job"]
            if task["kind"] == "reference":
                ref_info = result if "ok" in result else {"ok": False, "reason": result.get("reason")}
                continue
            if "algorithm" not in result:  # the task was lost (its workers kept dying)
                result = new_row(job["variant"]["label"], job["step"], job["output"],
                                 reason=result.get("reason", "worker failed"))
            rows.append(result)
            log(f"  {result['algorithm']:<14} h = {result['step'] * 1e3:g} ms: {result['status']}"
                f" ({result['wall_time']:.1f} s){' ' + result['reason'][:100] if result['reason'] else ''}")
    return ref_info


def _compare(rows: List[dict], names, ref_info: dict, profile: Profile) -> str:
    """Errors, stability and orders of every row; returns how the reference is described."""
    if ref_info.get("ok"):
        ref_table = read_results(Path(ref_info["results"]))
        for r in rows:
            if r["status"] in ("ok", "failed") and Path(r["folder"], RESULTS).exists():
                try:
                    run_table = read_results(Path(r["folder"], RESULTS))
                except Exception:
                    continue
                if len(run_table.get("time", [])) < 2:
                    continue
                for name, (emax, erms) in errors_against(run_table, ref_table, names, profile).items():
                    r[f"max_{name}"], r[f"rms_{name}"] = emax, erms
            classify(r, ref_table, names, profile)
        observed_orders(rows, names)
        return profile.reference_kind(ref_info)
    against_finest(rows, names, profile)
    observed_orders(rows, names)
    richardson(rows, names)
    return (f"the finest step of each algorithm (no reference: {ref_info.get('reason')}); "
            "its own error is estimated by Richardson extrapolation")


def sweep(scenario_path: Path, opts: SweepOptions, profile: Profile = Profile(), log=print) -> dict:
    """Run the sweep; returns {'rows', 'csv', 'markdown', 'plots', 'reference', 'wall_time'}."""
    steps = _checked_steps(opts)
    interval = opts.compare_interval or max(steps)
    base = scenario.load(scenario_path, LoadOptions(stop=opts.stop, sets=opts.sets))
    variants = [profile.variant(a, base) for a in opts.algorithms]
    labels = [v.label for v in variants]
    if len(set(labels)) != len(labels):
        raise ValueError(f"--algorithms lists the same algorithm twice: {labels}")
    names = list(opts.compare if opts.compare is not None else profile.compare)
    out = Path(opts.out).resolve() if opts.out else base.output.parent / f"{base.output.name}_sweep"
    out.mkdir(parents=True, exist_ok=True)
    common, job_list = _job_list(scenario_path, opts, variants, steps, interval,
                                 _snapshot(base, out, opts.resume), out)
    _check_jobs(job_list)
    t0 = time.perf_counter()
    log(f"sweep {base.name}: {len(steps)} steps x {len(variants)} algorithms -> {out}")
    rows: List[dict] = []
    use_reference = opts.use_reference and profile.reference_job is not None
    ref_info = {"ok": False, "reason": "--no-reference" if profile.reference_job else "the study has none"}
    if opts.resume:  # keep finished runs of an earlier sweep into the same folder
        kept = [(j, previous_row(j)) for j in job_list]
        rows += [row for _, row in kept if row is not None]
        job_list = [j for j, row in kept if row is None]
        if rows:
            log(f"  resuming: {len(rows)} finished run(s) kept")
        earlier = _reusable_reference(out, base, interval) if use_reference else None
        if earlier is not None:
            ref_info, use_reference = earlier, False
    tasks = [("reference", profile.reference_job, {**common, "output": str(out / "reference")})] if use_reference else []
    # slowest first (smallest steps), so the workers end evenly
    tasks += [("run", run_one, j) for j in sorted(job_list, key=lambda j: j["step"])]
    ref_info = _execute(tasks, opts, rows, ref_info, log)
    reference_kind = _compare(rows, names, ref_info, profile)
    rows.sort(key=lambda r: (labels.index(r["algorithm"]), r["step"]))
    csv_path, md = write_tables(out, rows, names, reference_kind, profile)
    plots = write_plots(out, rows, names, profile)
    summary = {"rows": rows, "csv": str(csv_path), "markdown": str(md), "plots": [str(p) for p in plots],
               "reference": ref_info, "wall_time": time.perf_counter() - t0}
    (out / "sweep.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary
