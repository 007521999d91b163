"""``master run SCENARIO``: run a scenario with the standard observers (CSV, plots, report,
progress)."""
from __future__ import annotations

import dataclasses

from master.cli.common import (EXIT_FMU, EXIT_INTERRUPTED, EXIT_OK, EXIT_SIGTERM, EXIT_USAGE, FIGURES,
                               add_run_arguments, err, load_scenario)
from master.engine import execution, observers, separate, supervision
from master.engine.outcome import RunStatus
from master.engine.results import REPORT, RESULTS, OutputUnavailable, output_lock
from master.engine.scenario import ScenarioError

NAME = "run"
HELP = "run a scenario, or a single FMU with its DefaultExperiment"


def add_arguments(p) -> None:
    add_run_arguments(p)
    p.add_argument("--no-plots", action="store_true", help="do not draw the scenario's plots")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress output")
    p.add_argument("--loop", choices=("compiled", "python"),
                   help="the stepping loop: compiled (the compiled core where it can run the scenario; the "
                        "default) or python (overrides the scenario's loop); report.json says which ran and why")
    add_supervision_arguments(p)


def add_supervision_arguments(p) -> None:
    p.add_argument("--in-process", action="store_true",
                   help="step the FMUs in this process, unsupervised (a crashing FMU then ends the command "
                        "without a report)")
    p.add_argument("--call-timeout", type=float, metavar="SECONDS",
                   help="kill the stepping process, or the host of an out-of-process unit, when one FMU call "
                        "takes longer (exit 3, results kept)")
    p.add_argument("--separate", action="store_true",
                   help="every FMI 2.0 FMU unit in a host process of its own (as `process: separate` on each)")


def separated(sc, every: bool):
    """The scenario with every FMI 2.0 FMU unit out of process when ``every``."""
    if not every:
        return sc
    units = tuple(dataclasses.replace(u, process="separate")
                  if u.table is None and getattr(sc.infos[u.name], "fmi_major", None) == 2 else u for u in sc.units)
    return dataclasses.replace(sc, units=units)


def run_scenario(sc, quiet: bool = False, plots: bool = True, progress: bool = True):
    """Run a checked scenario with the standard observers; returns (RunResult, Plotter)."""
    recorder = observers.CsvRecorder(sc.output)
    plotter = observers.Plotter(recorder, FIGURES, names=None if plots else ())
    obs = [recorder]
    if progress and not quiet:
        obs.append(observers.Progress())
    obs += [plotter, observers.JsonReport(sc.output, recorder, plotter=plotter)]
    return execution.run(sc, obs), plotter


def handle(args) -> int:
    try:
        sc = load_scenario(args)
    except ScenarioError as exc:
        err(str(exc))
        return EXIT_USAGE
    if args.call_timeout is not None and not args.call_timeout > 0:
        err(f"--call-timeout: must be a positive number of seconds, got {args.call_timeout:g}")
        return EXIT_USAGE
    sc = separated(sc, args.separate)
    if args.loop is not None:
        sc = dataclasses.replace(sc, loop=args.loop)
    separate.CALL_TIMEOUT[0] = args.call_timeout
    for w in sc.warnings:
        err(f"warning: {w}")
    if not args.quiet:
        print(f"running {sc.name}: {sc.n_steps} steps of {sc.step:g} s, {sc.start:g} -> {sc.stop:g} s, "
              f"algorithm {sc.algorithm.name}, {len(sc.units)} units, output {sc.output}")
    try:
        with output_lock(sc.output):
            if args.in_process or not supervision.AVAILABLE:
                return _run_here(sc, args)
            end = supervision.supervise(lambda: _run_here(sc, args), sc,
                                        supervision.SupervisionOptions(call_timeout=args.call_timeout))
    except OutputUnavailable as exc:
        err(str(exc))
        return EXIT_USAGE
    if end.result is None:
        return end.exit_code
    err(f"error: {end.result.message}")
    err(f"report: {sc.output / REPORT}")
    return EXIT_FMU


def _run_here(sc, args) -> int:
    """The run and its summary in this process; the exit code."""
    result, plotter = run_scenario(sc, quiet=args.quiet, plots=not args.no_plots)
    for w in result.warnings[len(sc.warnings):]:  # what the run found (the scenario's are printed above)
        err(f"warning: {w}")
    if plotter.error:
        err(f"warning: {plotter.error}")
    if plotter.made and not args.quiet:
        print("plots: " + ", ".join(str(p) for p in plotter.made))
    rf = result.realtime_factor
    summary = (f"{result.status}: {result.steps_taken}/{sc.n_steps} steps, t = {result.time_reached:.6g} s, "
               f"wall {result.wall_time:.2f} s" + (f", real-time factor {rf:.3g}" if rf else ""))
    if result.status in (RunStatus.OK, RunStatus.UNIT_ENDED):  # a unit may end the run, as FMI 2.0 allows
        if not args.quiet:
            print(summary)
            if result.status is RunStatus.UNIT_ENDED:
                print(result.message)
            print(f"results: {sc.output / RESULTS}  report: {sc.output / REPORT}")
        return EXIT_OK
    err(summary)
    err(f"error: {result.message}")
    err(what_exists(sc, plotter.recorder, result))
    if result.status is RunStatus.INTERRUPTED:
        return EXIT_SIGTERM if result.failure.signal == "SIGTERM" else EXIT_INTERRUPTED
    return EXIT_FMU


def what_exists(sc, recorder, result) -> str:
    """What a failed or interrupted run left in its output folder, as it is on disk."""
    results, report = sc.output / RESULTS, sc.output / REPORT
    parts = []
    if results.exists() and recorder.rows_written:
        parts.append(f"results so far: {results} ({recorder.rows_written} rows, t = {sc.start:g} .. "
                     f"{recorder.last_time:.6g} s)")
    elif results.exists():
        parts.append(f"no results rows: the run failed before its first recorded point ({results} has the header only)")
    else:
        phase = (result.failure.phase if result.failure else None) or "start"
        parts.append(f"no results were written (the run failed before recording started, at {phase})")
    parts.append(f"report: {report}" if report.exists() else "no report was written")
    return "; ".join(parts)
