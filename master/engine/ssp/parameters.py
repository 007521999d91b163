"""Parameter sets (``.ssv``, inline ``ssv:ParameterSet``), parameter mappings (``.ssm``,
inline ``ssm:ParameterMapping``) and the resolution of parameter bindings to FMU variables.

A binding on an element (component or system) at ``scope`` (its path of element names)
gives values by name; the ``prefix`` attribute is prepended to every name, then the
mapping translates names (and values, through its transformation) to names of the
element. A name is resolved to the variable ``var`` of the component whose flattened
name ``c`` makes ``scope.name == c.var`` (the longest such component), or to a connector
of a system, whose value goes to the FMU variables that connector feeds. The standard's
order of overriding: within one element the later binding wins; a binding on a higher
level of the hierarchy wins over one below it (applied last).
"""
from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Dict, List, Mapping, Optional, Tuple

from master.engine.ssp.common import SSV_MIME, Archive, NS, SspError, local, value_of
from master.engine.units_of_measure import conversion

SSM_MIME = "application/x-ssp-parameter-mapping"


@dataclass
class Value:
    name: str              # after prefix and mapping, relative to the binding's scope
    value: object
    unit: Optional[str]
    where: str             # file and element, for messages


@dataclass
class Binding:
    scope: Tuple[str, ...]  # path of the element that holds the binding
    values: List[Value]


def parameter_set(root, archive: Archive, member: str) -> List[Value]:
    """The values of an ssv:ParameterSet element (file or inline)."""
    if local(root.tag) != "ParameterSet" or not root.tag.startswith("{" + NS["ssv"]):
        raise archive.error(member, root, "is not an ssv:ParameterSet")
    values = []
    for p in root.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        node = next((c for c in p if local(c.tag) not in ("Annotations", "")), None)
        if not name or node is None:
            raise archive.error(member, p, "a parameter needs a name and a value element (ssv:Real ...)")
        values.append(Value(name, value_of(node, archive, member), node.get("unit"), archive.where(member, p)))
    return values


def _transformation(entry, archive: Archive, member: str):
    """A function value -> value for the transformation of a mapping entry (or None)."""
    for node in entry:
        kind = local(node.tag)
        if kind == "LinearTransformation":
            factor, offset = float(node.get("factor", 1.0)), float(node.get("offset", 0.0))
            return lambda v, f=factor, o=offset, n=node: _linear(v, f, o, archive.where(member, n))
        if kind in ("BooleanMappingTransformation", "IntegerMappingTransformation"):
            cast = (lambda t: t.strip() in ("true", "1")) if kind.startswith("Boolean") else int
            table = {cast(m.get("source")): cast(m.get("target")) for m in node.findall("ssc:MapEntry", NS)}
            return lambda v, t=table, n=node: _mapped(v, t, archive.where(member, n))
        if kind == "EnumerationMappingTransformation":
            raise archive.error(member, node, "enumeration mapping transformations are not supported")
    return None


