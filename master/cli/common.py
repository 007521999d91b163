"""What the commands share: exit codes, the scenario arguments and their run request, the
figures a run can draw."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from master.endo_am.figures import FIGURES
from master.engine import loading
from master.engine.request import RunRequest, parse_algorithm, parse_set

#: exit codes (stable, for scripts)
EXIT_OK, EXIT_USAGE, EXIT_FMU, EXIT_INTERRUPTED, EXIT_SIGTERM = 0, 2, 3, 130, 143
EXIT_HELP = ("exit codes: 0 ok, 2 bad scenario/usage (nothing was run), 3 an FMU failed or the results "
             "could not be written (results up to the failure are written; a study: a run failed), "
             "130 interrupted by Ctrl-C, 143 stopped by SIGTERM (results kept)")


def err(msg: str) -> None:
    print(msg, file=sys.stderr)


def set_argument(text: str):
    """``--set unit.var=value`` read once into a typed value (argparse: exit 2 when malformed)."""
    try:
        return parse_set(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def algorithm_argument(text: str):
    """argparse type of --algorithm: (name, options) of ``name:key=value;key=value``."""
    try:
        return parse_algorithm(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_set_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", type=set_argument, metavar="UNIT.VAR=VALUE",
                   help="parameter or start value override (repeatable), FMU units (SI)")


def add_fmu_dir_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fmu-dir", type=Path, metavar="DIR",
                   help="take every unit whose FMU file name is in DIR from there")


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The scenario and its overrides, shared by run and the commands built on it."""
    p.add_argument("scenario", type=Path, help="scenario file (YAML, or SSP 1.0 .ssp), or one FMU (.fmu) run "
                                               "with its DefaultExperiment and its inputs at their start values")
    p.add_argument("--step", type=float, help="communication step [s] (overrides the file)")
    p.add_argument("--stop", type=float, help="stop time [s]")
    p.add_argument("--start", type=float, help="start time [s]")
    p.add_argument("--algorithm", type=algorithm_argument, help="master algorithm (jacobi, gauss-seidel, ...), with options as "
                                       "name:key=value;key=value (e.g. jacobi:propagate=false)")
    add_set_argument(p)
    add_fmu_dir_argument(p)
    p.add_argument("--out", type=Path, help="output folder (relative to the current directory)")
    p.add_argument("--strict", action="store_true",
                   help="refuse an SSP archive that breaks the SSP 1.0 schemas (default: warn)")


def run_request(args, source=None) -> RunRequest:
    """The run request of the arguments added by :func:`add_run_arguments` (or some of them)."""
    algorithm, options = getattr(args, "algorithm", None) or (None, None)
    return RunRequest(source=Path(source if source is not None else args.scenario), sets=tuple(getattr(args, "set", None) or ()),
                      step=getattr(args, "step", None), stop=getattr(args, "stop", None),
                      start=getattr(args, "start", None), algorithm=algorithm, algorithm_options=options or None,
                      fmu_dir=getattr(args, "fmu_dir", None), output=getattr(args, "out", None),
                      strict=getattr(args, "strict", False), figures=tuple(FIGURES))


def load_scenario(args):
    """The scenario named by args.scenario (a scenario file, or a single FMU) with the
    command-line overrides (may raise ScenarioError)."""
    return loading.load(run_request(args))
