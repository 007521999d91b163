"""The paper's four cases (Table IV): run them, measure them, compare with Sec. IV; and
cases II and IV with the wrist compensator.

    master paper-cases [--step H] [--jobs N] [--out results/paper] [--docs docs]

Runs ``scenarios/case1.yaml`` .. ``case4.yaml`` and ``case2_compensated.yaml``,
``case4_compensated.yaml`` (tasks of the batch layer, :mod:`master.engine.batch`, on a
local Dask cluster of ``--jobs`` worker processes), computes the figures the paper
reports from each results.csv (:func:`case_metrics`) and writes ``docs/results.md`` (the
table against the paper, the compensated cases, and the robustness tables of the studies
in :data:`ROBUSTNESS_STUDIES` when their ``study.csv`` exists) with the Fig. 4 / Fig. 5 PNGs
copied to ``docs/img/<scenario>_fig4.png`` / ``_fig5.png`` and the with/without comparisons
to ``docs/img/caseN_compensation.png``.
"""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Union

import numpy as np

from master.endo_am.compensation import COMPENSATION_DISCUSSION, ROBUSTNESS_STUDIES, robustness_lines
from master.endo_am.figures import FIGURES, fig5_comparison
from master.endo_am.metrics import STANDOFF, flow_error, orientation_error, standoff_error
from master.engine.batch import Task, TaskRunner, submit
from master.engine.request import RunRequest
from master.engine.results import RESULTS, read_results

#: the checkout this package runs from (its scenarios/, docs/, results/), else the current folder
_CHECKOUT = Path(__file__).resolve().parents[2]
PROJECT = _CHECKOUT if (_CHECKOUT / "scenarios").is_dir() and (_CHECKOUT / "docs").is_dir() else Path.cwd()
CASES = {1: ("constant", 0.249), 2: ("constant", 0.003), 3: ("pulsed", 0.249), 4: ("pulsed", 0.003)}
#: paper case -> its scenario with the sensor, the wrist compensator and the observer flow controller
COMPENSATED = {2: "case2_compensated", 4: "case4_compensated"}
Case = Union[int, str]   # a paper case number, or a scenario name
#: what Sec. IV of the paper reports, per case
PAPER = {
    1: "hits the surface (error beyond -0.4 mm)",
    2: "hits the surface",
    3: "closest to desired; about 10 % of the stand-off (-0.04 mm) into the surface",
    4: "hits the surface",
}
CENTRE_HALF = 10e-3    # m, half side of the centre square (path default, not printed in III, IV)
FAR = 20e-3            # m, "far from the centre": more than this from the raster centre


DISCUSSION = """## What agrees and what does not

* **Stiff below compliant** holds in every measure (tested in `tests/endo_am/test_paper_cases.py`):
  the same torque deflects K = 0.003 N m/rad 83 times more than K = 0.249 N m/rad.
* **Compliant cases hit the surface** (II and IV), as the paper reports.
* **Case I does not hit the surface here**: its worst stand-off error is a few per cent of
  the stand-off, close to what the paper reports for case III. The torque the paper's own
  formula gives with Table III pressures is small: 4 R^2 L P ~ 10 mN m at P_2 ~ 230 kPa,
  R = 1.15 mm, L = 8 mm, times a bracket of -0.08 at theta = 1.3 rad, about 1 mN m, which
  deflects the stiff wrist by 3 to 5 mrad. Making case I reach -0.4 mm would need a channel
  pressure or bent length about 15 times larger than any reading of Table III gives; we
  chose not to fit the unknowns to the paper's plot.
* **Pulsed below constant** holds (tested) but the gain is modest: with Q_in >= 0 the
  capacitances of the instrument discharge with the circuit's ~10 s time constant, while
  a pass through the 20 mm centre square takes 2 s, so P_2 there falls by ~10 % only
  (Fig. 4 of case III/IV). With `flow_controller.allow_retraction=true` the controller
  sucks back and P_2 in the square falls much further (mean ~140 kPa instead of ~210).
* **theta8 ~1.3 rad at the centre** holds; **~0.2 rad far from it** holds only on the side
  nearest the RCM: with a fixed RCM the total wrist bend grows with the distance from the
  point under the RCM, so it cannot peak at the centre of the raster
  (`docs/arm-kinematics-and-path.md`). The largest bends, and so the largest errors, are
  on the far edge, outside the unprinted square, which also limits what pulsing can gain.
* Errors depend on the communication step (the arm-coupling loop is an algebraic loop
  across two FMUs): `docs/step-size-sweep.md`.
"""