def _linear(value, factor, offset, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SspError(f"{where}: a LinearTransformation applies to Real values, got {value!r}")
    return factor * float(value) + offset


def _mapped(value, table, where):
    if value not in table:
        raise SspError(f"{where}: value {value!r} is not in the mapping table ({sorted(table)})")
    return table[value]


def parameter_mapping(root, archive: Archive, member: str) -> Dict[str, tuple]:
    """source name -> (target name, transformation or None) of an ssm:ParameterMapping."""
    if local(root.tag) != "ParameterMapping" or not root.tag.startswith("{" + NS["ssm"]):
        raise archive.error(member, root, "is not an ssm:ParameterMapping")
    entries = {}
    for e in root.findall("ssm:MappingEntry", NS):
        if not e.get("source") or not e.get("target"):
            raise archive.error(member, e, "a mapping entry needs source and target")
        entries[e.get("source")] = (e.get("target"), _transformation(e, archive, member))
    return entries


def _inline_or_file(node, child_path: str, archive: Archive, member: str, kind: str):
    """(root element, member it stands in) of a binding's set or mapping: the file named
    by ``source``, or the inline child at ``child_path``."""
    source = node.get("source")
    if source:
        if "#" in source:
            raise archive.error(member, node, "references into another document (source with '#') "
                                              "are not supported")
        file = source.removeprefix("./")
        return archive.parse(file, kind), file
    inline = node.find(child_path, NS)
    if inline is None:
        raise archive.error(member, node, f"has neither a source nor an inline {child_path.split('/')[-1]}")
    return inline, member


def bindings_of(element, scope: Tuple[str, ...], archive: Archive, member: str) -> List[Binding]:
    """The ssd:ParameterBindings of one element, in document order, names prefixed and mapped."""
    result = []
    for b in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if b.get("type", SSV_MIME) != SSV_MIME:
            raise archive.error(member, b, f"parameter source type {b.get('type')!r} is not supported "
                                           f"(only {SSV_MIME})")
        root, where = _inline_or_file(b, "ssd:ParameterValues/ssv:ParameterSet", archive, member, "ssv")
        values = parameter_set(root, archive, where)
        prefix = b.get("prefix") or ""
        mapping: Dict[str, tuple] = {}
        node = b.find("ssd:ParameterMapping", NS)
        if node is not None:
            if node.get("type", SSM_MIME) != SSM_MIME:
                raise archive.error(member, node, f"parameter mapping type {node.get('type')!r} is not supported")
            m_root, m_where = _inline_or_file(node, "ssm:ParameterMapping", archive, member, "ssm")
            mapping = parameter_mapping(m_root, archive, m_where)
        for v in values:
            v.name = prefix + v.name
            entry = mapping.get(v.name) or mapping.get(v.name[len(prefix):])
            if entry is not None:
                v.name = entry[0]
                if entry[1] is not None:
                    v.value = entry[1](v.value)
                    v.unit = None  # the transformation gives the target's unit
        result.append(Binding(scope, values))
    return result


def ssd_units(root) -> Dict[str, object]:
    """name -> base unit (attributes kg, m, ..., factor, offset) of the SSD's ssd:Units."""
    units = {}
    for u in root.findall("ssd:Units/ssc:Unit", NS):
        base = u.find("ssc:BaseUnit", NS)
        attrs = {k: float(v) if k in ("factor", "offset") else int(v) for k, v in (base.attrib if base is not None
                                                                                    else {}).items()}
        units[u.get("name")] = SimpleNamespace(**attrs)
    return units


@dataclass
class Targets:
    """What binding names resolve to: components (flattened name -> FmuInfo) and system
    connectors (dotted path -> [(component, variable, factor, offset)] they feed)."""

    infos: Mapping[str, object]
    connectors: Mapping[str, List[tuple]]
    units: Mapping[str, object]


def resolve(bindings: List[Binding], targets: Targets) -> Dict[Tuple[str, str], object]:
    """(component, variable) -> value after every binding, in the standard's order."""
    result: Dict[Tuple[str, str], object] = {}
    for b in sorted(bindings, key=lambda b: -len(b.scope)):  # stable: document order kept per level
        for v in b.values:
            full = ".".join((*b.scope, v.name))
            for comp, var, factor, offset in _ends(full, v, targets):
                info = targets.infos[comp]
                value = _converted(v, info.variables[var], info, targets.units)
                if (factor, offset) != (1.0, 0.0):
                    value = _linear(value, factor, offset, v.where)
                result[(comp, var)] = value
    return result


def _ends(full: str, v: Value, targets: Targets) -> List[tuple]:
    owners = [c for c in targets.infos if full.startswith(c + ".") and full[len(c) + 1:] in targets.infos[c].variables]
    if owners:
        comp = max(owners, key=len)
        return [(comp, full[len(comp) + 1:], 1.0, 0.0)]
    if full in targets.connectors:
        return targets.connectors[full]
    near = [c for c in targets.infos if full.startswith(c + ".")]
    detail = (f"component '{max(near, key=len)}' has no variable '{full[len(max(near, key=len)) + 1:]}'" if near
              else "no component or system connector has that name")
    raise SspError(f"{v.where}: parameter binding target '{full}' not found: {detail}")


def _converted(v: Value, var, info, units) -> object:
    """The value in the FMU variable's unit (a Real given in another unit is converted)."""
    if v.unit is None or var.type != "Real" or not var.unit or v.unit == var.unit:
        return v.value
    conv, reason = conversion(v.unit, var.unit, units, info.unit_definitions)
    if reason:
        raise SspError(f"{v.where}: {reason}")
    return conv[0] * v.value + conv[1]
