"""The ``master`` command.

    master run SCENARIO [--step H] [--stop T] [--start T0] [--algorithm NAME]
                        [--set unit.var=value ...] [--out DIR] [--no-plots] [--quiet]
    master info SCENARIO|FMU
    master build [--force] [UNIT ...]

Exit codes (stable, for scripts):
    0   run finished (or info/build succeeded)
    2   bad scenario, FMU file or command-line usage (nothing was run)
    3   an FMU failed during the run (results up to the failure are written)
    130 interrupted by Ctrl-C (results up to that point are written)

Other subcommands (sweep, reference, export-ssp) live in extension modules
``master/ext_*.py`` (see master/plugins.py) and register themselves in
:data:`SUBCOMMANDS`: name -> (help, add_arguments(parser), handler(args) -> exit code).
:func:`add_run_arguments`, :func:`load_scenario` and :func:`run_scenario` are there for them.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple

EXIT_OK, EXIT_USAGE, EXIT_FMU, EXIT_INTERRUPTED = 0, 2, 3, 130

#: extra subcommands: name -> (help, add_arguments(subparser), handler(args) -> exit code)
SUBCOMMANDS: Dict[str, Tuple[str, Callable, Callable]] = {}


def _err(msg: str) -> None:
    print(msg, file=sys.stderr)


def load_scenario(args):
    """The scenario named by args.scenario with the command-line overrides (may raise ScenarioError)."""
    from master import scenario
    return scenario.load(args.scenario, step=args.step, stop=args.stop, start=args.start,
                         sets=args.set or (), output=args.out, algorithm=args.algorithm)


def run_scenario(sc, quiet: bool = False, plots: bool = True, progress: bool = True, log=print):
    """Run a checked scenario with the standard observers; returns (RunResult, report dict)."""
    from master import execution, observers
    recorder = observers.CsvRecorder(sc.output)
    report = observers.JsonReport(sc.output, recorder)
    obs = [recorder]
    if progress and not quiet:
        obs.append(observers.Progress())
    obs.append(report)
    result = execution.run(sc, obs)
    if plots and sc.plots and recorder.rows_written > 1:
        from master.plots import make_plots
        try:
            made = make_plots(recorder.path, sc.plots, sc.output, title=sc.name)
        except Exception as exc:  # a plotting problem must not hide the run's results
            _err(f"warning: plotting failed: {exc}")
            made = []
        report.data["plots"] = [str(p.name) for p in made]
        if made and not quiet:
            log("plots: " + ", ".join(str(p) for p in made))
        if made:  # rewrite the report with the plot list
            import json
            report.path.write_text(json.dumps(report.data, indent=2, default=str) + "\n")
    return result, report.data


def cmd_run(args) -> int:
    from master.scenario import ScenarioError
    try:
        sc = load_scenario(args)
    except ScenarioError as exc:
        _err(str(exc))
        return EXIT_USAGE
    for w in sc.warnings:
        _err(f"warning: {w}")
    if not args.quiet:
        print(f"running {sc.name}: {sc.n_steps} steps of {sc.step:g} s, {sc.start:g} -> {sc.stop:g} s, "
              f"algorithm {sc.algorithm.name}, {len(sc.units)} units, output {sc.output}")
    result, report = run_scenario(sc, quiet=args.quiet, plots=not args.no_plots)
    rf = report.get("realtime_factor")
    summary = (f"{result.status}: {result.steps_taken}/{sc.n_steps} steps, t = {result.time_reached:.6g} s, "
               f"wall {result.wall_time:.2f} s" + (f", real-time factor {rf:.3g}" if rf else ""))
    if result.status == "ok":
        if not args.quiet:
            print(summary)
            print(f"results: {sc.output / 'results.csv'}  report: {sc.output / 'report.json'}")
        return EXIT_OK
    _err(summary)
    _err(f"error: {result.error.get('message') if result.error else result.status}")
    _err(f"results so far: {sc.output / 'results.csv'}  report: {sc.output / 'report.json'}")
    return EXIT_INTERRUPTED if result.status == "interrupted" else EXIT_FMU


def _variables_table(info, lines: List[str], indent: str = "  "):
    rows = [(v.name, v.causality, v.type, v.unit or "", v.variability, v.start if v.start is not None else "")
            for v in info.variables.values()]
    order = {"parameter": 0, "input": 1, "output": 2}
    rows.sort(key=lambda r: (order.get(r[1], 3), r[0]))
    w = max([len(r[0]) for r in rows] + [4])
    for r in rows:
        lines.append(f"{indent}{r[0]:<{w}}  {r[1]:<11} {r[2]:<8} {r[3]:<10} {r[4]:<10} start={r[5]}")


def _fmu_header(info, lines: List[str], indent: str = "  "):
    lines.append(f"{indent}model {info.model_name} ({info.md.generationTool or 'unknown tool'}), "
                 f"FMI {info.md.fmiVersion} co-simulation, {len(info.variables)} variables")
    lines.append(f"{indent}variable step: {info.variable_step}, default step: {info.default_step}, "
                 f"get/set state: {info.can_get_set_state}")


def cmd_info(args) -> int:
    from master.fmi import FmiLoadError, FmuInfo
    from master.scenario import ScenarioError, load
    path = Path(args.target)
    lines: List[str] = []
    if path.suffix.lower() == ".fmu":
        try:
            info = FmuInfo(path)
        except FmiLoadError as exc:
            _err(str(exc))
            return EXIT_USAGE
        lines.append(f"FMU {path}")
        _fmu_header(info, lines)
        _variables_table(info, lines)
        print("\n".join(lines))
        return EXIT_OK
    try:
        sc = load(path)
    except ScenarioError as exc:
        _err(str(exc))
        return EXIT_USAGE
    lines.append(f"scenario {sc.name} ({sc.source})" + (f": {sc.description}" if sc.description else ""))
    lines.append(f"time {sc.start:g} -> {sc.stop:g} s, step {sc.step:g} s ({sc.n_steps} steps); "
                 f"algorithm {sc.algorithm.name} {dict(sc.algorithm.options) or ''}")
    lines.append(f"recording {len(sc.recording.variables)} variables every {sc.recording.interval} step(s) "
                 f"-> {sc.output}")
    for spec in sc.units:
        info = sc.infos[spec.name]
        lines.append(f"unit {spec.name}: {spec.fmu}")
        _fmu_header(info, lines)
        if spec.parameters:
            lines.append(f"  parameters: {dict(spec.parameters)}")
        if spec.start:
            lines.append(f"  start: {dict(spec.start)}")
        _variables_table(info, lines, "    ")
    lines.append(f"connections ({len(sc.connections)}):")
    for c in sc.connections:
        conv = f"   (x {c.scale:g} + {c.offset:g})" if c.converts else ""
        lines.append(f"  {c}{conv}")
    for w in sc.warnings:
        lines.append(f"warning: {w}")
    print("\n".join(lines))
    return EXIT_OK


def cmd_build(args) -> int:
    from units import build
    argv = list(args.units) + (["--force"] if args.force else [])
    try:
        return build.main(argv)
    except SystemExit as exc:  # unknown unit names
        if isinstance(exc.code, str):
            _err(exc.code)
            return EXIT_USAGE
        return int(exc.code or 0)


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The scenario + override options shared by run and the commands built on it."""
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--step", type=float, help="communication step [s] (overrides the file)")
    p.add_argument("--stop", type=float, help="stop time [s]")
    p.add_argument("--start", type=float, help="start time [s]")
    p.add_argument("--algorithm", help="master algorithm (jacobi, gauss-seidel, ...)")
    p.add_argument("--set", action="append", metavar="UNIT.VAR=VALUE",
                   help="parameter or start value override (repeatable), FMU units (SI)")
    p.add_argument("--out", type=Path, help="output folder (relative to the current directory)")


