"""``master reference SCENARIO``: the monolithic scipy reference of an Endo AM scenario (no FMI)."""
from __future__ import annotations

from pathlib import Path

from master.cli.common import (EXIT_FMU, EXIT_OK, EXIT_USAGE, add_fmu_dir_argument, add_set_argument, err,
                               run_request)
from master.endo_am.reference import MonolithicReferenceError, ReferenceOptions, reference
from master.engine import loading
from master.engine.scenario import ScenarioError

NAME = "reference"
HELP = "monolithic scipy reference of a scenario (no FMI)"


def add_arguments(p) -> None:
    p.add_argument("scenario", type=Path, help="scenario file (YAML or SSP)")
    p.add_argument("--stop", type=float, help="stop time [s]")
    p.add_argument("--step", type=float, help="communication step of the scenario [s] (sets the output grid)")
    add_set_argument(p)
    add_fmu_dir_argument(p)
    p.add_argument("--out", type=Path, help="output folder (default: the scenario's output + '_reference')")
    p.add_argument("--every", type=int, default=1, help="record every N-th recorded communication point")
    p.add_argument("--rtol", type=float, default=ReferenceOptions.rtol, help="solve_ivp rtol")
    p.add_argument("--method", default=ReferenceOptions.method, help="solve_ivp method (LSODA, Radau, ...)")


def handle(args) -> int:
    try:
        sc = loading.load(run_request(args).but(output=None))
        opts = ReferenceOptions(rtol=args.rtol, method=args.method, every=args.every)
    except (ScenarioError, ValueError) as exc:
        err(str(exc))
        return EXIT_USAGE
    try:
        info = reference(sc, args.out, opts)
    except MonolithicReferenceError as exc:
        err(f"error: {exc}")
        return EXIT_FMU
    print(f"reference of {sc.name}: {info['rows']} rows, wall {info['wall_time']:.1f} s, "
          f"max wrist loop gain |dtau/dtheta|/K = {info['max_wrist_loop_gain']:.3g}; results: {info['results']}")
    return EXIT_OK
