"""What an exported FMU holds, decided from a checked scenario before anything is written:
the refusals (naming the unit), the exposed variables, the exchange banks' layout, the
initialisation order and the Jacobi propagation plan.

Everything here is pure: a :class:`master.engine.scenario.Scenario` in, a
:class:`ContainerPlan` out. :mod:`.config` writes the plan as the container's
configuration text, :mod:`.description` as its modelDescription.xml.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

from master.engine.algorithms.propagation import Plan, plan as propagation_plan
from master.engine.fmi import FmuInfo, Variable
from master.engine.graph import dependency_order
from master.engine.patterns import hint, select
from master.engine.scenario import Scenario
from master.engine.ssp.export import file_stems
from master.engine.supervision import PYTHONFMU_MARK
from master.engine.tables import TableInfo

#: the algorithms the container runs (its core's fixed-step patterns)
ALGORITHMS = ("jacobi", "gauss-seidel")
#: the value kinds of the banks, and the FMI types of each FMI version that map to them
KINDS = ("real", "int", "bool")
KIND_OF = {2: {"Real": "real", "Integer": "int", "Enumeration": "int", "Boolean": "bool", "String": "string"},
           3: {"Float64": "real", "Int32": "int", "Boolean": "bool", "String": "string"}}
#: binaries/ folder of an embedded FMU per FMI version and container platform
PLATFORM_DIRS = {"linux64": {2: "linux64", 3: "x86_64-linux"}, "win64": {2: "win64", 3: "x86_64-windows"}}


class ExportError(ValueError):
    """The scenario cannot be exported as one FMU; every reason, one per line."""

    def __init__(self, problems: Sequence[str]):
        self.problems = list(problems)
        super().__init__("cannot export the scenario as one FMU:\n" + "\n".join(f"  - {p}" for p in self.problems))


@dataclass(frozen=True)
class ExportOptions:
    """The chosen interface: ``unit.variable`` patterns (globs) of the exposed inputs,
    outputs and parameters; None: the defaults (the unconnected inputs, the recorded
    outputs, the parameters the scenario sets). ``fmi``: 2 or 3, the container's version."""

    fmi: int = 2
    inputs: Optional[Tuple[str, ...]] = None
    outputs: Optional[Tuple[str, ...]] = None
    parameters: Optional[Tuple[str, ...]] = None


@dataclass(frozen=True)
class EmbeddedUnit:
    name: str
    stem: str                 # its folder under resources/
    info: FmuInfo
    platforms: Tuple[str, ...]  # container platforms it has a binary for (linux64, win64)


@dataclass(frozen=True)
class Port:
    """One exchanged variable of a unit: its kind, value reference and bank index."""

    unit: int
    kind: str
    vr: int
    index: int
    name: str


@dataclass(frozen=True)
class Link:
    """in_bank[kind][dst] = scale * out_bank[kind][src] + offset."""

    kind: str
    src: int
    dst: int
    scale: float
    offset: float


@dataclass(frozen=True)
class Exposed:
    """A variable of the container (``unit.var``) mapped to a unit's variable."""

    name: str
    causality: str            # input | output | parameter
    unit: int
    var: Variable
    kind: str
    start: object = None      # the scenario's value (parameters, inputs), else the FMU's start


@dataclass
class ContainerPlan:
    scenario: Scenario
    options: ExportOptions
    units: List[EmbeddedUnit]
    outputs: List[Port] = field(default_factory=list)
    inputs: List[Port] = field(default_factory=list)
    links: List[Link] = field(default_factory=list)
    #: (unit, kind, vr, value): the scenario's parameters then start values, unit by unit
    values: List[Tuple[int, str, int, object]] = field(default_factory=list)
    #: the initialisation components in dependency order: (is a loop, unit indices)
    init: List[Tuple[bool, Tuple[int, ...]]] = field(default_factory=list)
    propagation: Optional[Plan] = None
    order: Tuple[int, ...] = ()
    exposed: List[Exposed] = field(default_factory=list)

    def index(self, name: str) -> int:
        return next(i for i, u in enumerate(self.units) if u.name == name)

    @property
    def platforms(self) -> Tuple[str, ...]:
        """The container platforms every embedded FMU has a binary for."""
        return tuple(p for p in PLATFORM_DIRS if all(p in u.platforms for u in self.units))


