"""``master build [--force] [--out DIR] [UNIT ...]``: (re)build the Endo AM units' FMUs.

The composition of the FMU kit (:mod:`fmukit.build`) with the units' catalogue
(:data:`units.catalogue.CATALOGUE`). Default output folder: in a checkout, its ``fmus/``
(where the scenarios' ``../fmus/`` point); anywhere else (an installed package),
``./fmus`` of the current folder.
"""
from __future__ import annotations

from pathlib import Path

from fmukit import build
from master.cli.common import EXIT_USAGE, err
from units.catalogue import CATALOGUE

NAME = "build"
HELP = "build the Endo AM units' FMUs (Python and C) into fmus/ or --out DIR"


def default_out_dir() -> Path:
    """The checkout's fmus/ if the units are imported from a checkout, else ./fmus."""
    checkout = CATALOGUE.source_dir.parent
    if (checkout / "pyproject.toml").is_file() and (checkout / "scenarios").is_dir():
        return checkout / "fmus"
    return Path.cwd() / "fmus"


def add_arguments(p) -> None:
    p.add_argument("units", nargs="*", help=f"units to build (default all: {', '.join(CATALOGUE.units)})")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: the checkout's fmus/, or ./fmus outside a checkout)")


def handle(args) -> int:
    try:
        build.build(CATALOGUE, args.out or default_out_dir(), args.units, args.force)
    except build.UnknownUnit as exc:
        err(str(exc))
        return EXIT_USAGE
    return 0
