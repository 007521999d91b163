"""What the commands share: exit codes, the scenario arguments, the figures a run can draw."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from master.endo_am.figures import FIGURES
from master.engine import loading
from master.engine.scenario import LoadOptions, single

#: exit codes (stable, for scripts)
EXIT_OK, EXIT_USAGE, EXIT_FMU, EXIT_INTERRUPTED, EXIT_SIGTERM = 0, 2, 3, 130, 143
EXIT_HELP = ("exit codes: 0 ok, 2 bad scenario/usage (nothing was run), 3 an FMU failed "
             "(results up to the failure are written), 130 interrupted by Ctrl-C, 143 stopped by SIGTERM "
             "(results kept)")


def err(msg: str) -> None:
    print(msg, file=sys.stderr)


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The scenario and its overrides, shared by run and the commands built on it."""
    p.add_argument("scenario", type=Path, help="scenario file (YAML, or SSP 1.0 .ssp), or one FMU (.fmu) run "
                                               "with its DefaultExperiment and its inputs at their start values")
    p.add_argument("--step", type=float, help="communication step [s] (overrides the file)")
    p.add_argument("--stop", type=float, help="stop time [s]")
    p.add_argument("--start", type=float, help="start time [s]")
    p.add_argument("--algorithm", help="master algorithm (jacobi, gauss-seidel, ...)")
    p.add_argument("--set", action="append", metavar="UNIT.VAR=VALUE",
                   help="parameter or start value override (repeatable), FMU units (SI)")
    p.add_argument("--out", type=Path, help="output folder (relative to the current directory)")
    p.add_argument("--strict", action="store_true",
                   help="refuse an SSP archive that breaks the SSP 1.0 schemas (default: warn)")


def load_options(args) -> LoadOptions:
    """The LoadOptions of the arguments added by :func:`add_run_arguments`."""
    return LoadOptions(step=args.step, stop=args.stop, start=getattr(args, "start", None), sets=args.set or (),
                       output=getattr(args, "out", None), algorithm=getattr(args, "algorithm", None),
                       figures=tuple(FIGURES), strict=getattr(args, "strict", False))


def load_scenario(args):
    """The scenario named by args.scenario (a scenario file, or a single FMU) with the
    command-line overrides (may raise ScenarioError)."""
    if single.is_fmu(args.scenario):
        return single.load(args.scenario, load_options(args))
    return loading.load(args.scenario, load_options(args))
