"""``master export-fmu SCENARIO -o system.fmu``: write a scenario as one co-simulation FMU
(FMI 2.0, or 3.0 with ``--fmi 3``) whose master is the compiled core (docs/exchange.md)."""
from __future__ import annotations

from pathlib import Path

from master.cli.common import EXIT_OK, EXIT_USAGE, add_run_arguments, err, load_scenario
from master.engine.export import ExportError, ExportOptions, export_fmu
from master.engine.export.build import BuildError
from master.engine.scenario import ScenarioError

NAME = "export-fmu"
HELP = "write a scenario as one FMI 2.0 / 3.0 co-simulation FMU (the embedded FMUs, the compiled core as master)"


def add_arguments(p) -> None:
    add_run_arguments(p)
    p.add_argument("-o", dest="fmu", type=Path, required=True, metavar="FILE", help="FMU to write (.fmu)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of the FMU (default 2)")
    for kind, default in (("input", "the unconnected inputs"), ("output", "the recorded outputs"),
                          ("parameter", "the parameters the scenario sets")):
        p.add_argument(f"--{kind}", action="append", metavar="PATTERN", dest=f"{kind}s",
                       help=f"expose the {kind}s matching unit.variable PATTERN (glob; repeatable); default: {default}")


def handle(args) -> int:
    options = ExportOptions(fmi=args.fmi, inputs=_tuple(args.inputs), outputs=_tuple(args.outputs),
                            parameters=_tuple(args.parameters))
    try:
        sc = load_scenario(args)
        done = export_fmu(sc, args.fmu, options)
    except (ScenarioError, ExportError, BuildError, OSError) as exc:
        err(str(exc))
        return EXIT_USAGE
    counts = {c: sum(e.causality == c for e in done.plan.exposed) for c in ("input", "output", "parameter")}
    print(f"wrote {done.path} (FMI {args.fmi}.0 co-simulation, {len(done.plan.units)} embedded units, "
          f"{counts['input']} inputs, {counts['output']} outputs, {counts['parameter']} parameters; "
          f"binaries: {', '.join(done.platforms)}; step {sc.step:g} s inside)")
    missing = [p for p in ("linux64", "win64") if p not in done.platforms]
    if missing:
        err(f"note: no {', '.join(missing)} binary (an embedded FMU lacks one, or its compiler is not installed)")
    return EXIT_OK


def _tuple(values):
    return tuple(values) if values else None
