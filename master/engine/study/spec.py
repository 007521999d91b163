"""The study file: a base scenario, a grid of parameter values, steps, algorithms, metrics.

:func:`load_study` reads and checks it before anything runs: every key, every grid
parameter against the FMU's model description (exists, is a parameter, values of its
type), every metric against the profile and the scenario's recorded columns, and every
combination of the grid as the run request of its own (:meth:`Study.request_of`, checked
by the loader :func:`master.engine.loading.load`). All problems are raised together as
:class:`StudyError`, each with the file and the key path. The base scenario is a YAML
file or an SSP archive. The format: docs/design-study.md.
"""
from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import yaml

from master.engine import loading
from master.engine.algorithms import REGISTRY, canonical_names
from master.engine.request import RunRequest, SetValue, parse_algorithm
from master.engine.scenario import Problem, ScenarioError, coerce_value, compose, split_ref
from master.engine.patterns import hint
from master.engine.scenario.names import as_number, is_number, positive_number

TOP_KEYS = ("name", "description", "scenario", "grid", "steps", "algorithms", "metrics", "stop", "output",
            "keep_results", "maps", "timeout")


class StudyError(ScenarioError):
    """All problems found in a study file (and in the scenarios it makes), reported together."""

    def __init__(self, problems: Sequence[Problem]):
        super().__init__(problems)
        self.args = ("\n".join([f"{len(self.problems)} problem(s) in study:"]
                               + [f"  - {p}" for p in self.problems]),)

    def __str__(self) -> str:
        return self.args[0]


@dataclass(frozen=True)
class Point:
    """One run of the study: grid values (unit.parameter -> value), step, algorithm."""

    values: Tuple[Tuple[str, Any], ...]
    step: float
    algorithm: str

    @property
    def sets(self) -> Tuple[SetValue, ...]:
        """The grid values as typed set values (a dotted unit name is resolved by the loader)."""
        out = []
        for k, v in self.values:
            unit, _, var = k.partition(".")
            out.append(SetValue(unit, var, v, f"{k}={format_value(v)}"))
        return tuple(out)

    @property
    def id(self) -> str:
        """Stable name of the run: the same values, step and algorithm give the same id."""
        text = json.dumps([[k, repr(v)] for k, v in self.values] + [repr(self.step), self.algorithm])
        return hashlib.sha1(text.encode()).hexdigest()[:10]

    def label(self) -> str:
        return ", ".join(f"{k}={format_value(v)}" for k, v in self.values)


def format_value(v) -> str:
    """A grid value as shown in labels and problems (floats round-trip)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


@dataclass(frozen=True)
class Study:
    """A checked study file. Paths are absolute; ``points`` in grid order (the first grid
    key varies slowest, then steps, then algorithms)."""

    source: Path
    name: str
    description: str
    scenario: Path
    grid: Tuple[Tuple[str, Tuple[Any, ...]], ...]
    steps: Tuple[float, ...]
    algorithms: Tuple[str, ...]
    metrics: Tuple[str, ...]
    stop: Optional[float]
    output: Path
    keep_results: bool
    maps: Tuple[Any, ...]
    timeout: Optional[float]
    points: Tuple[Point, ...] = ()
    base: Any = field(default=None, compare=False, repr=False)   # the base Scenario
    #: the base run request (scenario, stop, FMU folder) every point adds its values to
    request: Optional[RunRequest] = field(default=None, compare=False, repr=False)

    def request_of(self, point: Point, output) -> RunRequest:
        """The run request of one point, recording into ``output``."""
        return point_request(self.request, point, output)

    @property
    def axes(self) -> List[str]:
        """Grid keys, then 'step' and 'algorithm' when they take more than one value."""
        return ([k for k, _ in self.grid] + (["step"] if len(self.steps) > 1 else [])
                + (["algorithm"] if len(self.algorithms) > 1 else []))


class _Checker:
    def __init__(self, source: Path):
        self.source = str(source)
        self.problems: List[Problem] = []

    def error(self, key: str, message: str, source: Optional[str] = None) -> None:
        p = Problem(source or self.source, key, message)
        if p not in self.problems:
            self.problems.append(p)


def point_request(base: RunRequest, point: Point, output) -> RunRequest:
    """The base request with the point's values, step and algorithm, recording into output."""
    name, options = parse_algorithm(point.algorithm)
    return base.but(more_sets=point.sets, step=point.step, algorithm=name, algorithm_options=options or None,
                    output=output)


