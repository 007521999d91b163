"""Coupling step-size study: one scenario, several communication steps and algorithms.

    master sweep SCENARIO --steps H1 H2 ... [--algorithms A1 A2 ...] [--jobs N]
                 [--stop T] [--set unit.param=value ...] [--out DIR] [--compare-interval S]
                 [--no-reference]

Every (step, algorithm) pair runs in its own worker process (``--jobs``, default: every
core), with the standard CSV recorder, at a common comparison grid (every
``--compare-interval`` seconds, default the largest step, which every step must divide).
Each run is compared with the monolithic reference (:mod:`master.reference`), or, when
the scenario has none, with the finest step of the same algorithm (then the error of
that finest run is estimated by Richardson extrapolation from the observed order).

Written to the output folder: ``sweep.csv`` and ``sweep.md`` (step, algorithm, max and
RMS error of each compared output, observed order between neighbouring steps, wall time,
real-time factor, mean iterations per step, status ok / unstable / failed with the
reason), ``study_error.png`` (log-log error against step) and ``study_walltime.png``
(wall time against step), plus every run's own folder (results.csv, report.json).

Algorithms (``--algorithms``): a registered name (``jacobi``), a preset below, or
``name:key=value;key=value`` (values parsed as YAML). Presets are the algorithms with the
per-connection input treatment the Endo AM units need (found from the units' roles, see
:func:`endo_am_holds`):

* ``jacobi``, ``gauss-seidel``: the plain algorithms (gauss-seidel keeps the
  scenario's order if it has one);
* ``jacobi-x1`` / ``jacobi-x2``: Jacobi with order 1 / 2 extrapolation, except on the
  wrist's algebraic loop (order 0 there, see :func:`endo_am_holds`);
* ``jacobi-x1-loop``: order 1 on every connection, the loop included (less stable);
* ``strong``: strong coupling, Newton, with input end values for direct feedthrough,
  interpolated for integrated inputs, start values for the arm's commands;
* ``strong-fp``: the same with Aitken-relaxed fixed-point iteration.

A run that fails or diverges is reported in its row; the sweep goes on.
"""
from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import multiprocessing
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import yaml

#: compared outputs: label -> (how to get it from a results table, display unit, scale)
DEFAULT_COMPARE = ("standoff", "arm.theta8", "extruder.P_2", "extruder.Q_out")
DISPLAY = {"standoff": ("mm", 1e3), "arm.theta8": ("rad", 1.0), "extruder.P_2": ("kPa", 1e-3),
           "extruder.Q_out": ("mm3/s", 1e9)}
STEP_RTOL = 1e-9
#: accuracy targets drawn in the plots and summarised in sweep.md (SI): the study's 1 um
TARGETS = {"standoff": 1e-6}


@dataclass(frozen=True)
class Variant:
    """One algorithm of the sweep: label in the table, registered name, options."""

    label: str
    name: str
    options: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------- presets
def endo_am_holds(sc, loop_order: Optional[int] = 0) -> Tuple[dict, dict]:
    """(extrapolation holds, strong input modes) per connection pattern for the Endo AM units.

    * the arm's commands (given with their rates at the step start; the arm extrapolates
      them itself, the rigid joints with q + q' s + q'' s^2/2, the wrist to
      theta_cmd + theta_cmd' h at the step end): 'start';
    * tau_dis8/9 into the arm (the wrist angle at t_{k+1} is algebraic in them) and every
      input of the coupling and of the flow controller (algebraic units): 'end';
    * the extruder's Q_in (integrated): 'mean' / 'interpolated'.
    loop_order: extrapolation order forced on the wrist loop itself (arm.tau_dis*,
    coupling.theta*); 0 by default because extrapolating a delayed algebraic loop shrinks
    its stability region (docs/study.md); None leaves the global order.
    Empty when the scenario's units are not the Endo AM roles.
    """
    from master.reference import MonolithicReferenceError, find_roles
    try:
        r = find_roles(sc)
    except MonolithicReferenceError:
        return {}, {}
    loop = {} if loop_order is None else {"extrapolation": loop_order}
    patterns = [(f"{r['arm']}.*_cmd", {"hold": "start"}), (f"{r['coupling']}.*", {"hold": "end"}),
                (f"{r['controller']}.*", {"hold": "end"}), (f"{r['extruder']}.*", {"hold": "mean"}),
                (f"{r['arm']}.tau_dis*", {"hold": "end", **loop}),
                (f"{r['coupling']}.theta*", {"hold": "end", **loop})]
    fed = sorted({f"{c.dst_unit}.{c.dst_var}" for c in sc.connections if c.type == "Real"})
    import fnmatch
    patterns = [(p, e) for p, e in patterns if fnmatch.filter(fed, p)]
    holds = {p: e for p, e in patterns}
    modes = {p: {"inputs": {"mean": "interpolated"}.get(e["hold"], e["hold"])} for p, e in patterns}
    return holds, modes


