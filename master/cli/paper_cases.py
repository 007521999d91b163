"""``master paper-cases``: run the paper's four cases, write docs/results.md and the figures."""
from __future__ import annotations

from pathlib import Path

from master.cli.common import EXIT_FMU, EXIT_OK, err
from master.endo_am.paper_cases import PROJECT, run_all

NAME = "paper-cases"
HELP = "run the paper's four cases and the compensated ones and write docs/results.md with their figures"


def add_arguments(p) -> None:
    p.add_argument("--step", type=float, default=None, help="communication step [s] (default: the scenarios')")
    p.add_argument("--jobs", type=int, default=2, help="cases run at once (default 2)")
    p.add_argument("--out", type=Path, default=PROJECT / "results" / "paper", help="run folders")
    p.add_argument("--docs", type=Path, default=PROJECT / "docs", help="where results.md and img/ go")
    p.add_argument("--reuse", action="store_true",
                   help="do not rerun a case whose results.csv is already in --out (rewrite the docs only)")


def handle(args) -> int:
    try:
        run_all(args.out, args.docs, args.step, args.jobs, reuse=args.reuse)
    except RuntimeError as exc:  # a case failed; its stderr is in the message
        err(str(exc))
        return EXIT_FMU
    return EXIT_OK