def _positive_list(ck: _Checker, raw, key: str) -> List[float]:
    if not isinstance(raw, list) or not raw:
        ck.error(key, f"must be a non-empty list of numbers [s], got {raw!r}")
        return []
    out = []
    for i, v in enumerate(raw):
        v = as_number(v)
        if not is_number(v) or v <= 0:
            ck.error(f"{key}[{i}]", f"must be a number > 0, got {v!r}")
        else:
            out.append(float(v))
    if len(set(out)) != len(out):
        ck.error(key, "lists the same value twice")
    return out


def _check_grid(ck: _Checker, raw, base) -> List[Tuple[str, Tuple[Any, ...]]]:
    grid: List[Tuple[str, Tuple[Any, ...]]] = []
    if not isinstance(raw, dict) or not raw:
        ck.error("grid", "must be a non-empty mapping unit.parameter -> [values]")
        return grid
    units = {u.name: u for u in base.units}
    for ref, values in raw.items():
        key = f"grid.{ref}"
        try:
            uname, var = split_ref(str(ref), units)
        except ValueError as exc:
            ck.error(key, str(exc))
            continue
        if uname not in units:
            ck.error(key, f"the scenario has no unit '{uname}'{hint(uname, units)}")
            continue
        info = base.infos[uname]
        v = info.variables.get(var)
        if v is None:
            ck.error(key, f"unit '{uname}' has no variable '{var}'{hint(var, info.variables)}")
            continue
        if v.causality != "parameter":
            ck.error(key, f"'{var}' is not a parameter (causality {v.causality})")
            continue
        if not isinstance(values, list) or not values:
            ck.error(key, f"must be a non-empty list of values, got {values!r}")
            continue
        coerced = []
        for i, value in enumerate(values):
            c, reason = coerce_value(v, value)
            if reason:
                ck.error(f"{key}[{i}]", reason)
            else:
                coerced.append(c)
        if len(set(map(repr, coerced))) != len(coerced):
            ck.error(key, "lists the same value twice")
        grid.append((str(ref), tuple(coerced)))
    return grid


def _check_metrics(ck: _Checker, raw, profile, base) -> List[str]:
    if raw is None:
        raw = list(profile.default_metrics)
    if not isinstance(raw, list) or not raw:
        ck.error("metrics", "must be a non-empty list of metric names")
        return []
    recorded = {f"{u}.{v}" for u, v in base.recording.variables}
    names = []
    for i, name in enumerate(raw):
        metric = profile.metric(str(name))
        if metric is None:
            ck.error(f"metrics[{i}]", f"unknown metric '{name}'{hint(str(name), profile.metrics)} "
                                      f"(known: {', '.join(profile.metrics)}; or max:, min:, absmax:, "
                                      f"rms:, mean:, final: followed by a column)")
            continue
        missing = [c for c in metric.columns if c not in recorded]
        if missing:
            ck.error(f"metrics[{i}]", f"'{name}' needs the column(s) {', '.join(missing)}, which the "
                                      f"scenario does not record (add them to recording.variables)")
            continue
        names.append(str(name))
    if len(set(names)) != len(names):
        ck.error("metrics", "lists the same metric twice")
    return names


def _check_points(ck: _Checker, base: RunRequest, points: List[Point], output: str) -> None:
    """Every combination loaded as a scenario; its problems, once each, under the point."""
    seen = set()
    for p in points:
        try:
            loading.load(point_request(base, p, output))
        except ScenarioError as exc:
            for q in exc.problems:
                if (q.key, q.message) in seen:
                    continue
                seen.add((q.key, q.message))
                where = f"run ({p.label()}{', ' if p.values else ''}step {p.step:g}, {p.algorithm})"
                ck.error(f"{where}: {q.key}", q.message, source=q.source)


