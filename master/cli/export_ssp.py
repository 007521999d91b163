"""``master export-ssp SCENARIO -o system.ssp``: write a scenario as an SSP 1.0 archive."""
from __future__ import annotations

from pathlib import Path

from master.cli.common import EXIT_OK, EXIT_USAGE, add_run_arguments, err, load_scenario
from master.engine.scenario import ScenarioError
from master.engine.ssp import SspError, export_ssp

NAME = "export-ssp"
HELP = "write a scenario as an SSP 1.0 archive (FMUs, connections, parameters)"


def add_arguments(p) -> None:
    add_run_arguments(p)
    p.add_argument("-o", "--output", type=Path, required=True, help="SSP archive to write (.ssp)")


def handle(args) -> int:
    try:
        sc = load_scenario(args)
        path = export_ssp(sc, args.output)
    except (ScenarioError, SspError, OSError) as exc:
        err(str(exc))
        return EXIT_USAGE
    print(f"wrote {path} ({len(sc.units)} units, {len(sc.connections)} connections)")
    return EXIT_OK
