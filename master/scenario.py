"""Scenario files: YAML parsed once into frozen dataclasses, checked before any FMU runs.

Public API (stable):

* :func:`load(path, step=None, stop=None, start=None, sets=(), output=None, algorithm=None,
  algorithm_options=None) -> Scenario` reads a YAML file, applies command-line overrides,
  and checks everything against the FMUs' modelDescription.xml (no FMU is instantiated).
* :func:`parse(data, source, base_dir=None, **overrides) -> Scenario`: the same from an
  already-read mapping (used by importers such as SSP).
* :class:`ScenarioError` carries *all* problems (``.problems``: list of :class:`Problem`),
  each naming the file and the key path (``connections[3]``) with did-you-mean hints.
  Warnings (e.g. unconnected inputs) are in ``Scenario.warnings``.
* :func:`dependency_order(names, edges)` -> strongly connected components in topological
  order (sources first); used for initialisation and the default Gauss-Seidel order.
* :data:`LOADERS`: other file formats by suffix (an SSP importer registers ".ssp").

See docs/scenario.md for the file format.
"""
from __future__ import annotations

import difflib
import heapq
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import yaml

from master import algorithms
from master.fmi import FmiLoadError, FmuInfo, Variable
from master.units_of_measure import conversion

TOP_KEYS = ("name", "description", "units", "connections", "algorithm", "start", "stop", "step",
            "recording", "output", "plots")
UNIT_KEYS = ("fmu", "parameters", "start", "description")
RECORDING_KEYS = ("variables", "interval")
ALGORITHM_KEYS = ("name", "options")
#: relative tolerance when checking that (stop - start) / step is a whole number
STEP_RTOL = 1e-9


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Problem:
    source: str
    key: str
    message: str

    def __str__(self) -> str:
        return f"{self.source}: {self.key}: {self.message}" if self.key else f"{self.source}: {self.message}"


class ScenarioError(Exception):
    """All problems found in a scenario, reported together."""

    def __init__(self, problems: Sequence[Problem], warnings: Sequence[Problem] = ()):
        self.problems = list(problems)
        self.warnings = list(warnings)
        lines = [f"{len(self.problems)} problem(s) in scenario:"] + [f"  - {p}" for p in self.problems]
        super().__init__("\n".join(lines))


@dataclass(frozen=True)
class UnitSpec:
    """One unit: its name in the scenario, its FMU file, overrides (FMU units, i.e. SI)."""

    name: str
    fmu: Path
    parameters: Mapping[str, Any]
    start: Mapping[str, Any]


@dataclass(frozen=True)
class Connection:
    """``src_unit.src_var -> dst_unit.dst_var``; the input receives ``scale * y + offset``."""

    src_unit: str
    src_var: str
    dst_unit: str
    dst_var: str
    type: str
    scale: float = 1.0
    offset: float = 0.0
    key: str = ""

    @property
    def converts(self) -> bool:
        return self.scale != 1.0 or self.offset != 0.0

    def __str__(self) -> str:
        return f"{self.src_unit}.{self.src_var} -> {self.dst_unit}.{self.dst_var}"


@dataclass(frozen=True)
class AlgorithmSpec:
    name: str
    options: Mapping[str, Any]


@dataclass(frozen=True)
class Recording:
    variables: Tuple[Tuple[str, str], ...]   # (unit, variable) in column order
    interval: int                            # record every `interval` communication steps


@dataclass(frozen=True)
class Scenario:
    source: Path
    name: str
    description: str
    units: Tuple[UnitSpec, ...]
    connections: Tuple[Connection, ...]
    algorithm: AlgorithmSpec
    start: float
    stop: float
    step: float
    n_steps: int
    recording: Recording
    output: Path
    plots: Tuple[str, ...]
    warnings: Tuple[str, ...] = ()
    infos: Mapping[str, FmuInfo] = field(default_factory=dict, compare=False, repr=False)

    def time(self, k: int) -> float:
        """Communication point k: t0 + k h (never accumulated)."""
        return self.start + k * self.step

    def unit(self, name: str) -> UnitSpec:
        for u in self.units:
            if u.name == name:
                return u
        raise KeyError(name)