def preset(label: str, sc) -> Variant:
    """The Variant of a preset label or of 'name:key=value;...' (see the module doc)."""
    from master import algorithms
    holds, modes = endo_am_holds(sc)
    loop_holds, _ = endo_am_holds(sc, loop_order=None)
    presets = {
        "jacobi": Variant("jacobi", "jacobi"),
        "gauss-seidel": Variant("gauss-seidel", "gauss-seidel",
                                {"order": list(sc.algorithm.options["order"])}
                                if sc.algorithm.name == "gauss-seidel" else {}),
        "jacobi-x1": Variant("jacobi-x1", "jacobi-extrapolated", {"extrapolation": 1, "connections": holds}),
        "jacobi-x2": Variant("jacobi-x2", "jacobi-extrapolated", {"extrapolation": 2, "connections": holds}),
        "jacobi-x1-loop": Variant("jacobi-x1-loop", "jacobi-extrapolated",
                                  {"extrapolation": 1, "connections": loop_holds}),
        "strong": Variant("strong", "strong", {"method": "newton", "connections": modes}),
        "strong-fp": Variant("strong-fp", "strong", {"method": "fixed_point", "relaxation": "aitken",
                                                      "connections": modes}),
    }
    if label in presets:
        return presets[label]
    name, _, rest = label.partition(":")
    if name not in algorithms.REGISTRY:
        raise ValueError(f"--algorithms: unknown algorithm or preset '{name}' (presets: "
                         f"{', '.join(presets)}; registered: {', '.join(algorithms.canonical_names())})")
    options = {}
    for item in filter(None, rest.split(";")):
        key, eq, value = item.partition("=")
        if not eq:
            raise ValueError(f"--algorithms '{label}': expected key=value, got '{item}'")
        options[key.strip()] = yaml.safe_load(value)
    return Variant(label, name, options)


# ----------------------------------------------------------------------------- one run
def _with_fmus(data: dict, fmus: Optional[Dict[str, str]]) -> dict:
    """The scenario mapping with the units' FMU files replaced by the sweep's snapshot."""
    for unit, path in (fmus or {}).items():
        spec = data["units"][unit]
        if isinstance(spec, str):
            data["units"][unit] = {"fmu": path}
        else:
            spec["fmu"] = path
    return data


def load_variant(path: Path, variant: Variant, step: float, stop: Optional[float], sets: Sequence[str],
                 output: Path, compare_interval: float, fmus: Optional[Dict[str, str]] = None):
    """The scenario with the variant's algorithm (replacing the file's), the step, and a
    recording interval that lands on the comparison grid."""
    from master import scenario
    data = _with_fmus(yaml.safe_load(Path(path).read_text()), fmus)
    data["algorithm"] = {"name": variant.name, **copy.deepcopy(variant.options)}
    interval = compare_interval / step
    if abs(interval - round(interval)) > 1e-6 * interval or round(interval) < 1:
        raise ValueError(f"step {step:g} s does not divide the comparison interval {compare_interval:g} s")
    rec = dict(data.get("recording") or {})
    rec["interval"] = int(round(interval))
    data["recording"] = rec
    return scenario.parse(data, Path(path), step=step, stop=stop, sets=sets, output=str(output))