def case_metrics(c: Dict[str, np.ndarray]) -> Dict[str, float]:
    """The paper's Sec. IV figures from a run's columns (SI in, SI out).

    The raster centre is the middle of the desired path's Y0-Z0 extent (the dome apex).
    """
    y, z = c["path.y_des"], c["path.z_des"]
    dy = y - 0.5 * (y.max() + y.min())
    dz = z - 0.5 * (z.max() + z.min())
    r = np.hypot(dy, dz)
    printing = c["path.Q_ref"] > 0.0
    inside = (np.abs(dy) < CENTRE_HALF) & (np.abs(dz) < CENTRE_HALF)
    far = r > FAR
    e = standoff_error(c)
    theta8 = c["arm.theta8"]
    return {
        "theta8_centre": float(theta8[np.argmin(r)]),
        "theta8_far_min": float(theta8[far].min()),
        "theta8_far_max": float(theta8[far].max()),
        "standoff_min": float(e.min()),
        "standoff_max": float(e.max()),
        "standoff_rms": float(np.sqrt(np.mean(e ** 2))),
        "standoff_rms_centre": float(np.sqrt(np.mean(e[inside] ** 2))),
        "standoff_min_printing": float(e[printing].min()) if printing.any() else float("nan"),
        "hits_surface": bool(e.min() < -STANDOFF),
        "orientation_max": float(orientation_error(c).max()),
        "P2_max": float(c["extruder.P_2"].max()),
        "P2_mean_centre": float(c["extruder.P_2"][inside].mean()),
        "tau_dis8_max": float(np.abs(c["coupling.tau_dis8"]).max()),
        "q_out_error_rms": float(np.sqrt(np.mean(flow_error(c) ** 2))),
    }


def scenario_name(case: Case) -> str:
    return f"case{case}" if isinstance(case, int) else case


def base_case(case: Case) -> int:
    return case if isinstance(case, int) else next(k for k, v in COMPENSATED.items() if v == case)


def case_task(case: Case, out: Path, step: Optional[float], *, project: Path = PROJECT,
              fmu_dir: Optional[Path] = None) -> Task:
    """The batch task of one case (N for caseN, or a scenario name): its scenario
    ``project/scenarios/<scenario>.yaml`` run as ``master run`` runs it, with its figures
    and report, into ``out/<scenario>``; fmu_dir: FMUs replacing the scenario's by file name."""
    name = scenario_name(case)
    request = RunRequest(Path(project) / "scenarios" / f"{name}.yaml", step=step, output=out / name,
                         figures=tuple(FIGURES), fmu_dir=fmu_dir)
    return Task(id=name, request=request, algorithm="", keep=True, report={}, figures=FIGURES)


def _folder(case: Case, row: dict) -> Path:
    if row["status"] != "ok":
        raise RuntimeError(f"case {case} failed: {row['reason']}")
    return Path(row["folder"])


def run_cases(cases: Iterable[Case], out: Path, step: Optional[float], jobs: int = 2, log=print,
              **where) -> Dict[Case, Path]:
    """Run the cases as tasks of the batch layer, ``jobs`` at once; case -> output folder;
    where: project, fmu_dir of :func:`case_task`."""
    tasks = {scenario_name(c): (c, case_task(c, out, step, **where)) for c in cases}
    if not tasks:
        return {}
    folders = {}
    with TaskRunner(jobs, log=log, dashboard=False) as runner:
        for task, row in submit(runner, [t for _, t in tasks.values()], label="paper-cases"):
            folders[tasks[task.id][0]] = _folder(tasks[task.id][0], row)
    return {c: folders[c] for c, _ in tasks.values()}


def _row(case: Case, m: Dict[str, float]) -> str:
    mm = 1e3
    flow, k = CASES[base_case(case)]
    label = str(case) if isinstance(case, int) else f"{base_case(case)} + compensation"
    paper = PAPER[case] if isinstance(case, int) else "(not in the paper)"
    return (f"| {label} | {flow} | {k} | {m['theta8_centre']:.2f} | {m['theta8_far_min']:.2f} .. "
            f"{m['theta8_far_max']:.2f} | {m['standoff_min'] * mm:.4f} / {m['standoff_max'] * mm:.4f} | "
            f"{m['standoff_rms'] * mm:.4f} | {m['standoff_rms_centre'] * mm:.4f} | "
            f"{'yes' if m['hits_surface'] else 'no'} | {m['orientation_max']:.4f} | {m['P2_max'] / 1e3:.0f} | "
            f"{m['tau_dis8_max'] * 1e3:.2f} | {m['q_out_error_rms'] * 1e9:.3f} | {paper} |")


