"""``master build [--force] [UNIT ...]``: (re)build our units' FMUs into fmus/ (= python -m units.build)."""
from __future__ import annotations

from master.cli.common import EXIT_USAGE, err
from units import build

NAME = "build"
HELP = "build our units' FMUs into fmus/ (python -m units.build)"


def add_arguments(p) -> None:
    p.add_argument("units", nargs="*", help="units to build (default: all)")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")


def handle(args) -> int:
    argv = list(args.units) + (["--force"] if args.force else [])
    try:
        return build.main(argv)
    except SystemExit as exc:  # unknown unit names
        if isinstance(exc.code, str):
            err(exc.code)
            return EXIT_USAGE
        return int(exc.code or 0)
