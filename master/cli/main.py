"""``master``: the commands, listed once.

    master run SCENARIO|FMU [--step H] [--stop T] [--start T0] [--algorithm NAME]
                            [--set unit.var=value ...] [--out DIR] [--no-plots] [--quiet]
    master validate FMU|SCENARIO|SSP ... [--strict]
    master info SCENARIO|FMU
    master build [--force] [--out DIR] [UNIT ...]
    master --version
    master reference SCENARIO ...      master sweep SCENARIO --steps ...
    master study STUDY.yaml [--workers N] [--scheduler ADDRESS] [--resume]
    master export-ssp SCENARIO -o FILE master paper-cases ...
    master export-fmu SCENARIO -o FILE [--fmi 3] [--input/--output/--parameter PATTERN ...]

Exit codes: see :mod:`master.cli.common`.
"""
from __future__ import annotations

import argparse
import importlib.metadata
import signal
import sys
import threading
from typing import List, Optional

from master.cli import build, export_fmu, export_ssp, info, paper_cases, reference, run, study, sweep, validate
from master.cli.common import EXIT_HELP, EXIT_INTERRUPTED, EXIT_OK, EXIT_SIGTERM, err

#: the distribution that installs the master command
DISTRIBUTION = "endo-am-cosim"
COMMANDS = (run, validate, info, build, reference, sweep, study, export_ssp, export_fmu, paper_cases)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="master", description="FMI 2.0 and 3.0 co-simulation master (fmpy based)",
                                     epilog=EXIT_HELP)
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        p = sub.add_parser(command.NAME, help=command.HELP)
        command.add_arguments(p)
        p.set_defaults(handler=command.handle)
    return parser


def _version() -> str:
    """The installed distribution's version (pyproject.toml)."""
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return "unknown (not installed)"


def _interruptible(received: List[int]) -> dict:
    """Ctrl-C and SIGTERM raise KeyboardInterrupt (the signal noted in ``received``), even
    when the process was started with them ignored (a shell's background job ignores
    SIGINT), so every command keeps what it finished; a run installs its own handlers on
    top. Returns the previous handlers."""
    def handler(signum, _frame):
        received.append(signum)
        raise KeyboardInterrupt
    return {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 on bad usage, 0 for --help
        return int(exc.code or 0)
    received: List[int] = []
    previous = _interruptible(received) if threading.current_thread() is threading.main_thread() else {}
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        err("interrupted")
        return EXIT_SIGTERM if received and received[-1] == signal.SIGTERM else EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return EXIT_OK
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


if __name__ == "__main__":
    sys.exit(main())