def _read_raw(path: Path, ck, overrides) -> dict:
    try:
        raw = compose.load_yaml(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise StudyError([Problem(str(path), "", f"cannot read the study file: {exc}")]) from exc
    if not isinstance(raw, dict):
        raise StudyError([Problem(str(path), "", "a study file is a mapping (scenario:, grid:, ...)")])
    raw.update(overrides or {})
    for k in raw:
        if k not in TOP_KEYS:
            ck.error(str(k), f"unknown key{hint(str(k), TOP_KEYS)} (known: {', '.join(TOP_KEYS)})")
    if not isinstance(raw.get("scenario"), str):
        ck.error("scenario", "missing: the base scenario file (relative to the study file)")
        raise StudyError(ck.problems)
    return raw


def _positive_number(ck, raw: dict, key: str, what: str):
    return positive_number(ck, key, raw.get(key), f"must be a number > 0 [s]{what}")


def _check_algorithms(ck, raw: dict, base) -> List[str]:
    algorithms = raw.get("algorithms")
    if algorithms is None:
        return [base.algorithm.name]
    if not isinstance(algorithms, list) or not algorithms:
        ck.error("algorithms", "must be a non-empty list of algorithm names")
        return []
    for i, a in enumerate(algorithms):
        try:
            name, _ = parse_algorithm(a)
        except ValueError as exc:
            ck.error(f"algorithms[{i}]", str(exc))
            continue
        if name not in REGISTRY:
            ck.error(f"algorithms[{i}]", f"unknown algorithm '{name}'{hint(name, REGISTRY)} "
                                         f"(known: {', '.join(canonical_names())})")
    algorithms = [str(a) for a in algorithms]
    if len(set(algorithms)) != len(algorithms):
        ck.error("algorithms", "lists the same algorithm twice")
    return algorithms


def _check_maps(ck, raw: dict, grid, profile, base) -> list:
    maps = raw.get("maps") or []
    if not isinstance(maps, list):
        ck.error("maps", "must be a list of runs: 'worst', 'best', or a mapping of grid values")
        return []
    grid_keys = [k for k, _ in grid]
    for i, m in enumerate(maps):
        if isinstance(m, str) and m in ("worst", "best"):
            continue
        if isinstance(m, dict) and m and all(k in grid_keys for k in m):
            continue
        ck.error(f"maps[{i}]", f"must be 'worst', 'best' or a mapping of grid keys ({', '.join(grid_keys)}) "
                               f"to values, got {m!r}")
    if maps and profile.workspace_map is None:
        ck.error("maps", "this study's profile draws no workspace map")
    elif maps:
        recorded = {f"{u}.{v}" for u, v in base.recording.variables}
        missing = [c for c in profile.map_columns if c not in recorded]
        if missing:
            ck.error("maps", f"a workspace map needs the column(s) {', '.join(missing)}, which the scenario "
                             f"does not record (add them to recording.variables)")
    return maps


def load_study(path, profile, overrides: Optional[Dict[str, Any]] = None, fmu_dir: Optional[Path] = None) -> Study:
    """Read and check a study file; ``overrides``: top-level keys replacing the file's
    (the command line's ``--output``, tests); fmu_dir: a folder whose FMU files replace
    the base scenario's of the same name. Raises :class:`StudyError`."""
    path = Path(path).resolve()
    ck = _Checker(path)
    raw = _read_raw(path, ck, overrides)
    scenario_path = (path.parent / raw["scenario"]).resolve()
    stop = _positive_number(ck, raw, "stop", "")
    request = RunRequest(scenario_path, stop=stop, fmu_dir=fmu_dir)
    try:
        base = loading.load(request)
    except FileNotFoundError as exc:
        ck.error("scenario", f"no such file: {scenario_path}")
        raise StudyError(ck.problems) from exc
    except ScenarioError as exc:
        raise StudyError(ck.problems + exc.problems) from exc
    grid = _check_grid(ck, raw.get("grid"), base)
    steps = _positive_list(ck, raw["steps"], "steps") if raw.get("steps") is not None else [base.step]
    algorithms = _check_algorithms(ck, raw, base)
    metrics = _check_metrics(ck, raw.get("metrics"), profile, base)
    if not isinstance(raw.get("keep_results", False), bool):
        ck.error("keep_results", f"must be true or false, got {raw['keep_results']!r}")
    timeout = _positive_number(ck, raw, "timeout", " (wall time per run)")
    maps = _check_maps(ck, raw, grid, profile, base)
    output = raw.get("output")
    if output is not None and not isinstance(output, str):
        ck.error("output", f"must be a folder path (relative to the study file), got {output!r}")
        output = None
    out = (path.parent / output).resolve() if output else base.output.parent / f"study_{path.stem}"
    if ck.problems:
        raise StudyError(ck.problems)
    combos = itertools.product(*[[(k, v) for v in values] for k, values in grid])
    points = [Point(tuple(c), h, a) for c in combos for h in steps for a in algorithms]
    _check_points(ck, request, points, str(out))
    if ck.problems:
        raise StudyError(ck.problems)
    return Study(source=path, name=str(raw.get("name") or path.stem), description=str(raw.get("description") or ""),
                 scenario=scenario_path, grid=tuple(grid), steps=tuple(steps), algorithms=tuple(algorithms),
                 metrics=tuple(metrics), stop=stop, output=out, keep_results=bool(raw.get("keep_results", False)),
                 maps=tuple(maps), timeout=timeout, points=tuple(points), base=base, request=request)
