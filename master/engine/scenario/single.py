"""One FMU as a scenario, the way ``fmpy simulate`` runs it.

:func:`scenario_data(info, options)` builds the scenario mapping of a single FMU, which
the loader (:mod:`master.engine.loading`) checks like any scenario file:

* one unit, named after the FMU file (letters, digits and ``_``; ``integrator.fmu`` ->
  ``integrator``); a ``--set`` may name the variable alone (``k=2``, as for the FMU
  there is no other unit) or with the unit (``integrator.k=2``);
* start, stop and step from the FMU's ``<DefaultExperiment>``, each overridden by
  ``options.start/stop/step`` (``--start/--stop/--step``); a stop time or step that
  neither gives is a problem naming the attribute and the option to pass;
* no connections: every input keeps its start value (or a ``--set`` value), which the
  check's warning lists;
* every output recorded, the output folder ``results/<file stem>`` unless
  ``options.output`` says otherwise.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Dict, List

from master.engine.fmi import FmuInfo
from master.engine.scenario.model import LoadOptions, Problem, ScenarioError


def is_fmu(path) -> bool:
    """An FMU archive (``.fmu``) or an unpacked FMU folder (``modelDescription.xml`` in it)."""
    path = Path(path)
    return path.suffix.lower() == ".fmu" or (path.is_dir() and (path / "modelDescription.xml").exists())


def unit_name(path: Path) -> str:
    """The unit's name in the scenario: the file stem as an identifier."""
    name = re.sub(r"\W", "_", Path(path).stem) or "fmu"
    return "_" + name if name[0].isdigit() else name


def _experiment(info: FmuInfo, options: LoadOptions) -> tuple:
    """(start, stop, step, problems): the DefaultExperiment with the options on top."""
    de = info.md.defaultExperiment
    given = {a: getattr(de, a, None) if de is not None else None for a in ("startTime", "stopTime", "stepSize")}
    src = str(info.path)
    problems: List[Problem] = []
    values: Dict[str, Any] = {}
    for attr, option, flag in (("startTime", options.start, "--start"), ("stopTime", options.stop, "--stop"),
                               ("stepSize", options.step, "--step")):
        if option is not None:
            values[attr] = option
        elif given[attr] is not None:
            values[attr] = float(given[attr])
        elif attr == "startTime":
            values[attr] = 0.0
        else:
            where = "has no <DefaultExperiment>" if de is None else f"<DefaultExperiment> has no {attr}"
            problems.append(Problem(src, "DefaultExperiment", f"the FMU {where}: give {flag} SECONDS"))
    return values.get("startTime"), values.get("stopTime"), values.get("stepSize"), problems


def scenario_data(info: FmuInfo, options: LoadOptions = LoadOptions()) -> dict:
    """The scenario mapping of one FMU (raises ScenarioError when the time is not given)."""
    start, stop, step, problems = _experiment(info, options)
    if problems:
        raise ScenarioError(problems)
    return {"name": info.model_name or unit_name(info.path),
            "description": info.md.description or "",
            "units": {unit_name(info.path): {"fmu": str(info.path.resolve())}},
            "connections": [], "start": start, "stop": stop, "step": step}