def _is_python_fmu(path: Path) -> bool:
    try:
        with zipfile.ZipFile(path) as z:
            return PYTHONFMU_MARK in z.namelist()
    except (zipfile.BadZipFile, OSError):
        return (Path(path) / PYTHONFMU_MARK).exists()


def _unit_problem(name: str, info) -> str:
    """Why unit ``name`` cannot be embedded ('' when it can)."""
    if isinstance(info, TableInfo):
        return (f"unit '{name}' is a table unit ({Path(info.path).name}); table units are not embedded in an "
                "exported FMU yet")
    if info.model_exchange:
        return (f"unit '{name}' ({info.path.name}) runs through its model-exchange interface; model-exchange "
                "units are not embedded in an exported FMU yet")
    if _is_python_fmu(info.path):
        return (f"unit '{name}' ({info.path.name}) is a Python FMU (pythonfmu): it needs a Python interpreter "
                "in the host process, which an exported FMU cannot bring along; export the scenario with the "
                "C twins instead (scenarios/*_native*.yaml)")
    if PLATFORM_DIRS["linux64"][info.fmi_major] not in info.platforms:
        return (f"unit '{name}' ({info.path.name}) has no linux64 binary (binaries/"
                f"{PLATFORM_DIRS['linux64'][info.fmi_major]}/{info.cs.modelIdentifier}.so); platforms it has: "
                f"{', '.join(info.platforms) or 'none'}")
    return ""


def _kind(unit: str, info: FmuInfo, var: Variable) -> Tuple[str, str]:
    """(kind, '') or ('', why the container cannot exchange the variable)."""
    kind = KIND_OF[info.fmi_major].get(var.fmi_type)
    if kind is None:
        return "", (f"unit '{unit}' variable '{var.name}' is FMI {info.fmi_major} {var.fmi_type}; the exported "
                    f"FMU exchanges {', '.join(KIND_OF[info.fmi_major])}")
    return kind, ""


def _units(sc: Scenario, problems: List[str]) -> List[EmbeddedUnit]:
    stems = file_stems(u.name for u in sc.units)
    units = []
    for spec in sc.units:
        info = sc.infos[spec.name]
        why = _unit_problem(spec.name, info)
        if why:
            problems.append(why)
            continue
        have = tuple(p for p, dirs in PLATFORM_DIRS.items() if dirs[info.fmi_major] in info.platforms)
        units.append(EmbeddedUnit(spec.name, stems[spec.name], info, have))
    return units


def _layout(p: ContainerPlan, problems: List[str]) -> None:
    """The banks: per kind, each unit's connected outputs (and inputs) contiguous, in
    scenario order of units; the links as bank index pairs."""
    sc = p.scenario
    sizes_out = {k: 0 for k in KINDS}
    sizes_in = {k: 0 for k in KINDS}
    out_at: Dict[Tuple[str, str], int] = {}
    in_at: Dict[Tuple[str, str], int] = {}
    for i, u in enumerate(p.units):
        srcs = list(dict.fromkeys(c.src_var for c in sc.connections if c.src_unit == u.name))
        dsts = [c.dst_var for c in sc.connections if c.dst_unit == u.name]
        for kind in KINDS:
            for names, ports, sizes, at in ((srcs, p.outputs, sizes_out, out_at), (dsts, p.inputs, sizes_in, in_at)):
                for var in names:
                    v = u.info.variables[var]
                    k, why = _kind(u.name, u.info, v)
                    if why:
                        if kind == KINDS[0]:
                            problems.append(why)
                        continue
                    if k != kind:
                        continue
                    ports.append(Port(i, kind, v.vr, sizes[kind], var))
                    at[(u.name, var)] = sizes[kind]
                    sizes[kind] += 1
    for c in sc.connections:
        if (c.src_unit, c.src_var) in out_at and (c.dst_unit, c.dst_var) in in_at:
            kind = KIND_OF[sc.infos[c.src_unit].fmi_major][sc.infos[c.src_unit].variables[c.src_var].fmi_type]
            p.links.append(Link(kind, out_at[(c.src_unit, c.src_var)], in_at[(c.dst_unit, c.dst_var)],
                                c.scale, c.offset))


def _values(p: ContainerPlan, problems: List[str]) -> None:
    for i, u in enumerate(p.units):
        spec = p.scenario.unit(u.name)
        for section in (spec.parameters, spec.start):
            for var, value in section.items():
                v = u.info.variables[var]
                kind, why = _kind(u.name, u.info, v)
                if why:
                    problems.append(why)
                    continue
                p.values.append((i, kind, v.vr, value))


