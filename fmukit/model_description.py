"""What the kit writes into a pythonfmu adapter's modelDescription.xml beyond what
pythonfmu 0.7.0 does.

pythonfmu writes no units and an empty ModelStructure/InitialUnknowns (which ``fmpy
validate`` rejects), so :func:`fix_model_description` adds:

* ``UnitDefinitions`` with SI base units and a ``unit`` attribute on every Real;
* ``ModelStructure`` with every output in ``Outputs`` and in ``InitialUnknowns``; each
  output in ``Outputs`` carries ``dependencies``: the indices of the inputs it depends on
  directly (the adapter's ``FEEDTHROUGH``; "" when it has no direct feedthrough).
  ``InitialUnknowns`` carry none: in initialization mode an output depends on every
  parameter and input (FMI 2.0: no attribute means all).

Shared by the Python FMUs' packer (:mod:`fmukit.pack`) and the C twins' builder
(:mod:`fmukit.twins`), so both declare the same variables.
"""
from __future__ import annotations

from typing import Dict, Mapping, Tuple
from xml.etree import ElementTree as ET


def _dependencies(feedthrough: Mapping[str, Tuple[str, ...]], index: Dict[str, int],
                  causality: Dict[str, str]) -> Dict[int, str]:
    """Output index -> its ``dependencies`` attribute (input indices, ascending)."""
    for output, inputs in feedthrough.items():
        if causality.get(output) != "output":
            raise ValueError(f"FEEDTHROUGH names {output!r}, which is not an output "
                             f"(outputs: {sorted(n for n, c in causality.items() if c == 'output')})")
        wrong = [name for name in inputs if causality.get(name) != "input"]
        if wrong:
            raise ValueError(f"FEEDTHROUGH of {output!r} names {wrong}, not inputs "
                             f"(inputs: {sorted(n for n, c in causality.items() if c == 'input')})")
    return {index[name]: " ".join(str(k) for k in sorted(index[i] for i in feedthrough.get(name, ())))
            for name, c in causality.items() if c == "output"}


def fix_model_description(xml: bytes, ports_by_name: dict,
                          feedthrough: Mapping[str, Tuple[str, ...]] = {}) -> bytes:
    """The modelDescription.xml pythonfmu wrote, with units and ModelStructure (module doc);
    feedthrough: the adapter's FEEDTHROUGH (output -> inputs it depends on directly)."""
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables")
    used_units: Dict[str, Dict[str, int]] = {}  # unit -> base exponents, in order of use
    outputs = []
    index_of: Dict[str, int] = {}
    causality: Dict[str, str] = {}
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        index_of[sv.get("name")] = index
        causality[sv.get("name")] = sv.get("causality", "local")
        port = ports_by_name[sv.get("name")]
        real = sv.find("Real")
        if real is not None:
            real.set("unit", port.unit)
            base = used_units.setdefault(port.unit, port.base_exponents)
            if base != port.base_exponents:
                raise ValueError(f"port {port.name!r}: unit {port.unit!r} has base exponents "
                                 f"{port.base_exponents}, another port declares {base}")
        if sv.get("causality") == "output":
            outputs.append(index)

    # FMI 2.0 order: UnitDefinitions comes before LogCategories/DefaultExperiment/ModelVariables
    unit_defs = ET.Element("UnitDefinitions")
    for unit, base in used_units.items():
        node = ET.SubElement(unit_defs, "Unit", name=unit)
        ET.SubElement(node, "BaseUnit", {k: str(v) for k, v in base.items()})
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, unit_defs)

    dependencies = _dependencies(feedthrough, index_of, causality)
    old = root.find("ModelStructure")
    root.remove(old)
    structure = ET.SubElement(root, "ModelStructure")
    if outputs:
        out_node = ET.SubElement(structure, "Outputs")
        init_node = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(out_node, "Unknown", index=str(index), dependencies=dependencies[index])
            ET.SubElement(init_node, "Unknown", index=str(index))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