def write_results_md(metrics: Dict[Case, Dict[str, float]], path: Path, step: float | None,
                     robustness: List[str] = ()) -> None:
    lines = [
        "# The paper's four cases: what we get",
        "",
        "Made by `master paper-cases`, which runs `scenarios/case1.yaml` .. `case4.yaml` and the compensated "
        "`case2_compensated.yaml`, `case4_compensated.yaml`"
        + (f" at a {step * 1e3:g} ms communication step." if step else
           " with the scenarios' own settings (Gauss-Seidel with the arm first, 1 ms communication step)."),
        "Stand-off error is along X0, actual minus desired (the paper's definition; negative is",
        "into the dome); -0.4 mm puts the nozzle tip in the surface. theta8 is the actual wrist",
        f"angle; 'far' is every point more than {FAR * 1e3:g} mm from the raster centre. Q_out error is",
        "the RMS of Q_out - Q_ref from the end of the 3 s dwell to the path's end",
        "(`master.endo_am.metrics.flow_error`).",
        "",
        "| case | Q_ref | K [N m/rad] | theta8 centre [rad] | theta8 far [rad] | stand-off error min / max [mm] "
        "| RMS [mm] | RMS in centre square [mm] | hits surface | max orientation error [1] | max P_2 [kPa] "
        "| max tau_dis8 [mN m] | Q_out error RMS [mm^3/s] | paper (Sec. IV) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    order = sorted(metrics, key=lambda c: (base_case(c), isinstance(c, str)))
    lines += [_row(case, metrics[case]) for case in order]
    lines += ["", "Paper, all cases: theta8 about 1.3 rad at the path centre and about 0.2 rad far from it;",
              "stiff springs deflect less than compliant; pulsed flow improves on constant flow.", "",
              DISCUSSION, "",
              "Plots: `docs/img/caseN_fig4.png` (flows and pressures, paper Fig. 4) and",
              "`docs/img/caseN_fig5.png` (nozzle path, stand-off and orientation error, paper Fig. 5);",
              "`docs/img/caseN_compensated_fig4.png`, `_fig5.png` the same with the compensator.", "",
              COMPENSATION_DISCUSSION, "", *robustness]
    path.write_text("\n".join(lines))


def _comparison_figures(folders: Dict[Case, Path], img: Path) -> None:
    for case, name in COMPENSATED.items():
        if case in folders and name in folders:
            runs = {f"case {case}": read_results(folders[case] / RESULTS),
                    f"case {case} + compensation": read_results(folders[name] / RESULTS)}
            fig5_comparison(runs, img / f"case{case}_compensation.png",
                            f"Case {'II' if case == 2 else 'IV'}: with and without the wrist compensator")


def run_all(out: Path, docs: Path, step: float | None = None, jobs: int = 2, log=print,
            reuse: bool = False, project: Path = PROJECT, fmu_dir: Optional[Path] = None) -> Dict[Case, Dict[str, float]]:
    """Run the four cases and the compensated ones of ``project`` (``jobs`` at once; with
    ``reuse``, a case whose results.csv is already in ``out`` is not run again), write
    docs/results.md and the figures; returns the metrics per case."""
    cases: List[Case] = [*CASES, *COMPENSATED.values()]
    done = {c: out / scenario_name(c) for c in cases if reuse and (out / scenario_name(c) / RESULTS).exists()}
    ran = run_cases([c for c in cases if c not in done], out, step, jobs, log, project=project, fmu_dir=fmu_dir)
    folders = {c: done[c] if c in done else ran[c] for c in cases}
    metrics = {c: case_metrics(read_results(f / RESULTS)) for c, f in folders.items()}
    img = docs / "img"
    img.mkdir(parents=True, exist_ok=True)
    for case, folder in folders.items():
        for fig in ("fig4", "fig5"):
            if (folder / f"{fig}.png").exists():
                shutil.copy(folder / f"{fig}.png", img / f"{scenario_name(case)}_{fig}.png")
    _comparison_figures(folders, img)
    robustness = robustness_lines([Path(project) / "results" / s for s in ROBUSTNESS_STUDIES], img)
    write_results_md(metrics, docs / "results.md", step, robustness)
    for case, m in metrics.items():
        log(f"{scenario_name(case)}: " + ", ".join(f"{k} = {v:.6g}" for k, v in m.items()))
    log(f"wrote {docs / 'results.md'}")
    return metrics