def _one_line(exc: Exception, limit: int = 300) -> str:
    """The exception as one table cell: every line of its message (a ScenarioError lists
    its problems on the following lines), joined with '; ', at most limit characters."""
    lines = [ln.strip() for ln in f"{type(exc).__name__}: {exc}".splitlines() if ln.strip()]
    text = "; ".join(lines)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def run_one(job: dict) -> dict:
    """Worker: one (variant, step) run; never raises (the reason goes into the row)."""
    from master import execution, observers
    variant, step = Variant(**job["variant"]), job["step"]
    row = {"algorithm": variant.label, "step": step, "folder": job["output"], "status": "failed",
           "reason": "", "wall_time": math.nan, "rtf": math.nan, "iterations": math.nan}
    t0 = time.perf_counter()
    try:
        sc = load_variant(Path(job["scenario"]), variant, step, job["stop"], job["sets"], Path(job["output"]),
                          job["compare_interval"], job.get("fmus"))
        recorder = observers.CsvRecorder(sc.output)
        report = observers.JsonReport(sc.output, recorder, extra={"sweep": {"algorithm": variant.label,
                                                                              "options": variant.options}})
        result = execution.run(sc, [recorder, report])
        row["wall_time"] = result.wall_time
        stepping = result.stepping_time or result.wall_time
        row["rtf"] = (result.time_reached - sc.start) / stepping if stepping > 0 else math.nan
        row["iterations"] = result.algorithm_stats.get("iterations_per_step_mean", math.nan)
        row["evaluations"] = result.algorithm_stats.get("evaluations_per_step_mean", math.nan)
        if result.status == "ok":
            row["status"] = "ok"
        else:
            row["reason"] = (result.error or {}).get("message", result.status)
            row["time_reached"] = result.time_reached
    except Exception as exc:  # a failing run must not stop the sweep (strong: NotConverged)
        row["wall_time"] = time.perf_counter() - t0
        row["reason"] = _one_line(exc)
    return row


def previous_row(job: dict) -> Optional[dict]:
    """The row of a finished run in job['output'] (same algorithm, options, step, stop), or None."""
    try:
        rep = json.loads(Path(job["output"], "report.json").read_text())
    except (OSError, ValueError):
        return None
    variant = job["variant"]
    same = (rep.get("status") in ("ok", "error") and rep.get("algorithm", {}).get("name") == variant["name"]
            and abs(rep.get("step", -1) - job["step"]) <= STEP_RTOL * job["step"]
            and (job["stop"] is None or abs(rep.get("stop", -1) - job["stop"]) < 1e-9)
            and rep.get("sweep", {}).get("options", variant["options"]) == variant["options"])
    if not same or rep.get("status") != "ok":
        return None
    stats = rep["algorithm"].get("stats") or {}
    return {"algorithm": variant["label"], "step": job["step"], "folder": job["output"], "status": "ok",
            "reason": "", "wall_time": rep.get("wall_time", math.nan), "rtf": rep.get("realtime_factor", math.nan),
            "iterations": stats.get("iterations_per_step_mean", math.nan)}


def _same_sets(ref_info: dict, base) -> bool:
    return ref_info.get("parameters") == json.loads(json.dumps(
        {u.name: dict(u.parameters) for u in base.units}, default=str))


def run_reference_job(job: dict) -> dict:
    """Worker: the monolithic reference on the comparison grid."""
    from master import reference, scenario
    try:
        data = _with_fmus(yaml.safe_load(Path(job["scenario"]).read_text()), job.get("fmus"))
        data["recording"] = dict(data.get("recording") or {})
        data["recording"]["interval"] = 1
        sc = scenario.parse(data, Path(job["scenario"]), step=job["compare_interval"], stop=job["stop"],
                            sets=job["sets"], output=job["output"])
        info = reference.reference(sc, Path(job["output"]), log=lambda *_: None)
        return {"ok": True, **info}
    except Exception as exc:
        return {"ok": False, "reason": _one_line(exc)}


def _child(fn, job, conn):
    try:
        conn.send(fn(job))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, never lost
        conn.send({"reason": f"{type(exc).__name__}: {exc}"})
    finally:
        conn.close()