def build_parser() -> argparse.ArgumentParser:
    from master.plugins import load_plugins
    load_plugins()  # master/ext_*.py may add SUBCOMMANDS
    parser = argparse.ArgumentParser(prog="master", description="FMI 2.0 co-simulation master (fmpy based)",
                                     epilog="exit codes: 0 ok, 2 bad scenario/usage, 3 FMU error, 130 interrupted")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a scenario")
    add_run_arguments(p)
    p.add_argument("--no-plots", action="store_true", help="do not draw the scenario's plots")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress output")
    p.set_defaults(handler=cmd_run)
    p = sub.add_parser("info", help="list units, variables (causality, unit) and connections")
    p.add_argument("target", help="scenario YAML file or FMU file")
    p.set_defaults(handler=cmd_info)
    p = sub.add_parser("build", help="build our units' FMUs into fmus/ (python -m units.build)")
    p.add_argument("units", nargs="*", help="units to build (default: all)")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.set_defaults(handler=cmd_build)
    # -- study (issue 5) and exchange (issue 6) subcommands
    from master import reference as _reference, ssp as _ssp, sweep as _sweep
    _reference.register_cli()
    _sweep.register_cli()
    SUBCOMMANDS.setdefault("export-ssp", ("write a scenario as an SSP 1.0 archive (FMUs, connections, parameters)",
                                          _ssp.add_export_arguments, _ssp.cmd_export_ssp))
    for name, (help_, add_args, handler) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_)
        add_args(p)
        p.set_defaults(handler=handler)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 on bad usage, 0 for --help
        return int(exc.code or 0)
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        _err("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
