"""``master info SCENARIO|FMU``: units, variables (causality, type, unit) and connections."""
from __future__ import annotations

from pathlib import Path
from typing import List

from master.cli.common import EXIT_OK, EXIT_USAGE, FIGURES, err
from master.engine import loading
from master.engine.fmi import FmiLoadError, FmuInfo
from master.engine.scenario import LoadOptions, ScenarioError

NAME = "info"
HELP = "list units, variables (causality, unit) and connections"


def add_arguments(p) -> None:
    p.add_argument("target", help="scenario file (YAML or SSP) or FMU file")
    p.add_argument("--strict", action="store_true",
                   help="refuse an SSP archive that breaks the SSP 1.0 schemas (default: warn)")


def _variables_table(info, lines: List[str], indent: str = "  "):
    rows = [(v.name, v.causality, v.type, v.unit or "", v.variability, v.start if v.start is not None else "")
            for v in info.variables.values()]
    order = {"parameter": 0, "input": 1, "output": 2}
    rows.sort(key=lambda r: (order.get(r[1], 3), r[0]))
    w = max([len(r[0]) for r in rows] + [4])
    for r in rows:
        lines.append(f"{indent}{r[0]:<{w}}  {r[1]:<11} {r[2]:<8} {r[3]:<10} {r[4]:<10} start={r[5]}")


def _fmu_header(info, lines: List[str], indent: str = "  "):
    lines.append(f"{indent}model {info.model_name} ({info.md.generationTool or 'unknown tool'}), "
                 f"FMI {info.md.fmiVersion} co-simulation, {len(info.variables)} variables")
    lines.append(f"{indent}variable step: {info.variable_step}, default step: {info.default_step}, "
                 f"get/set state: {info.can_get_set_state}")


def handle(args) -> int:
    path = Path(args.target)
    lines: List[str] = []
    if path.suffix.lower() == ".fmu":
        try:
            info = FmuInfo(path)
        except FmiLoadError as exc:
            err(str(exc))
            return EXIT_USAGE
        lines.append(f"FMU {path}")
        _fmu_header(info, lines)
        _variables_table(info, lines)
        print("\n".join(lines))
        return EXIT_OK
    try:
        sc = loading.load(path, LoadOptions(figures=tuple(FIGURES), strict=args.strict))
    except ScenarioError as exc:
        err(str(exc))
        return EXIT_USAGE
    lines.append(f"scenario {sc.name} ({sc.source})" + (f": {sc.description}" if sc.description else ""))
    lines.append(f"time {sc.start:g} -> {sc.stop:g} s, step {sc.step:g} s ({sc.n_steps} steps); "
                 f"algorithm {sc.algorithm.name} {dict(sc.algorithm.options) or ''}")
    lines.append(f"recording {len(sc.recording.variables)} variables every {sc.recording.interval} step(s) "
                 f"-> {sc.output}")
    for spec in sc.units:
        info = sc.infos[spec.name]
        lines.append(f"unit {spec.name}: {spec.fmu}")
        _fmu_header(info, lines)
        if spec.parameters:
            lines.append(f"  parameters: {dict(spec.parameters)}")
        if spec.start:
            lines.append(f"  start: {dict(spec.start)}")
        _variables_table(info, lines, "    ")
    lines.append(f"connections ({len(sc.connections)}):")
    for c in sc.connections:
        conv = f"   (x {c.scale:g} + {c.offset:g})" if c.converts else ""
        lines.append(f"  {c}{conv}")
    for w in sc.warnings:
        lines.append(f"warning: {w}")
    print("\n".join(lines))
    return EXIT_OK