def run_parallel(tasks, jobs: int, timeout: Optional[float] = None):
    """Run (kind, fn, job) tasks, each in its own process, at most ``jobs`` at a time;
    yields (kind, job, result) as they finish. A worker that crashes (no result) or
    exceeds ``timeout`` [s] yields {'reason': ...} instead, and the others go on.
    Processes are forked where possible (the parent has read model descriptions only,
    no FMU is loaded), else spawned."""
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    queue = list(tasks)
    running = []  # (process, conn, kind, job, started)
    while queue or running:
        while queue and len(running) < jobs:
            kind, fn, job = queue.pop(0)
            parent, child = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(fn, job, child), daemon=True)
            proc.start()
            child.close()
            running.append((proc, parent, kind, job, time.monotonic()))
        from multiprocessing.connection import wait
        ready = wait([r[1] for r in running] + [r[0].sentinel for r in running], timeout=1.0)
        still = []
        for proc, conn, kind, job, started in running:
            result = None
            if conn in ready or proc.sentinel in ready:
                try:
                    result = conn.recv() if conn.poll() else None
                except (EOFError, OSError):
                    result = None
                if result is None and proc.is_alive():
                    still.append((proc, conn, kind, job, started))
                    continue
                proc.join(5)
                if result is None:
                    result = {"reason": f"worker died (exit code {proc.exitcode})"}
            elif timeout is not None and time.monotonic() - started > timeout:
                proc.kill()
                proc.join(5)
                result = {"reason": f"timed out after {timeout:g} s"}
            else:
                still.append((proc, conn, kind, job, started))
                continue
            conn.close()
            yield kind, job, result
        running = still


# ----------------------------------------------------------------------------- comparison
def compared_series(table: Dict[str, np.ndarray], name: str) -> Optional[np.ndarray]:
    if name == "standoff":
        from master.plots import standoff_error
        try:
            return standoff_error(table)
        except KeyError:
            return None
    return table.get(name)


def errors_against(run: Dict[str, np.ndarray], ref: Dict[str, np.ndarray], names) -> Dict[str, Tuple[float, float]]:
    """name -> (max |e|, RMS e) on the common times (the run may have stopped early)."""
    out = {}
    t_run, t_ref = run["time"], ref["time"]
    n = min(len(t_run), len(t_ref))
    if n and np.max(np.abs(t_run[:n] - t_ref[:n])) > 1e-9 * max(1.0, abs(t_ref[n - 1])):
        raise ValueError("run and reference are not on the same time grid")
    for name in names:
        a, b = compared_series(run, name), compared_series(ref, name)
        if a is None or b is None:
            out[name] = (math.nan, math.nan)
            continue
        e = a[:n] - b[:n]
        if not np.all(np.isfinite(e)):
            out[name] = (math.inf, math.inf)
        else:
            out[name] = (float(np.max(np.abs(e))), float(np.sqrt(np.mean(e * e))))
    return out


def observed_orders(rows: List[dict], names) -> None:
    """Add order_<name> between neighbouring steps of the same algorithm (from max errors)."""
    by_alg: Dict[str, List[dict]] = {}
    for r in rows:
        by_alg.setdefault(r["algorithm"], []).append(r)
    for group in by_alg.values():
        group.sort(key=lambda r: r["step"])
        for prev, cur in zip(group[:-1], group[1:]):
            for name in names:
                e0, e1 = prev.get(f"max_{name}", math.nan), cur.get(f"max_{name}", math.nan)
                ok = all(np.isfinite([e0, e1])) and e0 > 0 and e1 > 0 and cur["status"] == prev["status"] == "ok"
                cur[f"order_{name}"] = math.log(e1 / e0) / math.log(cur["step"] / prev["step"]) if ok else math.nan


#: error beyond which a run counts as unstable (diverged or oscillating), per compared
#: output, SI: the stand-off height itself (0.4 mm: the nozzle would be in the surface),
#: 0.1 rad of wrist angle; other outputs: the reference signal's own magnitude
UNSTABLE_FLOOR = {"standoff": 0.4e-3, "arm.theta8": 0.1}


