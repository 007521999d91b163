"""The model-exchange part of a C twin's FMI 2.0 model description (one binary offers
both interfaces, ``fmukit/c/fmi2_slave.c``): what :func:`add_model_exchange` adds to the
co-simulation description :mod:`fmukit.twins` writes.

* ``<ModelExchange>`` (before ``<CoSimulation>``, FMI 2.0's element order) with the same
  modelIdentifier and capabilities (FMU state get/set/serialise);
* each state of :class:`fmukit.catalogue.ModelExchange`: an existing Real variable, or a
  local one appended after the Python unit's variables; then one ``der(<state>)`` local
  per state with ``derivative=`` its state's index and the state's unit per second;
* ``numberOfEventIndicators``;
* ModelStructure: ``Derivatives`` (the state vector's order), ``InitialUnknowns`` with the
  added states and every derivative (FMI 2.0: states and derivatives of initial
  "calculated"), and the outputs' ``dependencies`` extended by the model-exchange
  feedthrough (the union holds for both interfaces: a dependency declared and not used
  by a co-simulation step is the conservative side FMI 2.0 allows).
"""
from __future__ import annotations

from typing import Dict
from xml.etree import ElementTree as ET

from fmukit.catalogue import ModelExchange

#: base units of the unit names a state may be given that the description may not yet define
_KNOWN_UNITS: Dict[str, Dict[str, int]] = {
    "1": {}, "rad": {"rad": 1}, "m": {"m": 1}, "m3": {"m": 3}, "s": {"s": 1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
}


def derivative_unit(unit: str) -> str:
    """The unit of the rate of a quantity in ``unit``: rad -> rad/s, m/s -> m/s2, 1 -> 1/s."""
    if unit.endswith("/s"):
        return unit + "2"
    return unit + "/s"


def _base_exponents(unit: str, defined: Dict[str, Dict[str, int]]) -> Dict[str, int]:
    if unit in defined:
        return dict(defined[unit])
    if unit in _KNOWN_UNITS:
        return dict(_KNOWN_UNITS[unit])
    for suffix, power in (("/s2", 2), ("/s", 1)):
        if unit.endswith(suffix):
            base = _base_exponents(unit[: -len(suffix)], defined)
            base["s"] = base.get("s", 0) - power
            return {k: v for k, v in base.items() if v}
    raise ValueError(f"model exchange: unit {unit!r} of a state has no known base units "
                     f"(known: {sorted({*defined, *_KNOWN_UNITS})}, and those per s or s2)")


def _ensure_unit(root: ET.Element, unit: str) -> None:
    unit_defs = root.find("UnitDefinitions")
    defined = {u.get("name"): {k: int(v) for k, v in u.find("BaseUnit").attrib.items()}
               for u in unit_defs.findall("Unit") if u.find("BaseUnit") is not None}
    if unit in defined:
        return
    base = _base_exponents(unit, defined)
    node = ET.SubElement(unit_defs, "Unit", name=unit)
    ET.SubElement(node, "BaseUnit", {k: str(v) for k, v in base.items()})


def _local_real(name: str, vr: int, unit: str, description: str, derivative: int = 0) -> ET.Element:
    sv = ET.Element("ScalarVariable", {"name": name, "valueReference": str(vr), "description": description,
                                       "causality": "local", "variability": "continuous", "initial": "calculated"})
    real = ET.SubElement(sv, "Real", unit=unit)
    if derivative:
        real.set("derivative", str(derivative))
    return sv


def add_model_exchange(root: ET.Element, spec: ModelExchange, identifier: str) -> None:
    """Extend the FMI 2.0 co-simulation description ``root`` (in place) by the
    model-exchange interface ``spec`` (module doc); identifier: its modelIdentifier."""
    variables = root.find("ModelVariables")
    rows = variables.findall("ScalarVariable")
    index = {sv.get("name"): k for k, sv in enumerate(rows, start=1)}
    next_vr = 1 + max(int(sv.get("valueReference")) for sv in rows)
    added = []
    state_index = []
    for state in spec.states:
        if state.name in index:
            sv = rows[index[state.name] - 1]
            if sv.find("Real") is None or sv.get("variability", "continuous") != "continuous":
                raise ValueError(f"model exchange of {identifier}: state {state.name!r} is not a continuous Real")
        else:
            _ensure_unit(root, state.unit)
            sv = _local_real(state.name, next_vr, state.unit, state.description)
            next_vr += 1
            variables.append(sv)
            rows.append(sv)
            index[state.name] = len(rows)
            added.append(len(rows))
        state_index.append(index[state.name])
    derivatives = []
    for state, k in zip(spec.states, state_index):
        unit = derivative_unit(rows[k - 1].find("Real").get("unit", "1"))
        _ensure_unit(root, unit)
        sv = _local_real(f"der({state.name})", next_vr, unit, f"time derivative of {state.name}", derivative=k)
        next_vr += 1
        variables.append(sv)
        rows.append(sv)
        derivatives.append(len(rows))

    cs = root.find("CoSimulation")
    me = ET.Element("ModelExchange", {
        "modelIdentifier": identifier, "completedIntegratorStepNotNeeded": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true"})
    root.insert(list(root).index(cs), me)
    root.set("numberOfEventIndicators", str(spec.event_indicators))
    _structure(root, spec, index, added, derivatives)


def _structure(root: ET.Element, spec: ModelExchange, index: Dict[str, int], added, derivatives) -> None:
    causality = {sv.get("name"): sv.get("causality", "local")
                 for sv in root.find("ModelVariables").findall("ScalarVariable")}
    for output, inputs in spec.feedthrough.items():
        wrong = [name for name in inputs if causality.get(name) != "input"]
        if causality.get(output) != "output" or wrong:
            raise ValueError(f"model-exchange feedthrough {output!r} <- {inputs}: {output!r} must be an output "
                             f"and {wrong or 'its inputs'} inputs")
    structure = root.find("ModelStructure")
    by_index = {k: name for name, k in index.items()}
    outputs = structure.find("Outputs")
    for unknown in outputs.findall("Unknown") if outputs is not None else ():
        name = by_index[int(unknown.get("index"))]
        deps = {int(d) for d in (unknown.get("dependencies") or "").split()}
        deps |= {index[i] for i in spec.feedthrough.get(name, ())}
        unknown.set("dependencies", " ".join(str(d) for d in sorted(deps)))
    if derivatives:  # FMI 2.0: no empty Derivatives element
        node = ET.Element("Derivatives")
        for k in derivatives:
            ET.SubElement(node, "Unknown", index=str(k))
        structure.insert(1 if outputs is not None else 0, node)
    initial = structure.find("InitialUnknowns")
    if initial is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
    unknowns = {int(u.get("index")): u for u in initial.findall("Unknown")}
    for k in [*added, *derivatives]:
        unknowns.setdefault(k, ET.Element("Unknown", index=str(k)))
    for u in list(initial):
        initial.remove(u)
    for k in sorted(unknowns):
        initial.append(unknowns[k])