def _order(p: ContainerPlan) -> None:
    sc = p.scenario
    names = [u.name for u in p.units]
    edges = [(c.src_unit, c.dst_unit) for c in sc.connections]
    for comp in dependency_order(names, edges):
        loop = len(comp) > 1 or any(c.src_unit == c.dst_unit == comp[0] for c in sc.connections)
        p.init.append((loop, tuple(p.index(n) for n in comp)))
    opts = sc.algorithm.options
    if sc.algorithm.name == "jacobi" and opts.get("propagate", True):
        p.propagation = propagation_plan(names, sc.connections, {u.name: u.info.feedthrough for u in p.units})
    if sc.algorithm.name == "gauss-seidel":
        p.order = tuple(p.index(n) for n in opts["order"])


def _select(kind: str, patterns: Sequence[str], candidates: Sequence[str], problems: List[str]) -> List[str]:
    chosen: List[str] = []
    for pattern in patterns:
        found = select(pattern, candidates)
        if not found:
            problems.append(f"--{kind} {pattern}: matches no {kind} of the system{hint(pattern, candidates)}")
        chosen += [n for n in found if n not in chosen]
    return [n for n in candidates if n in chosen]


def _candidates(p: ContainerPlan) -> Dict[str, Dict[str, Tuple[int, Variable]]]:
    """causality -> 'unit.var' -> (unit index, variable) of every variable that may be exposed."""
    sc = p.scenario
    connected = {(c.dst_unit, c.dst_var) for c in sc.connections}
    out: Dict[str, Dict[str, Tuple[int, Variable]]] = {"input": {}, "output": {}, "parameter": {}}
    for i, u in enumerate(p.units):
        for v in u.info.variables.values():
            ref = f"{u.name}.{v.name}"
            if v.causality == "input" and (u.name, v.name) not in connected:
                out["input"][ref] = (i, v)
            elif v.causality in ("output", "local"):
                out["output"][ref] = (i, v)
            elif v.causality == "parameter" and v.variability in ("fixed", "tunable"):
                out["parameter"][ref] = (i, v)
    return out


def _defaults(p: ContainerPlan, candidates) -> Dict[str, List[str]]:
    sc = p.scenario
    recorded = [f"{u}.{v}" for u, v in sc.recording.variables]
    set_here = [f"{s.name}.{v}" for s in sc.units for v in s.parameters]
    return {"input": list(candidates["input"]),
            "output": [r for r in recorded if r in candidates["output"]],
            "parameter": [r for r in set_here if r in candidates["parameter"]]}


def _expose(p: ContainerPlan, problems: List[str]) -> None:
    candidates = _candidates(p)
    chosen = _defaults(p, candidates)
    asked = {"input": p.options.inputs, "output": p.options.outputs, "parameter": p.options.parameters}
    for causality, patterns in asked.items():
        if patterns is not None:
            chosen[causality] = _select(causality, patterns, list(candidates[causality]), problems)
    for causality in ("parameter", "input", "output"):
        for ref in chosen[causality]:
            i, v = candidates[causality][ref]
            kind, why = _kind(p.units[i].name, p.units[i].info, v)
            if why:
                problems.append(why)
                continue
            spec = p.scenario.unit(p.units[i].name)
            start = spec.parameters.get(v.name, spec.start.get(v.name, v.start))
            p.exposed.append(Exposed(ref, causality, i, v, kind, start))


def plan(sc: Scenario, options: ExportOptions = ExportOptions()) -> ContainerPlan:
    """The plan of the exported FMU of ``sc``; raises :class:`ExportError` with every reason
    it cannot be exported."""
    problems: List[str] = []
    if sc.algorithm.name not in ALGORITHMS:
        problems.append(f"algorithm '{sc.algorithm.name}': an exported FMU runs {' or '.join(ALGORITHMS)} "
                        "(its compiled core's fixed-step patterns)")
    if sc.on_discard != "stop":
        problems.append(f"on_discard: {sc.on_discard}: an exported FMU does not repeat steps; use on_discard: stop")
    if options.fmi not in (2, 3):
        problems.append(f"--fmi {options.fmi}: the exported FMU is FMI 2 or 3")
    units = _units(sc, problems)
    if problems:
        raise ExportError(problems)
    p = ContainerPlan(sc, options, units)
    _layout(p, problems)
    _values(p, problems)
    _expose(p, problems)
    if problems:
        raise ExportError(problems)
    _order(p)
    return p
