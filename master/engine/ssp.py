"""SSP 1.0 export and import of scenarios (System Structure and Parameterization).

:func:`export_ssp(scenario, path)` writes an ``.ssp`` archive:

* ``SystemStructure.ssd``: one ``ssd:System`` with a ``ssd:Component`` per unit
  (``source="resources/<unit>.fmu"``) declaring a ``ssd:Connector`` for every input,
  output and parameter of its FMU, with type and unit; the ``ssd:Connections`` of the
  scenario (a unit conversion found by the master becomes ``ssc:LinearTransformation``);
  ``ssd:Units`` with the SI base-unit exponents; ``ssd:DefaultExperiment`` with start and
  stop time and the communication step as the OSP annotation
  ``osp:FixedStepAlgorithm baseStepSize`` (read by libcosim);
* ``resources/<unit>.ssv``: an ``ssv:ParameterSet`` per unit with the scenario's
  parameter and start values, bound to its component by ``ssd:ParameterBinding``
  (libcosim reads component-level bindings only, so there is one set per component);
* ``resources/<unit>.fmu``: the FMUs themselves;
* what SSP has no place for (the master's algorithm and options, recording, output folder,
  plots) in a ``ssc:Annotation type="org.endo-am.master"`` of the system, as JSON text of
  its ``em:Settings`` element (namespace ``urn:endo-am:master``).

:func:`load_ssp(path) -> Scenario` reads such an archive (ours or another tool's, as far
as it uses the same subset: one flat system of FMU components) back into a checked
:class:`master.scenario.Scenario`; the archive is unpacked once into a cache folder keyed
by its sha256.
"""
from __future__ import annotations

import hashlib
import json
import math
import tempfile
import zipfile
from pathlib import Path
from typing import Dict, List, Optional
from xml.etree import ElementTree as ET

from master.engine import scenario as scenario_mod
from master.engine.fmi import FmuInfo
from master.engine.units_of_measure import BASE, resolve

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "em": "urn:endo-am:master",
}
MASTER_ANNOTATION = "org.endo-am.master"
OSP_ANNOTATION = "com.opensimulationplatform"
FMU_MIME = "application/x-fmu-sharedlibrary"
SSD_NAME = "SystemStructure.ssd"
_KINDS = {"input": "input", "output": "output", "parameter": "parameter"}
_SSV_TYPE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
             "String": "String"}

for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


