"""The scenario check: one pass over a mapping (as read from YAML), every problem gathered.

:func:`parse` runs the checks of :mod:`.check_instances`, :mod:`.check_connections` and
:mod:`.check_run` on a :class:`Checker` that collects problems and warnings, each naming
the file in which the key stands (``origins``: key path -> file, for scenarios composed
with ``extends``), and builds the frozen :class:`Scenario` when there is none.
"""
from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import Any, Dict, List, Mapping, Optional

from master.engine.fmi import FmuInfo
from master.engine.patterns import hint
from master.engine.scenario.check_connections import check_connections, check_unconnected
from master.engine.scenario.check_run import (check_algorithm, check_on_discard, check_output, check_plots,
                                              check_recording, check_time, check_volume)
from master.engine.scenario.check_instances import check_tolerance, check_units, resolve_tolerance
from master.engine.graph import dependency_order
from master.engine.scenario.check_groups import check_groups
from master.engine.scenario.check_integrator import resolve_integrator
from master.engine.scenario.check_tables import check_table_ranges
from master.engine.scenario.model import CheckContext, LoadOptions, Problem, Scenario, ScenarioError, UnitSpec

TOP_KEYS = ("name", "description", "extends", "units", "connections", "algorithm", "start", "stop", "step",
            "recording", "output", "plots", "allow_non_finite", "on_discard", "tolerance", "model_exchange_groups",
            "atol", "solver", "loop")


class Checker:
    """Problems, warnings and the FMU infos found while checking one scenario."""

    def __init__(self, data, source: Path, base_dir: Optional[Path], origins: Mapping[str, str] = {}):
        self.data = data
        self.source = source
        self.src = str(source)
        self.base = Path(base_dir) if base_dir is not None else source.parent
        self.origins = dict(origins)
        self.problems: List[Problem] = []
        self.warnings: List[Problem] = []
        self.infos: Dict[str, FmuInfo] = {}
        self.failed_units: set = set()  # declared, but their FMU could not be read

    def origin(self, key: str) -> str:
        """The file in which ``key`` (a key path such as ``units.arm.parameters.K`` or
        ``connections[3]``) stands: the item itself when it has a recorded origin (an SSP
        connection element), else the longest prefix with one."""
        token = key.split(" ", 1)[0]
        if token in self.origins:  # an item of a list: connections[3]
            return self.origins[token]
        path = token.split("[", 1)[0]
        while path:
            if path in self.origins:
                return self.origins[path]
            path = path.rpartition(".")[0]
        return self.src

    def error(self, key: str, message: str):
        self.problems.append(Problem(self.origin(key), key, message))

    def warn(self, key: str, message: str):
        self.warnings.append(Problem(self.origin(key), key, message))


def parse(data: Any, source: Path, base_dir: Optional[Path] = None, options: LoadOptions = LoadOptions(),
          origins: Mapping[str, str] = {}) -> Scenario:
    """Check a scenario mapping and build the frozen :class:`Scenario`; raises
    :class:`ScenarioError` with every problem. Relative paths resolve against base_dir
    (default: the folder of ``source``)."""
    ck = Checker(data, Path(source), base_dir, origins)
    if not isinstance(data, dict):
        raise ScenarioError([Problem(ck.src, "", "the scenario must be a YAML mapping "
                                                 f"(got {type(data).__name__})")])
    for key in data:
        if key not in TOP_KEYS:
            ck.error(str(key), f"unknown key{hint(str(key), TOP_KEYS)} (known: {', '.join(TOP_KEYS)})")
    tolerance = check_tolerance(ck, "tolerance", data.get("tolerance"))
    units = check_units(ck, data.get("units"))
    connections = check_connections(ck, data.get("connections") or [], units)
    check_unconnected(ck, units, connections)
    t0, t1, h, n = check_time(ck, data, options.step, options.stop, options.start)
    check_table_ranges(ck, units, t0, t1)
    names = tuple(u["name"] for u in units)
    comps = dependency_order(names, [(c.src_unit, c.dst_unit) for c in connections])
    context = CheckContext(names, tuple(n_ for comp in comps for n_ in comp), tuple(connections),
                           MappingProxyType(dict(ck.infos)), h)
    algo = check_algorithm(ck, data.get("algorithm"), options.algorithm, options.algorithm_options,
                               context, options.algorithms)
    recording = check_recording(ck, data.get("recording"), units, n)
    out = check_output(ck, data.get("output"), options.output)
    check_volume(ck, recording, n, out)
    plots = check_plots(ck, data.get("plots"), options.figures)
    name = data.get("name", ck.source.stem)
    if not isinstance(name, str):
        ck.error("name", f"must be a string, got {name!r}")
    allow_non_finite = data.get("allow_non_finite", False)
    if not isinstance(allow_non_finite, bool):
        ck.error("allow_non_finite", f"must be true or false, got {allow_non_finite!r}")
    on_discard = check_on_discard(ck, data.get("on_discard", "stop"), algo, context)
    groups, group_options = check_groups(ck, data.get("model_exchange_groups"), units, algo)
    integrator = resolve_integrator(ck, data, units, algo,
                                    [g for g, (_, solver) in zip(groups, group_options) if solver is None])
    loop = data.get("loop", "compiled")
    if loop not in ("compiled", "python"):
        ck.error("loop", f"must be compiled or python, got {loop!r}")
    if ck.problems:
        raise ScenarioError(ck.problems, ck.warnings)
    specs = tuple(UnitSpec(u["name"], u["fmu"], MappingProxyType(u["parameters"]),
                           MappingProxyType(u["start"]), *resolve_tolerance(u, ck.infos.get(u["name"]), tolerance),
                           MappingProxyType(u["table"]) if u.get("table") is not None else None,
                           u.get("process", "same"), *integrator.get(u["name"], (None, None)))
                  for u in units)
    return Scenario(ck.source, str(name), str(data.get("description", "") or ""), specs,
                    tuple(connections), algo, t0, t1, h, n, recording, out, plots,
                    tuple(str(w) for w in ck.warnings), MappingProxyType(dict(ck.infos)), allow_non_finite is True,
                    on_discard, groups, group_options, loop)
