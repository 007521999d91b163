"""modelDescription.xml of an exported FMU (FMI 2.0 or 3.0 co-simulation): the exposed
variables with the units, descriptions and variability of the unit variables they map
to, the units' definitions, the scenario's DefaultExperiment (its step: the inner step
times the recording interval), ``canHandleVariableCommunicationStepSize="false"`` and no
FMU state."""
from __future__ import annotations

from typing import Dict, List
from xml.etree import ElementTree as ET

from master.engine.export.plan import ContainerPlan, Exposed
from master.engine.units_of_measure import BASE, resolve

GENERATION_TOOL = "endo-am-cosim master export-fmu"
#: FMI 3.0 element of each kind
_FMI3_ELEMENT = {"real": "Float64", "int": "Int32", "bool": "Boolean", "string": "String"}
_FMI2_ELEMENT = {"real": "Real", "int": "Integer", "bool": "Boolean", "string": "String"}


def _number(x: float) -> str:
    return repr(float(x))


def _start_text(kind: str, value) -> str:
    if kind == "real":
        return _number(float(value))
    if kind == "bool":
        return "true" if value in (True, 1, "true", "1") else "false"
    if kind == "int":
        return str(int(value))
    return str(value)


def _variability(e: Exposed) -> str:
    if e.causality == "parameter":
        return e.var.variability if e.var.variability in ("fixed", "tunable") else "fixed"
    return "continuous" if e.kind == "real" and e.var.variability == "continuous" else "discrete"


def _units(p: ContainerPlan, parent: ET.Element) -> None:
    used: Dict[str, dict] = {}
    for e in p.exposed:
        if e.kind == "real" and e.var.unit:
            used.setdefault(e.var.unit, p.units[e.unit].info.unit_definitions)
    if not used:
        return
    defs = ET.SubElement(parent, "UnitDefinitions")
    for name, definitions in used.items():
        unit = ET.SubElement(defs, "Unit", name=name)
        resolved = resolve(name, definitions)
        if resolved is None:
            continue
        exponents, factor, offset = resolved
        attrs = {b: str(x) for b, x in zip(BASE, exponents) if x}
        if factor != 1.0:
            attrs["factor"] = _number(factor)
        if offset != 0.0:
            attrs["offset"] = _number(offset)
        ET.SubElement(unit, "BaseUnit", attrs)


def _experiment(p: ContainerPlan, root: ET.Element) -> None:
    sc = p.scenario
    attrs = {"startTime": _number(sc.start), "stopTime": _number(sc.stop),
             "stepSize": _number(sc.step * sc.recording.interval)}
    tols = {u.tolerance for u in sc.units if u.tolerance is not None}
    if len(tols) == 1:
        attrs["tolerance"] = _number(tols.pop())
    ET.SubElement(root, "DefaultExperiment", attrs)


def _attributes(e: Exposed, vr: int) -> Dict[str, str]:
    attrs = {"name": e.name, "valueReference": str(vr), "causality": e.causality, "variability": _variability(e)}
    if e.var.description:
        attrs["description"] = e.var.description
    return attrs


def _has_start(e: Exposed) -> bool:
    return e.causality in ("input", "parameter") and e.start is not None


def _fmi2(p: ContainerPlan, token: str, identifier: str) -> ET.Element:
    sc = p.scenario
    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName=sc.name, guid=token,
                      generationTool=GENERATION_TOOL, variableNamingConvention="structured",
                      numberOfEventIndicators="0")
    if sc.description:
        root.set("description", sc.description)
    ET.SubElement(root, "CoSimulation", modelIdentifier=identifier, canHandleVariableCommunicationStepSize="false",
                  canGetAndSetFMUstate="false", canSerializeFMUstate="false", canNotUseMemoryManagementFunctions="true")
    _units(p, root)
    _experiment(p, root)
    variables = ET.SubElement(root, "ModelVariables")
    outputs: List[int] = []
    for n, e in enumerate(p.exposed, start=1):
        attrs = _attributes(e, n)
        if e.causality == "parameter":
            attrs["initial"] = "exact"
        sv = ET.SubElement(variables, "ScalarVariable", attrs)
        typed = ET.SubElement(sv, _FMI2_ELEMENT[e.kind])
        if e.kind == "real" and e.var.unit:
            typed.set("unit", e.var.unit)
        if _has_start(e):
            typed.set("start", _start_text(e.kind, e.start))
        if e.causality == "output":
            outputs.append(n)
    structure = ET.SubElement(root, "ModelStructure")
    if outputs:
        out = ET.SubElement(structure, "Outputs")
        init = ET.SubElement(structure, "InitialUnknowns")
        for n in outputs:
            ET.SubElement(out, "Unknown", index=str(n))
            ET.SubElement(init, "Unknown", index=str(n))
    return root


def _fmi3(p: ContainerPlan, token: str, identifier: str) -> ET.Element:
    sc = p.scenario
    root = ET.Element("fmiModelDescription", fmiVersion="3.0", modelName=sc.name, instantiationToken=token,
                      generationTool=GENERATION_TOOL, variableNamingConvention="structured")
    if sc.description:
        root.set("description", sc.description)
    ET.SubElement(root, "CoSimulation", modelIdentifier=identifier, canHandleVariableCommunicationStepSize="false",
                  canGetAndSetFMUState="false", canSerializeFMUState="false", hasEventMode="false",
                  fixedInternalStepSize=_number(sc.step))
    _units(p, root)
    _experiment(p, root)
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", name="time", valueReference="0", causality="independent",
                  variability="continuous", description="simulation time")
    outputs: List[int] = []
    for n, e in enumerate(p.exposed, start=1):
        attrs = _attributes(e, n)
        if e.causality == "parameter":
            attrs["initial"] = "exact"
        if e.kind == "real" and e.var.unit:
            attrs["unit"] = e.var.unit
        element = ET.SubElement(variables, _FMI3_ELEMENT[e.kind], attrs)
        if _has_start(e):
            if e.kind == "string":
                ET.SubElement(element, "Start", value=str(e.start))
            else:
                element.set("start", _start_text(e.kind, e.start))
        if e.causality == "output":
            outputs.append(n)
    structure = ET.SubElement(root, "ModelStructure")
    for n in outputs:
        ET.SubElement(structure, "Output", valueReference=str(n))
    for n in outputs:
        ET.SubElement(structure, "InitialUnknown", valueReference=str(n))
    return root


def model_description(p: ContainerPlan, token: str, identifier: str) -> bytes:
    """The XML of the exported FMU (the plan's FMI version)."""
    root = (_fmi3 if p.options.fmi == 3 else _fmi2)(p, token, identifier)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