class SspError(Exception):
    """The archive cannot be written or read; the message names the element."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _number(x: float) -> str:
    return repr(float(x))  # shortest round-trip text of the double


def _value_text(vtype: str, value) -> str:
    if vtype == "Real":
        return _number(value)
    if vtype == "Boolean":
        return "true" if value else "false"
    return str(value)


# --------------------------------------------------------------------------- export
def _unit_element(parent: ET.Element, name: str, definitions) -> None:
    resolved = resolve(name, definitions)
    if resolved is None:
        raise SspError(f"unit '{name}' has no definition (FMU UnitDefinitions or master.units_of_measure.KNOWN)")
    exponents, factor, offset = resolved
    unit = ET.SubElement(parent, _q("ssc", "Unit"), name=name)
    attrs = {b: str(e) for b, e in zip(BASE, exponents) if e}
    if factor != 1.0:
        attrs["factor"] = _number(factor)
    if offset != 0.0:
        attrs["offset"] = _number(offset)
    ET.SubElement(unit, _q("ssc", "BaseUnit"), attrs)


def _parameter_set(unit: scenario_mod.UnitSpec, info: FmuInfo) -> bytes:
    root = ET.Element(_q("ssv", "ParameterSet"), version="1.0", name=unit.name)
    params = ET.SubElement(root, _q("ssv", "Parameters"))
    for name, value in [*unit.parameters.items(), *unit.start.items()]:
        var = info.variables[name]
        p = ET.SubElement(params, _q("ssv", "Parameter"), name=name)
        attrs = {"value": _value_text(var.type, value)}
        if var.type == "Real" and var.unit:
            attrs["unit"] = var.unit
        ET.SubElement(p, _q("ssv", _SSV_TYPE[var.type]), attrs)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _master_settings(sc: scenario_mod.Scenario) -> dict:
    return {
        "algorithm": {"name": sc.algorithm.name, "options": dict(sc.algorithm.options)},
        "recording": {"variables": [f"{u}.{v}" for u, v in sc.recording.variables],
                      "interval": sc.recording.interval},
        "output": str(sc.output),
        "plots": list(sc.plots),
        "step": sc.step,
    }


def _component(elements: ET.Element, unit, info: FmuInfo, used_units: Dict[str, object],
               files: Dict[str, bytes]) -> None:
    """The ssd:Component of one unit (connectors with type and unit, its parameter binding);
    its FMU and .ssv go into files, the units it uses into used_units."""
    comp = ET.SubElement(elements, _q("ssd", "Component"), name=unit.name, type=FMU_MIME,
                         source=f"resources/{unit.name}.fmu")
    connectors = ET.SubElement(comp, _q("ssd", "Connectors"))
    for var in info.variables.values():
        if var.causality not in _KINDS:
            continue
        conn = ET.SubElement(connectors, _q("ssd", "Connector"), name=var.name, kind=_KINDS[var.causality])
        if var.description:
            conn.set("description", var.description)
        attrs = {}
        if var.type == "Real" and var.unit:
            attrs["unit"] = var.unit
            used_units.setdefault(var.unit, info.unit_definitions)
        ET.SubElement(conn, _q("ssc", _SSV_TYPE[var.type]), attrs)
    if unit.parameters or unit.start:
        bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
        ET.SubElement(bindings, _q("ssd", "ParameterBinding"), source=f"resources/{unit.name}.ssv")
        files[f"resources/{unit.name}.ssv"] = _parameter_set(unit, info)
    files[f"resources/{unit.name}.fmu"] = Path(unit.fmu).read_bytes()


def export_ssp(sc: scenario_mod.Scenario, path: Path) -> Path:
    """Write the checked scenario ``sc`` as an SSP 1.0 archive at ``path``; return path."""
    path = Path(path)
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=sc.name)
    system = ET.SubElement(root, _q("ssd", "System"), name=sc.name)
    if sc.description:
        system.set("description", sc.description)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    used_units: Dict[str, object] = {}
    files: Dict[str, bytes] = {}
    for unit in sc.units:
        _component(elements, unit, sc.infos.get(unit.name) or FmuInfo(unit.fmu), used_units, files)
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for c in sc.connections:
        node = ET.SubElement(connections, _q("ssd", "Connection"), startElement=c.src_unit,
                             startConnector=c.src_var, endElement=c.dst_unit, endConnector=c.dst_var)
        if c.converts:
            ET.SubElement(node, _q("ssc", "LinearTransformation"), factor=_number(c.scale), offset=_number(c.offset))
    annotations = ET.SubElement(system, _q("ssd", "Annotations"))
    note = ET.SubElement(annotations, _q("ssc", "Annotation"), type=MASTER_ANNOTATION)
    ET.SubElement(note, _q("em", "Settings")).text = json.dumps(_master_settings(sc), sort_keys=True)
    if used_units:
        units = ET.SubElement(root, _q("ssd", "Units"))
        for name, definitions in used_units.items():
            _unit_element(units, name, definitions)
    experiment = ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=_number(sc.start),
                               stopTime=_number(sc.stop))
    osp = ET.SubElement(ET.SubElement(experiment, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                        type=OSP_ANNOTATION)
    algorithm = ET.SubElement(osp, _q("osp", "Algorithm"))
    ET.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=_number(sc.step))
    ET.indent(root)
    files[SSD_NAME] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(SSD_NAME, files.pop(SSD_NAME))
        for name, data in files.items():
            archive.writestr(name, data)
    tmp.replace(path)
    return path


# --------------------------------------------------------------------------- import
def extract_ssp(path: Path) -> Path:
    """Folder with the archive unpacked (cached by content hash; reused across calls)."""
    path = Path(path)
    if path.is_dir():
        return path
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:20]
    folder = Path(tempfile.gettempdir()) / f"endo_am_ssp_{digest}"
    if not (folder / SSD_NAME).is_file():
        tmp = Path(tempfile.mkdtemp(prefix="ssp_", dir=tempfile.gettempdir()))
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            if SSD_NAME not in names:
                raise SspError(f"{path}: no {SSD_NAME} in the archive")
            for name in names:  # refuse paths escaping the folder
                if name.startswith("/") or ".." in Path(name).parts:
                    raise SspError(f"{path}: unsafe member name {name!r}")
            archive.extractall(tmp)
        try:
            tmp.rename(folder)
        except OSError:  # another process extracted it meanwhile
            pass
    return folder


def _ssv_values(element: ET.Element) -> Dict[str, object]:
    values = {}
    for p in element.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        node = next(iter(p), None)
        if node is None:
            raise SspError(f"ssv parameter {name!r} has no value element")
        kind, text = node.tag.split("}")[1], node.get("value")
        if kind == "Real":
            values[name] = float(text)
        elif kind in ("Integer", "Enumeration"):
            values[name] = int(text)
        elif kind == "Boolean":
            values[name] = text.strip().lower() in ("true", "1")
        else:
            values[name] = text
    return values


def _unit_spec(comp: ET.Element, folder: Path, path: Path) -> dict:
    """The scenario entry of one ssd:Component: its FMU, parameters and start values."""
    name, source = comp.get("name"), comp.get("source")
    if comp.get("type", FMU_MIME) != FMU_MIME or not source:
        raise SspError(f"{path}: component {name!r} is not an FMU (type {comp.get('type')!r})")
    spec: dict = {"fmu": str(folder / source)}
    values: Dict[str, object] = {}
    for binding in comp.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if binding.get("prefix"):
            raise SspError(f"{path}: component {name!r}: ParameterBinding prefixes are not supported")
        if binding.get("source"):
            values.update(_ssv_values(ET.parse(folder / binding.get("source")).getroot()))
        for inline in binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
            values.update(_ssv_values(inline))
    if values:
        info = FmuInfo(spec["fmu"])
        params = {k: v for k, v in values.items() if k in info.variables and info.variables[k].causality == "parameter"}
        spec["parameters"] = params
        spec["start"] = {k: v for k, v in values.items() if k not in params}
    return spec


def load_ssp(path: Path, options: scenario_mod.LoadOptions = scenario_mod.LoadOptions()) -> scenario_mod.Scenario:
    """Read an SSP archive (or unpacked folder) into a checked Scenario (options: the
    overrides, as for :func:`master.engine.scenario.load`)."""
    path = Path(path)
    folder = extract_ssp(path)
    root = ET.parse(folder / SSD_NAME).getroot()
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise SspError(f"{path}: {SSD_NAME} is not an SSP 1.0 SystemStructureDescription")
    system = root.find("ssd:System", NS)
    if system is None:
        raise SspError(f"{path}: no ssd:System")
    data: dict = {"name": root.get("name") or system.get("name") or path.stem,
                  "description": system.get("description") or f"imported from {path.name}"}
    units = {comp.get("name"): _unit_spec(comp, folder, path)
             for comp in system.findall("ssd:Elements/ssd:Component", NS)}
    if system.find("ssd:Elements/ssd:System", NS) is not None:
        raise SspError(f"{path}: nested systems are not supported (flatten the system)")
    data["units"] = units
    connections: List[str] = []
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        if not c.get("startElement") or not c.get("endElement"):
            raise SspError(f"{path}: connection to the system's own connectors is not supported")
        connections.append(f"{c.get('startElement')}.{c.get('startConnector')} -> "
                           f"{c.get('endElement')}.{c.get('endConnector')}")
    data["connections"] = connections

    settings: dict = {}
    for note in system.findall("ssd:Annotations/ssc:Annotation", NS):
        node = note.find("em:Settings", NS)
        if note.get("type") == MASTER_ANNOTATION and node is not None and node.text:
            settings = json.loads(node.text)
    experiment = root.find("ssd:DefaultExperiment", NS)
    step: Optional[float] = settings.get("step")
    if experiment is not None:
        data["start"] = float(experiment.get("startTime", 0.0))
        if experiment.get("stopTime") is not None:
            data["stop"] = float(experiment.get("stopTime"))
        fixed = experiment.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
        if fixed is not None:
            step = float(fixed.get("baseStepSize"))
    if step is not None:
        data["step"] = step
    for key in ("algorithm", "recording", "output", "plots"):
        if key in settings:
            data[key] = settings[key]
    sc = scenario_mod.parse(data, path, folder, options)
    _check_transformations(system, sc, path)
    return sc


def _check_transformations(system: ET.Element, sc: scenario_mod.Scenario, path: Path) -> None:
    """A LinearTransformation must be the conversion the master derives from the units."""
    by_end = {(c.dst_unit, c.dst_var): c for c in sc.connections}
    for node in system.findall("ssd:Connections/ssd:Connection", NS):
        t = node.find("ssc:LinearTransformation", NS)
        if t is None:
            continue
        c = by_end[(node.get("endElement"), node.get("endConnector"))]
        factor, offset = float(t.get("factor", 1.0)), float(t.get("offset", 0.0))
        if not (math.isclose(factor, c.scale, rel_tol=1e-12) and math.isclose(offset, c.offset, abs_tol=1e-12)):
            raise SspError(f"{path}: connection {c}: LinearTransformation factor={factor} offset={offset} "
                           f"differs from the unit conversion scale={c.scale} offset={c.offset}; "
                           "declare the units in the FMUs instead")