def classify(row: dict, ref: Dict[str, np.ndarray], names) -> None:
    """ok -> unstable when an output is non-finite or its error exceeds its
    UNSTABLE_FLOOR (or, without one, max |reference|: an error as large as the signal)."""
    if row["status"] != "ok":
        return
    for name in names:
        e = row.get(f"max_{name}", math.nan)
        series = compared_series(ref, name)
        if series is None or (isinstance(e, float) and math.isnan(e)):
            continue
        scale = UNSTABLE_FLOOR.get(name, float(np.max(np.abs(series))))
        if not np.isfinite(e) or e > scale:
            row["status"] = "unstable"
            row["reason"] = f"{name}: error {e:.3g} exceeds {scale:.3g}"
            return


# ----------------------------------------------------------------------------- outputs
def write_tables(out: Path, rows: List[dict], names, reference_kind: str) -> Tuple[Path, Path]:
    cols = ["step", "algorithm", "status"]
    for n in names:
        cols += [f"max_{n}", f"rms_{n}", f"order_{n}"]
    cols += ["wall_time", "rtf", "iterations", "reason", "folder"]
    csv_path = out / "sweep.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([r.get(c, "") for c in cols])
    md = out / "sweep.md"

    def fmt(x, digits=3):
        if isinstance(x, str):
            return x
        if x is None or (isinstance(x, float) and math.isnan(x)):
            return "-"
        if isinstance(x, float) and math.isinf(x):
            return "inf"
        return f"{x:.{digits}g}"

    head = ["step [ms]", "algorithm", "status"]
    for n in names:
        unit, _ = DISPLAY.get(n, ("SI", 1.0))
        head += [f"{n} max [{unit}]", f"{n} RMS [{unit}]", "order"]
    head += ["wall [s]", "RTF", "iter/step", "reason"]
    lines = [f"Errors against {reference_kind}.", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    for r in rows:
        cells = [fmt(r["step"] * 1e3), r["algorithm"], r["status"]]
        for n in names:
            _, scale = DISPLAY.get(n, ("SI", 1.0))
            cells += [fmt(r.get(f"max_{n}", math.nan) * scale), fmt(r.get(f"rms_{n}", math.nan) * scale),
                      fmt(r.get(f"order_{n}", math.nan), 2)]
        cells += [fmt(r.get("wall_time"), 3), fmt(r.get("rtf"), 3), fmt(r.get("iterations"), 3),
                  (r.get("reason") or "").replace("|", "/")[:120]]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [""] + summary_lines(rows, names)
    md.write_text("\n".join(lines) + "\n")
    return csv_path, md


def summary_lines(rows: List[dict], names) -> List[str]:
    """Per algorithm: the largest step meeting each target, the largest stable step, the
    unstable/failed steps, and the cost at the target step."""
    targets = [f"largest step with {n} error <= {TARGETS[n] * DISPLAY[n][1]:g} {DISPLAY[n][0]} [ms]"
               for n in names if n in TARGETS]
    head = ["algorithm", *targets, "largest ok step [ms]", "unstable / failed at [ms]",
            "wall time at the target step [s]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for alg in dict.fromkeys(r["algorithm"] for r in rows):
        group = sorted((r for r in rows if r["algorithm"] == alg), key=lambda r: r["step"])
        cells, wall = [], "-"
        for n in names:
            if n not in TARGETS:
                continue
            good = [r for r in group if r["status"] == "ok" and r.get(f"max_{n}", math.inf) <= TARGETS[n]]
            cells.append(f"{good[-1]['step'] * 1e3:g}" if good else "none")
            if good and wall == "-":
                wall = f"{good[-1]['wall_time']:.3g}"
        ok = [r for r in group if r["status"] == "ok"]
        bad = [f"{r['step'] * 1e3:g}" for r in group if r["status"] != "ok"]
        largest_ok = f"{ok[-1]['step'] * 1e3:g}" if ok else "none"
        lines.append(f"| {alg} | " + " | ".join(cells + [largest_ok, ", ".join(bad) or "-", wall]) + " |")
    return lines


def write_plots(out: Path, rows: List[dict], names, prefix: str = "study") -> List[Path]:
    from master.plots import headless_pyplot, save_figure
    plt = headless_pyplot()
    algs = list(dict.fromkeys(r["algorithm"] for r in rows))
    made = []
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.8), squeeze=False)
    for ax, name in zip(axes[0], names):
        unit, scale = DISPLAY.get(name, ("SI", 1.0))
        for i, alg in enumerate(algs):
            pts = sorted((r["step"], r.get(f"max_{name}", math.nan) * scale, r["status"]) for r in rows
                         if r["algorithm"] == alg)
            h = np.array([p[0] for p in pts]) * 1e3
            e = np.array([p[1] for p in pts])
            good = np.array([p[2] == "ok" for p in pts]) & np.isfinite(e) & (e > 0)
            ax.loglog(h[good], e[good], "o-", color=f"C{i}", label=alg)
            bad = ~good
            if bad.any():
                top = np.nanmax(e[good]) if good.any() else 1.0
                ax.loglog(h[bad], np.full(bad.sum(), top * 3), "x", color=f"C{i}", ms=9)
        if name in TARGETS:
            ax.axhline(TARGETS[name] * scale, color="k", ls="--", lw=0.8)
            ax.annotate(f"{TARGETS[name] * scale:g} {unit}", (0.02, TARGETS[name] * scale), fontsize=7,
                        xycoords=("axes fraction", "data"), va="bottom")
        ax.set_xlabel("communication step [ms]")
        ax.set_ylabel(f"max |error| [{unit}]")
        ax.set_title(name)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=8, title="x: unstable/failed", title_fontsize=7)
    made.append(save_figure(fig, out / f"{prefix}_error.png", dpi=110))
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for i, alg in enumerate(algs):
        pts = sorted((r["step"] * 1e3, r.get("wall_time", math.nan)) for r in rows if r["algorithm"] == alg)
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", color=f"C{i}", label=alg)
    ax.set_xlabel("communication step [ms]")
    ax.set_ylabel("wall time [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    made.append(save_figure(fig, out / f"{prefix}_walltime.png", dpi=110))
    return made


# ----------------------------------------------------------------------------- the sweep
def sweep(scenario_path: Path, steps: Sequence[float], algorithms: Sequence[str] = ("jacobi", "gauss-seidel"),
          jobs: Optional[int] = None, stop: Optional[float] = None, sets: Sequence[str] = (),
          out: Optional[Path] = None, compare_interval: Optional[float] = None,
          names: Sequence[str] = DEFAULT_COMPARE, use_reference: bool = True, timeout: Optional[float] = None,
          min_step: Optional[Dict[str, float]] = None, resume: bool = False, log=print) -> dict:
    """Run the study; returns {'rows', 'csv', 'markdown', 'plots', 'reference'}."""
    from master import scenario
    if not steps:
        raise ValueError("sweep needs at least one step (--steps)")
    steps = sorted(float(h) for h in steps)
    if steps[0] <= 0:
        raise ValueError(f"steps must be > 0 s, got {steps[0]}")
    base = scenario.load(scenario_path, stop=stop, sets=sets)
    variants = [preset(a, base) for a in algorithms]
    labels = [v.label for v in variants]
    if len(set(labels)) != len(labels):
        raise ValueError(f"--algorithms lists the same algorithm twice: {labels}")
    interval = compare_interval or max(steps)
    for h in steps:
        ratio = interval / h
        if abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise ValueError(f"step {h:g} s does not divide the comparison interval {interval:g} s "
                             f"(set --compare-interval to a common multiple of the steps)")
    out = Path(out) if out else base.output.parent / f"{base.output.name}_sweep"
    out.mkdir(parents=True, exist_ok=True)
    # every run uses the same FMU files even if fmus/ is rebuilt during the sweep
    import shutil
    snapshot = (out / "fmus").resolve()  # absolute: the scenario resolves relative FMU paths from its own folder
    snapshot.mkdir(exist_ok=True)
    fmus = {}
    for spec in base.units:
        target = snapshot / f"{spec.name}.fmu"
        if not (resume and target.exists()):
            shutil.copy2(spec.fmu, target)
        fmus[spec.name] = str(target)
    common = {"scenario": str(Path(scenario_path).resolve()), "stop": stop, "sets": list(sets),
              "compare_interval": interval, "fmus": fmus}
    min_step = dict(min_step or {})
    unknown = sorted(set(min_step) - set(labels))
    if unknown:
        raise ValueError(f"--min-step names algorithms not in the sweep: {unknown}")
    job_list = [{**common, "variant": vars(v), "step": h,
                 "output": str(out / f"{v.label}_h{h * 1e3:g}ms")} for v in variants for h in steps
                if h >= min_step.get(v.label, 0.0) * (1 - STEP_RTOL)]
    jobs = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    log(f"sweep {base.name}: {len(steps)} steps x {len(variants)} algorithms, {jobs} workers -> {out}")
    tasks = []
    rows, ref_info = [], {"ok": False, "reason": "--no-reference"}
    if resume:  # keep finished runs of an earlier sweep into the same folder
        kept = [(j, previous_row(j)) for j in job_list]
        rows += [row for _, row in kept if row is not None]
        job_list = [j for j, row in kept if row is None]
        if rows:
            log(f"  resuming: {len(rows)} finished run(s) kept")
        ref_json = out / "reference" / "reference.json"
        if use_reference and ref_json.exists():
            ref_info = {"ok": True, **json.loads(ref_json.read_text())}
            reusable = (_same_sets(ref_info, base) and abs(ref_info.get("stop", -1) - base.stop) < 1e-9
                        and abs(ref_info.get("grid", -1) - interval) < 1e-12)
            use_reference = not reusable
            if not reusable:
                ref_info = {"ok": False, "reason": "--no-reference"}
    if use_reference:
        tasks.append(("reference", run_reference_job, {**common, "output": str(out / "reference")}))
    # slowest first (smallest steps), so the workers end evenly
    tasks += [("run", run_one, j) for j in sorted(job_list, key=lambda j: j["step"])]
    for kind, job, result in run_parallel(tasks, jobs, timeout):
        if kind == "reference":
            ref_info = result if "ok" in result else {"ok": False, "reason": result.get("reason")}
            continue
        if "algorithm" not in result:  # the worker died or timed out
            result = {"algorithm": job["variant"]["label"], "step": job["step"], "folder": job["output"],
                      "status": "failed", "reason": result.get("reason", "worker failed"),
                      "wall_time": math.nan, "rtf": math.nan, "iterations": math.nan}
        rows.append(result)
        log(f"  {result['algorithm']:<14} h = {result['step'] * 1e3:g} ms: {result['status']}"
            f" ({result['wall_time']:.1f} s){' ' + result['reason'][:100] if result['reason'] else ''}")
    from master.plots import read_results
    if ref_info.get("ok"):
        ref_table = read_results(Path(ref_info["results"]))
        reference_kind = (f"the monolithic reference (scipy {ref_info['method']}, rtol {ref_info['rtol']:g}; "
                          f"max wrist loop gain |dtau/dtheta|/K = {ref_info['max_wrist_loop_gain']:.3g})")
        for r in rows:
            if r["status"] in ("ok", "failed") and Path(r["folder"], "results.csv").exists():
                try:
                    run_table = read_results(Path(r["folder"], "results.csv"))
                except Exception:
                    continue
                if len(run_table.get("time", [])) < 2:
                    continue
                for name, (emax, erms) in errors_against(run_table, ref_table, names).items():
                    r[f"max_{name}"], r[f"rms_{name}"] = emax, erms
            classify(r, ref_table, names)
    else:
        reference_kind = (f"the finest step of each algorithm (no monolithic reference: "
                          f"{ref_info.get('reason')}); its own error is estimated by Richardson extrapolation")
        _against_finest(rows, names)
    observed_orders(rows, names)
    if not ref_info.get("ok"):
        _richardson(rows, names)
    rows.sort(key=lambda r: (labels.index(r["algorithm"]), r["step"]))
    csv_path, md = write_tables(out, rows, names, reference_kind)
    plots = write_plots(out, rows, names)
    summary = {"rows": rows, "csv": str(csv_path), "markdown": str(md), "plots": [str(p) for p in plots],
               "reference": ref_info, "wall_time": time.perf_counter() - t0}
    (out / "sweep.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary


def _against_finest(rows, names):
    from master.plots import read_results
    by_alg: Dict[str, List[dict]] = {}
    for r in rows:
        by_alg.setdefault(r["algorithm"], []).append(r)
    for group in by_alg.values():
        group.sort(key=lambda r: r["step"])
        ok = [r for r in group if r["status"] == "ok"]
        if not ok:
            continue
        finest = read_results(Path(ok[0]["folder"], "results.csv"))
        for r in group:
            if r["status"] != "ok" or r is ok[0]:
                continue
            for name, (emax, erms) in errors_against(read_results(Path(r["folder"], "results.csv")),
                                                     finest, names).items():
                r[f"max_{name}"], r[f"rms_{name}"] = emax, erms
            classify(r, finest, names)


def _richardson(rows, names):
    """Estimated error of the finest run: e(h2) / ((h2/h1)^p - 1) from the next step's
    difference and the observed order p (written in the reason column of that row)."""
    by_alg: Dict[str, List[dict]] = {}
    for r in rows:
        by_alg.setdefault(r["algorithm"], []).append(r)
    for group in by_alg.values():
        group.sort(key=lambda r: r["step"])
        if len(group) < 3 or group[0]["status"] != "ok":
            continue
        notes = []
        for name in names:
            e2, p = group[1].get(f"max_{name}", math.nan), group[2].get(f"order_{name}", math.nan)
            if np.isfinite(e2) and np.isfinite(p) and p > 0:
                ratio = group[1]["step"] / group[0]["step"]
                notes.append(f"{name} ~ {e2 / (ratio ** p - 1):.3g} (Richardson, p = {p:.2f})")
        if notes:
            group[0]["reason"] = "finest (reference); estimated error: " + "; ".join(notes)


# ----------------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--steps", type=float, nargs="+", required=True, help="communication steps [s]")
    p.add_argument("--algorithms", nargs="+", default=["jacobi", "gauss-seidel"],
                   help="presets (jacobi, gauss-seidel, jacobi-x1, jacobi-x2, jacobi-x1-loop, strong, strong-fp), "
                        "registered names, or name:key=value;key=value")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: every core)")
    p.add_argument("--stop", type=float, help="stop time [s] (overrides the scenario)")
    p.add_argument("--set", action="append", metavar="UNIT.VAR=VALUE", help="parameter override (repeatable)")
    p.add_argument("--out", type=Path, help="output folder (default: the scenario's output + '_sweep')")
    p.add_argument("--compare-interval", type=float, help="comparison grid [s] (default: the largest step)")
    p.add_argument("--compare", nargs="+", default=list(DEFAULT_COMPARE),
                   help="compared outputs: 'standoff' or unit.variable columns")
    p.add_argument("--timeout", type=float, help="wall-time limit per run [s] (the row reports it)")
    p.add_argument("--min-step", action="append", metavar="ALGORITHM=H", default=[],
                   help="skip steps below H [s] for that algorithm (repeatable), e.g. strong=0.0005")
    p.add_argument("--resume", action="store_true",
                   help="keep finished runs (and the reference) already in the output folder")
    p.add_argument("--no-reference", action="store_true",
                   help="compare with the finest step (Richardson) instead of the monolithic reference")


def cmd_sweep(args) -> int:
    from master.cli import EXIT_OK, EXIT_USAGE
    from master.scenario import ScenarioError
    try:
        min_step = {}
        for item in args.min_step:
            label, eq, value = item.partition("=")
            if not eq:
                raise ValueError(f"--min-step expects ALGORITHM=H, got {item!r}")
            min_step[label] = float(value)
        summary = sweep(args.scenario, args.steps, args.algorithms, args.jobs, args.stop, args.set or (),
                        args.out, args.compare_interval, args.compare, not args.no_reference,
                        args.timeout, min_step, args.resume)
    except (ScenarioError, ValueError) as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_USAGE
    print(Path(summary["markdown"]).read_text())
    print(f"sweep done in {summary['wall_time']:.1f} s: {summary['csv']}, {summary['markdown']}, "
          + ", ".join(summary["plots"]))
    return EXIT_OK


def register_cli() -> None:
    from master.cli import SUBCOMMANDS
    SUBCOMMANDS.setdefault("sweep", ("coupling step-size study: steps x algorithms against a reference",
                                     add_arguments, cmd_sweep))
