"""``master paper-cases``: run the paper's four cases, write docs/results.md and the figures."""
from __future__ import annotations

from pathlib import Path

from master.cli.common import EXIT_FMU, EXIT_OK, EXIT_USAGE, err
from master.endo_am.paper_cases import PROJECT, run_all

NAME = "paper-cases"
HELP = "run the paper's four cases and the compensated ones and write docs/results.md with their figures"


def add_arguments(p) -> None:
    p.add_argument("--step", type=float, default=None, help="communication step [s] (default: the scenarios')")
    p.add_argument("--jobs", type=int, default=2, help="cases run at once (default 2)")
    p.add_argument("--project", type=Path, default=PROJECT,
                   help="folder with scenarios/ (and results/ of the robustness studies); default: the "
                        f"checkout the package runs from, else the current folder ({PROJECT})")
    p.add_argument("--fmu-dir", type=Path, help="FMUs replacing the scenarios' of the same file name")
    p.add_argument("--out", type=Path, help="run folders (default: PROJECT/results/paper)")
    p.add_argument("--docs", type=Path, help="where results.md and img/ go (default: PROJECT/docs)")
    p.add_argument("--reuse", action="store_true",
                   help="do not rerun a case whose results.csv is already in --out (rewrite the docs only)")


def handle(args) -> int:
    try:
        if not (args.project / "scenarios").is_dir():
            err(f"--project {args.project}: no scenarios/ folder (the paper cases are scenarios/case1.yaml ...)")
            return EXIT_USAGE
        run_all(args.out or args.project / "results" / "paper", args.docs or args.project / "docs", args.step,
                args.jobs, reuse=args.reuse, project=args.project, fmu_dir=args.fmu_dir)
    except RuntimeError as exc:  # a case failed; its stderr is in the message
        err(str(exc))
        return EXIT_FMU
    return EXIT_OK
