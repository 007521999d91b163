"""Checking the FMU instances of a scenario (its ``units`` section: one instance of an FMU
per unit; a table unit is checked by :mod:`.check_tables`) and the ``--set`` overrides
against the FMUs' model descriptions."""
from __future__ import annotations

import re
from pathlib import Path
from typing import List


from master.engine.fmi import INTERFACES, FmiLoadError, FmuInfo
from master.engine.patterns import hint as _hint
from master.engine.scenario.check_integrator import check_atol, check_solver
from master.engine.scenario.check_tables import check_table_unit, is_table_spec
from master.engine.scenario.names import coerce_value, positive_number
from master.engine.separate import wine_problem
from master.engine.tables import is_table

UNIT_KEYS = ("fmu", "parameters", "start", "description", "tolerance", "process", "interface", "atol", "solver")
#: where a unit's FMU runs: in the stepping process, or in a host process of its own
PROCESSES = ("same", "separate", "wine")


def check_tolerance(ck, key: str, raw):
    """A solver tolerance (``tolerance:`` top level or per unit): a positive number, or None
    when not given."""
    return positive_number(ck, key, raw, "must be a positive number (the relative tolerance given to the FMU's "
                                         "solver)")


def resolve_tolerance(unit: dict, info, scenario_tolerance):
    """(tolerance, where from) of one unit: its own, else the scenario's, else the FMU's
    DefaultExperiment tolerance, else (None, None): the FMU is given none (and a table unit,
    which has no solver, none)."""
    if unit.get("table") is not None:
        return None, None
    for value, source in ((unit.get("tolerance"), "unit"), (scenario_tolerance, "scenario"),
                          (info.default_tolerance if info is not None else None, "fmu")):
        if value is not None:
            return value, source
    return None, None


def unit_name_problem(name) -> str:
    """Why ``name`` cannot name a unit ('' when it can). Any text the SSP standard allows
    for a system or component name is a unit name (``sub-system.Add``, ``Gain 1``); only
    an empty name, one with blanks at its ends, or one holding a control character
    (a line break, a tab) is refused: results, messages and ``unit.variable`` references
    show the name as it is written."""
    if not isinstance(name, str) or not name:
        return f"a unit name must be a non-empty text, got {name!r}"
    if name.strip() != name:
        return f"unit name {name!r} begins or ends with a blank"
    if re.search(r"[\x00-\x1f\x7f]", name):
        return f"unit name {name!r} holds a control character"
    return ""


def check_units(ck, raw) -> List[dict]:
    units: List[dict] = []
    if raw is None:
        ck.error("units", "missing: the scenario needs at least one unit")
        return units
    if not isinstance(raw, dict) or not raw:
        ck.error("units", "must be a non-empty mapping unit name -> {fmu: ..., parameters: ..., start: ...}")
        return units
    for name, spec in raw.items():
        key = f"units.{name}"
        problem = unit_name_problem(name)
        if problem:
            ck.error(key, problem)
            continue
        if isinstance(spec, str):
            spec = {"fmu": spec}
        if not isinstance(spec, dict):
            ck.error(key, "must be a mapping with at least 'fmu' (or 'table')")
            continue
        if is_table_spec(spec):
            table = check_table_unit(ck, name, spec)
            if table is not None:
                units.append(table)
            continue
        if isinstance(spec.get("fmu"), str) and is_table(spec["fmu"]):
            ck.error(f"{key}.fmu", f"{spec['fmu']} is a table file, not an FMU; a table unit is written "
                                   f"'{name}: {{table: {spec['fmu']}}}'")
            ck.failed_units.add(name)
            continue
        for k in spec:
            if k not in UNIT_KEYS:
                ck.error(f"{key}.{k}", f"unknown key{_hint(str(k), UNIT_KEYS)} (known: {', '.join(UNIT_KEYS)})")
        if "fmu" not in spec or not isinstance(spec["fmu"], str):
            ck.error(f"{key}.fmu", "missing: path of the FMU file (relative to the scenario file)")
            continue
        fmu = (ck.base / spec["fmu"]).resolve() if not Path(spec["fmu"]).is_absolute() else Path(spec["fmu"])
        interface = spec.get("interface")
        if interface is not None and interface not in INTERFACES:
            ck.error(f"{key}.interface", f"'{interface}' is not one of {', '.join(INTERFACES)}")
            ck.failed_units.add(name)
            continue
        try:
            info = FmuInfo(fmu, interface)
        except FmiLoadError as exc:
            ck.error(f"{key}.interface" if interface is not None and "interface" in str(exc) else f"{key}.fmu", str(exc))
            ck.failed_units.add(name)
            continue
        missing = info.binary_problem()
        process = spec.get("process", "wine" if missing and "win64" in info.platforms else "same")
        if missing and process != "wine":
            ck.error(f"{key}.fmu", missing)
            ck.failed_units.add(name)
            continue
        if process == "wine":
            refusal = wine_problem(info)
            if refusal:
                ck.error(f"{key}.fmu", refusal)
                ck.failed_units.add(name)
                continue
        ck.infos[name] = info
        unit = {"name": name, "fmu": fmu, "parameters": {}, "start": {},
                "tolerance": check_tolerance(ck, f"{key}.tolerance", spec.get("tolerance")),
                "atol": check_atol(ck, f"{key}.atol", spec.get("atol")),
                "solver": check_solver(ck, f"{key}.solver", spec.get("solver")),
                "process": process}
        if unit["process"] not in PROCESSES:
            ck.error(f"{key}.process", f"must be one of {', '.join(PROCESSES)}, got {unit['process']!r}")
        elif unit["process"] != "same" and info.fmi_major != 2:
            ck.error(f"{key}.process", f"{unit['process']}: only FMI 2.0 co-simulation FMUs run in a host process "
                                       f"(this FMU is FMI {info.fmi_version})")
        for section in ("parameters", "start"):
            values = spec.get(section) or {}
            if not isinstance(values, dict):
                ck.error(f"{key}.{section}", "must be a mapping variable -> value")
                continue
            for var, value in values.items():
                set_value(ck, unit, info, section, str(var), value, f"{key}.{section}.{var}")
        units.append(unit)
    return units



def set_value(ck, unit: dict, info: FmuInfo, section: str, var: str, value, key: str):
    v = info.variables.get(var)
    if v is None:
        ck.error(key, f"unit '{unit['name']}' has no variable '{var}'"
                      f"{info.why_missing(var) or _hint(var, info.variables)}")
        return
    if section == "parameters" and v.causality != "parameter":
        ck.error(key, f"'{var}' is not a parameter (causality {v.causality})"
                        + ("; put it under 'start'" if v.settable_start else ""))
        return
    if section == "start":
        if v.causality == "parameter":
            ck.error(key, f"'{var}' is a parameter; put it under 'parameters'")
            return
        if not v.settable_start:
            ck.error(key, f"'{var}' (causality {v.causality}, variability {v.variability}, "
                            f"initial {v.initial}) cannot be given a start value")
            return
    coerced, reason = coerce_value(v, value)
    if reason:
        ck.error(key, reason)
        return
    unit[section][var] = coerced