@dataclass(frozen=True)
class CheckContext:
    """What an algorithm's check_options sees (before any instantiation)."""

    units: Tuple[str, ...]
    dependency_order: Tuple[str, ...]
    connections: Tuple[Connection, ...]
    infos: Mapping[str, FmuInfo]


# --------------------------------------------------------------------------- helpers
def _hint(name: str, candidates: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _as_number(x):
    """x, or float(x) for strings such as '1e5' (YAML 1.1 reads those as strings)."""
    if isinstance(x, str):
        try:
            return float(x)
        except ValueError:
            return x
    return x


def coerce_value(var: Variable, value) -> Tuple[Any, Optional[str]]:
    """A YAML value checked against the variable's FMI type: (value, None) or (None, reason)."""
    t = var.type
    if t == "Real":
        value = _as_number(value)
        if _is_number(value):
            return float(value), None
        return None, f"'{var.name}' is Real; got {value!r}"
    if t in ("Integer", "Enumeration"):
        if isinstance(value, int) and not isinstance(value, bool):
            return value, None
        return None, f"'{var.name}' is {t}; got {value!r}"
    if t == "Boolean":
        if isinstance(value, bool):
            return value, None
        return None, f"'{var.name}' is Boolean (true/false); got {value!r}"
    if t == "String":
        if isinstance(value, str):
            return value, None
        return None, f"'{var.name}' is String; got {value!r}"
    return None, f"'{var.name}' has unsupported type {t}"


def _glob_tokens(pattern: str) -> List[Tuple[bool, str]]:
    """Split a glob into (is_wildcard, text): '*', '?' and '[...]' classes are wildcards."""
    tokens, i = [], 0
    while i < len(pattern):
        ch = pattern[i]
        if ch in "*?":
            tokens.append((True, ch))
        elif ch == "[" and pattern.find("]", i + 2) > 0:
            j = pattern.find("]", i + 2)  # a class has at least one character
            tokens.append((True, pattern[i:j + 1]))
            i = j
        else:
            tokens.append((False, ch))
        i += 1
    return tokens


def _glob_regex(pattern: str) -> re.Pattern:
    parts = []
    for wild, text in _glob_tokens(pattern):
        if not wild:
            parts.append(re.escape(text))
        elif text == "*":
            parts.append("(.+?)")
        elif text == "?":
            parts.append("(.)")
        else:  # [abc] / [!abc]
            body = text[1:-1]
            body = "^" + body[1:] if body.startswith("!") else body
            parts.append("([" + body.replace("\\", "\\\\") + "])")
    return re.compile("^" + "".join(parts) + "$")


def _wildcards(pattern: str) -> int:
    return sum(wild for wild, _ in _glob_tokens(pattern))


def _substitute(pattern: str, groups: Sequence[str]) -> str:
    it = iter(groups)
    return "".join(next(it) if wild else text for wild, text in _glob_tokens(pattern))


def split_ref(ref: str) -> Tuple[str, str]:
    """'unit.variable' -> (unit, variable); the variable may itself contain dots."""
    ref = ref.strip()
    unit, dot, var = ref.partition(".")
    if not dot or not unit or not var:
        raise ValueError(f"'{ref}' is not of the form unit.variable")
    return unit, var


def dependency_order(names: Sequence[str], edges: Iterable[Tuple[str, str]]) -> List[List[str]]:
    """Strongly connected components of the unit graph, in topological order.

    edges: (source unit, destination unit). Components with more than one unit (or a
    self-loop) are algebraic/initial loops; inside a component units keep the order of
    ``names``, and components that do not depend on each other too. Tarjan's algorithm
    (iterative) for the components, then Kahn's for their order.
    """
    succ: Dict[str, List[str]] = {n: [] for n in names}
    for a, b in edges:
        if b not in succ[a]:
            succ[a].append(b)
    index: Dict[str, int] = {}
    low: Dict[str, int] = {}
    on_stack: Dict[str, bool] = {}
    stack: List[str] = []
    components: List[List[str]] = []
    counter = [0]
    for root in names:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = counter[0]
                counter[0] += 1
                stack.append(node)
                on_stack[node] = True
            recurse = False
            for j in range(i, len(succ[node])):
                nxt = succ[node][j]
                if nxt not in index:
                    work.append((node, j + 1))
                    work.append((nxt, 0))
                    recurse = True
                    break
                if on_stack.get(nxt):
                    low[node] = min(low[node], index[nxt])
            if recurse:
                continue
            if low[node] == index[node]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp.append(w)
                    if w == node:
                        break
                components.append(sorted(comp, key=list(names).index))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    # topological order of the components (Kahn), ties broken by scenario order, so
    # unrelated units keep the order in which the scenario lists them
    rank = {n: i for i, n in enumerate(names)}
    comp_of = {n: ci for ci, comp in enumerate(components) for n in comp}
    indegree = [0] * len(components)
    after: List[set] = [set() for _ in components]
    for a in names:
        for b in succ[a]:
            ca, cb = comp_of[a], comp_of[b]
            if ca != cb and cb not in after[ca]:
                after[ca].add(cb)
                indegree[cb] += 1
    ready = [(rank[comp[0]], ci) for ci, comp in enumerate(components) if indegree[ci] == 0]
    heapq.heapify(ready)
    ordered: List[List[str]] = []
    while ready:
        _, ci = heapq.heappop(ready)
        ordered.append(components[ci])
        for cj in after[ci]:
            indegree[cj] -= 1
            if indegree[cj] == 0:
                heapq.heappush(ready, (rank[components[cj][0]], cj))
    return ordered


# --------------------------------------------------------------------------- loading
#: file suffix -> loader for other scenario formats (e.g. ".ssp", added by an extension,
#: see master/plugins.py); called with the same arguments as :func:`load`
LOADERS: Dict[str, Callable[..., "Scenario"]] = {}


def _load_ssp(path, **overrides):
    from master.ssp import load_ssp  # the SSP 1.0 importer (issue 6)
    try:
        return load_ssp(path, **overrides)
    except ScenarioError:
        raise
    except Exception as exc:  # unreadable archive etc.: a bad scenario, exit code 2
        raise ScenarioError([Problem(str(path), "", str(exc))]) from exc


LOADERS[".ssp"] = _load_ssp


def load(path, *, step: Optional[float] = None, stop: Optional[float] = None,
         start: Optional[float] = None, sets: Sequence[str] = (), output=None,
         algorithm: Optional[str] = None, algorithm_options: Optional[Mapping] = None) -> Scenario:
    """Read and check a scenario file. Overrides come from the command line.

    sets: ``unit.variable=value`` strings (value parsed as YAML: 0.003, true, "text");
    a parameter goes to the unit's parameters, anything else to its start values.
    output is relative to the current directory; the file's own paths are relative to
    the file.
    """
    from master.plugins import load_plugins
    load_plugins()
    path = Path(path)
    loader = LOADERS.get(path.suffix.lower())
    if loader is not None:
        return loader(path, step=step, stop=stop, start=start, sets=sets, output=output,
                      algorithm=algorithm, algorithm_options=algorithm_options)
    source = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError([Problem(source, "", f"cannot read scenario file: {exc.strerror or exc}")])
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError([Problem(source, "", f"invalid YAML: {exc}")])
    return parse(data, source=path, step=step, stop=stop, start=start, sets=sets, output=output,
                 algorithm=algorithm, algorithm_options=algorithm_options)


def parse(data: Any, source: Path, base_dir: Optional[Path] = None, *, step=None, stop=None,
          start=None, sets: Sequence[str] = (), output=None, algorithm=None,
          algorithm_options=None) -> Scenario:
    """Check a scenario mapping (as read from YAML) and build the frozen :class:`Scenario`."""
    from master.plugins import load_plugins
    load_plugins()
    return _Checker(data, Path(source), base_dir).run(step, stop, start, sets, output, algorithm,
                                                       algorithm_options)


class _Checker:
    def __init__(self, data, source: Path, base_dir: Optional[Path]):
        self.data = data
        self.source = source
        self.src = str(source)
        self.base = Path(base_dir) if base_dir is not None else source.parent
        self.problems: List[Problem] = []
        self.warnings: List[Problem] = []
        self.infos: Dict[str, FmuInfo] = {}
        self.failed_units: set = set()  # declared, but their FMU could not be read

    def error(self, key: str, message: str):
        self.problems.append(Problem(self.src, key, message))

    def warn(self, key: str, message: str):
        self.warnings.append(Problem(self.src, key, message))

    # ---------------------------------------------------------------- top level
    def run(self, step, stop, start, sets, output, algorithm, algorithm_options) -> Scenario:
        data = self.data
        if not isinstance(data, dict):
            raise ScenarioError([Problem(self.src, "", "the scenario must be a YAML mapping "
                                                      f"(got {type(data).__name__})")])
        for key in data:
            if key not in TOP_KEYS:
                self.error(str(key), f"unknown key{_hint(str(key), TOP_KEYS)} (known: {', '.join(TOP_KEYS)})")

        units = self.check_units(data.get("units"))
        self.apply_sets(units, sets)
        connections = self.check_connections(data.get("connections") or [], units)
        self.check_unconnected(units, connections)
        t0, t1, h, n = self.check_time(data, step, stop, start)
        names = tuple(u["name"] for u in units)
        comps = dependency_order(names, [(c.src_unit, c.dst_unit) for c in connections])
        context = CheckContext(names, tuple(n_ for comp in comps for n_ in comp), tuple(connections),
                               MappingProxyType(dict(self.infos)))
        algo = self.check_algorithm(data.get("algorithm"), algorithm, algorithm_options, context)
        recording = self.check_recording(data.get("recording"), units, n)
        out = self.check_output(data.get("output"), output)
        plots = self.check_plots(data.get("plots"))
        name = data.get("name", self.source.stem)
        if not isinstance(name, str):
            self.error("name", f"must be a string, got {name!r}")
        if self.problems:
            raise ScenarioError(self.problems, self.warnings)
        specs = tuple(UnitSpec(u["name"], u["fmu"], MappingProxyType(u["parameters"]),
                               MappingProxyType(u["start"])) for u in units)
        return Scenario(self.source, str(name), str(data.get("description", "") or ""), specs,
                        tuple(connections), algo, t0, t1, h, n, recording, out, plots,
                        tuple(str(w) for w in self.warnings), MappingProxyType(dict(self.infos)))

    # ---------------------------------------------------------------- units
    def check_units(self, raw) -> List[dict]:
        units: List[dict] = []
        if raw is None:
            self.error("units", "missing: the scenario needs at least one unit")
            return units
        if not isinstance(raw, dict) or not raw:
            self.error("units", "must be a non-empty mapping unit name -> {fmu: ..., parameters: ..., start: ...}")
            return units
        for name, spec in raw.items():
            key = f"units.{name}"
            if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
                self.error(key, "unit names must be identifiers (letters, digits, _; no dots)")
                continue
            if isinstance(spec, str):
                spec = {"fmu": spec}
            if not isinstance(spec, dict):
                self.error(key, "must be a mapping with at least 'fmu'")
                continue
            for k in spec:
                if k not in UNIT_KEYS:
                    self.error(f"{key}.{k}", f"unknown key{_hint(str(k), UNIT_KEYS)} (known: {', '.join(UNIT_KEYS)})")
            if "fmu" not in spec or not isinstance(spec["fmu"], str):
                self.error(f"{key}.fmu", "missing: path of the FMU file (relative to the scenario file)")
                continue
            fmu = (self.base / spec["fmu"]).resolve() if not Path(spec["fmu"]).is_absolute() else Path(spec["fmu"])
            try:
                info = FmuInfo(fmu)
            except FmiLoadError as exc:
                self.error(f"{key}.fmu", str(exc))
                self.failed_units.add(name)
                continue
            self.infos[name] = info
            unit = {"name": name, "fmu": fmu, "parameters": {}, "start": {}}
            for section in ("parameters", "start"):
                values = spec.get(section) or {}
                if not isinstance(values, dict):
                    self.error(f"{key}.{section}", "must be a mapping variable -> value")
                    continue
                for var, value in values.items():
                    self.set_value(unit, info, section, str(var), value, f"{key}.{section}.{var}")
            units.append(unit)
        return units

    def set_value(self, unit: dict, info: FmuInfo, section: str, var: str, value, key: str):
        v = info.variables.get(var)
        if v is None:
            self.error(key, f"unit '{unit['name']}' has no variable '{var}'{_hint(var, info.variables)}")
            return
        if section == "parameters" and v.causality != "parameter":
            self.error(key, f"'{var}' is not a parameter (causality {v.causality})"
                            + ("; put it under 'start'" if v.settable_start else ""))
            return
        if section == "start":
            if v.causality == "parameter":
                self.error(key, f"'{var}' is a parameter; put it under 'parameters'")
                return
            if not v.settable_start:
                self.error(key, f"'{var}' (causality {v.causality}, variability {v.variability}, "
                                f"initial {v.initial}) cannot be given a start value")
                return
        coerced, reason = coerce_value(v, value)
        if reason:
            self.error(key, reason)
            return
        unit[section][var] = coerced

    def apply_sets(self, units: List[dict], sets: Sequence[str]):
        by_name = {u["name"]: u for u in units}
        for i, item in enumerate(sets):
            key = f"--set[{i}] {item!r}"
            ref, eq, text = str(item).partition("=")
            try:
                uname, var = split_ref(ref)
            except ValueError as exc:
                self.error(key, f"{exc}; expected unit.variable=value")
                continue
            if not eq:
                self.error(key, "expected unit.variable=value")
                continue
            if uname not in by_name:
                if uname not in self.failed_units:  # those are reported already
                    self.error(key, f"unknown unit '{uname}'{_hint(uname, by_name)}")
                continue
            try:
                value = yaml.safe_load(text)
            except yaml.YAMLError:
                value = text
            info = self.infos[uname]
            v = info.variables.get(var)
            section = "parameters" if v is not None and v.causality == "parameter" else "start"
            self.set_value(by_name[uname], info, section, var, value, key)

    # ---------------------------------------------------------------- connections
    def check_connections(self, raw, units: List[dict]) -> List[Connection]:
        if not isinstance(raw, list):
            self.error("connections", "must be a list of 'unit.output -> unit.input' strings")
            return []
        known = {u["name"] for u in units}
        result: List[Connection] = []
        fed: Dict[Tuple[str, str], str] = {}
        for i, item in enumerate(raw):
            key = f"connections[{i}]"
            if isinstance(item, dict) and set(item) == {"from", "to"}:
                left, right = str(item["from"]), str(item["to"])
            elif isinstance(item, str) and "->" in item:
                left, _, right = item.partition("->")
            else:
                self.error(key, f"expected 'unit.output -> unit.input' or {{from: ..., to: ...}}, got {item!r}")
                continue
            try:
                su, sv = split_ref(left)
                du, dv = split_ref(right)
            except ValueError as exc:
                self.error(key, str(exc))
                continue
            bad = False
            for u in (su, du):
                if u not in known:
                    bad = True
                    if u not in self.failed_units:  # those are reported already
                        self.error(key, f"unknown unit '{u}'{_hint(u, known)}")
            if bad:
                continue
            pairs = self.expand(key, su, sv, du, dv)
            for sname, dname in pairs:
                self.check_pair(key, su, sname, du, dname, result, fed, globbed=len(pairs) > 1 or sv != sname)
        return result

    def expand(self, key, su, sv, du, dv) -> List[Tuple[str, str]]:
        """Glob form: `*` / `?` in the source variable match its outputs; the captured
        parts are substituted into the destination pattern in order."""
        ns, nd = _wildcards(sv), _wildcards(dv)
        if ns == 0 and nd == 0:
            return [(sv, dv)]
        if ns != nd:
            self.error(key, f"glob connection needs the same number of wildcards on both sides "
                            f"('{sv}' has {ns}, '{dv}' has {nd})")
            return []
        rx = _glob_regex(sv)
        outputs = [v.name for v in self.infos[su].by_causality("output")]
        pairs = []
        for name in outputs:
            m = rx.match(name)
            if m:
                pairs.append((name, _substitute(dv, m.groups())))
        if not pairs:
            self.error(key, f"pattern '{su}.{sv}' matches no output of unit '{su}'")
        return pairs

    def check_pair(self, key, su, sv, du, dv, result, fed, globbed: bool):
        where = f"{key} ({su}.{sv} -> {du}.{dv})" if globbed else key
        si, di = self.infos[su], self.infos[du]
        s, d = si.variables.get(sv), di.variables.get(dv)
        ok = True
        for unit, var, info, found, causality, end in ((su, sv, si, s, "output", "start at an output"),
                                                       (du, dv, di, d, "input", "end at an input")):
            if found is None:
                self.error(where, f"unit '{unit}' has no variable '{var}'{_hint(var, info.variables)}")
                ok = False
            elif found.causality != causality:
                self.error(where, f"'{unit}.{var}' has causality {found.causality}; a connection must {end}")
                ok = False
        if not ok:
            return
        norm = {"Enumeration": "Integer"}
        if norm.get(s.type, s.type) != norm.get(d.type, d.type):
            self.error(where, f"type mismatch: '{su}.{sv}' is {s.type}, '{du}.{dv}' is {d.type}")
            return
        if s.type == "String":
            self.error(where, "String connections are not supported")
            return
        scale, offset = 1.0, 0.0
        if s.type == "Real":
            conv, reason = conversion(s.unit, d.unit, si.unit_definitions, di.unit_definitions)
            if reason:
                self.error(where, f"unit mismatch: {reason}")
                return
            scale, offset = conv
        if (du, dv) in fed:
            self.error(where, f"input '{du}.{dv}' is fed twice (also by {fed[(du, dv)]})")
            return
        fed[(du, dv)] = where
        result.append(Connection(su, sv, du, dv, s.type, scale, offset, where))

    def check_unconnected(self, units, connections):
        fed = {(c.dst_unit, c.dst_var) for c in connections}
        for u in units:
            info = self.infos[u["name"]]
            loose = [v.name for v in info.by_causality("input") if (u["name"], v.name) not in fed]
            if loose:
                shown = ", ".join(loose[:8]) + (f", ... ({len(loose)} in all)" if len(loose) > 8 else "")
                self.warn(f"units.{u['name']}", f"unconnected input(s) keep their start values: {shown}")

    # ---------------------------------------------------------------- time
    def check_time(self, data, step, stop, start):
        def number(key, override, default=None):
            value = _as_number(override if override is not None else data.get(key, default))
            if value is None:
                self.error(key, "missing: a number of seconds")
                return None
            if not _is_number(value):
                self.error(key, f"must be a number of seconds, got {value!r}")
                return None
            return float(value)

        t0 = number("start", start, 0.0)
        t1 = number("stop", stop)
        h = number("step", step)
        if None in (t0, t1, h):
            return t0 or 0.0, t1 or 0.0, h or 1.0, 0
        if h <= 0:
            self.error("step", f"must be > 0 s, got {h}")
            return t0, t1, 1.0, 0
        if t1 <= t0:
            self.error("stop", f"must be after start ({t0} s), got {t1} s")
            return t0, t1, h, 0
        n = round((t1 - t0) / h)
        if abs(n * h - (t1 - t0)) > STEP_RTOL * max(abs(t1 - t0), h):
            self.error("step", f"(stop - start) / step = {(t1 - t0) / h:.12g} is not a whole number of steps "
                               f"(start {t0} s, stop {t1} s, step {h} s)")
        for name, info in self.infos.items():
            d = info.default_step
            if not info.variable_step and d is not None and abs(d - h) > 1e-12 * max(d, h):
                self.error("step", f"unit '{name}' cannot handle a variable communication step "
                                   f"(canHandleVariableCommunicationStepSize=false) and its "
                                   f"DefaultExperiment stepSize is {d} s, not {h} s")
        return t0, t1, h, n

    # ---------------------------------------------------------------- algorithm
    def check_algorithm(self, raw, name_override, options_override, context) -> AlgorithmSpec:
        raw = {"name": raw} if isinstance(raw, str) else (raw if raw is not None else {"name": "jacobi"})
        if not isinstance(raw, dict):
            self.error("algorithm", "must be a name or a mapping {name: ..., options: {...}}")
            return AlgorithmSpec("jacobi", MappingProxyType({}))
        # options may sit beside the name (algorithm: {name: gauss-seidel, order: [...]})
        options = dict(raw.get("options") or {})
        for k, v in raw.items():
            if k not in ALGORITHM_KEYS:
                options[k] = v
        file_cls = algorithms.REGISTRY.get(str(raw.get("name", "jacobi")))
        name = name_override or raw.get("name", "jacobi")
        cls = algorithms.REGISTRY.get(str(name))
        if name_override and cls is not file_cls:
            options = {}  # the file's options belong to the file's algorithm
        if options_override:
            options.update(options_override)
        if cls is None:
            self.error("algorithm.name", f"unknown algorithm '{name}'{_hint(str(name), algorithms.REGISTRY)} "
                                         f"(known: {', '.join(algorithms.canonical_names())})")
            return AlgorithmSpec(str(name), MappingProxyType(options))
        normalized, problems = cls.check_options(options, context)
        for k, msg in problems:
            if self.failed_units and any(f"'{u}'" in msg for u in self.failed_units):
                continue  # a unit whose FMU could not be read is reported already
            self.error(f"algorithm.{k}", msg)
        return AlgorithmSpec(cls.NAME, MappingProxyType(normalized))

    # ---------------------------------------------------------------- recording, output, plots
    def check_recording(self, raw, units, n_steps) -> Recording:
        raw = raw if raw is not None else {}
        if isinstance(raw, list):
            raw = {"variables": raw}
        if not isinstance(raw, dict):
            self.error("recording", "must be a mapping {variables: [...], interval: N}")
            return Recording((), 1)
        for k in raw:
            if k not in RECORDING_KEYS:
                self.error(f"recording.{k}", f"unknown key{_hint(str(k), RECORDING_KEYS)}")
        interval = raw.get("interval", 1)
        if not isinstance(interval, int) or isinstance(interval, bool) or interval < 1:
            self.error("recording.interval", f"must be a whole number of communication steps >= 1, got {interval!r}")
            interval = 1
        patterns = raw.get("variables")
        if patterns is None:
            patterns = [f"{u['name']}.*" for u in units]
            outputs_only = True
        else:
            outputs_only = False
        if not isinstance(patterns, list):
            self.error("recording.variables", "must be a list of 'unit.variable' (globs allowed)")
            return Recording((), interval)
        chosen: List[Tuple[str, str]] = []
        names = [u["name"] for u in units]
        for i, pat in enumerate(patterns):
            key = f"recording.variables[{i}]"
            try:
                upat, vpat = split_ref(str(pat))
            except ValueError as exc:
                self.error(key, str(exc))
                continue
            hit = False
            for uname in names:
                if not re.match(_glob_regex(upat), uname):
                    continue
                info = self.infos[uname]
                rx = _glob_regex(vpat)
                for v in info.variables.values():
                    if outputs_only and v.causality != "output":
                        continue
                    if v.type == "String" or not rx.match(v.name):
                        continue
                    hit = True
                    if (uname, v.name) not in chosen:
                        chosen.append((uname, v.name))
            if not hit and not outputs_only:
                if upat in self.failed_units:
                    continue
                if _wildcards(upat) == 0 and upat not in names:
                    self.error(key, f"unknown unit '{upat}'{_hint(upat, names)}")
                elif _wildcards(vpat) == 0 and _wildcards(upat) == 0:
                    self.error(key, f"unit '{upat}' has no variable '{vpat}'"
                                    f"{_hint(vpat, self.infos[upat].variables)}")
                else:
                    self.error(key, f"pattern '{pat}' matches no variable")
        return Recording(tuple(chosen), interval)

    def check_output(self, raw, override) -> Path:
        if override is not None:
            return Path(override).resolve()
        if raw is None:
            return (Path.cwd() / "results" / self.source.stem).resolve()
        if not isinstance(raw, str):
            self.error("output", f"must be a folder path, got {raw!r}")
            return Path("results")
        return (self.base / raw).resolve()

    def check_plots(self, raw) -> Tuple[str, ...]:
        from master.plots import FIGURES  # matplotlib is imported only when plotting
        if raw is None:
            return ()
        if raw == "auto":
            return ("auto",)
        if not isinstance(raw, list):
            self.error("plots", f"must be a list of figure names ({', '.join(FIGURES)}) or 'auto'")
            return ()
        for i, name in enumerate(raw):
            if name not in FIGURES:
                self.error(f"plots[{i}]", f"unknown figure '{name}'{_hint(str(name), FIGURES)} "
                                          f"(known: {', '.join(FIGURES)})")
        return tuple(str(x) for x in raw)
