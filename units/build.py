"""Build ``fmus/<unit>.fmu`` from the adapters in ``units/``.

    python -m units.build [--force] [UNIT ...]      (also: ``master build``)

pythonfmu packs the adapter script and the ``units`` package into the FMU. We then
rewrite its modelDescription.xml, because pythonfmu 0.7.0 writes no units and an
empty ModelStructure/InitialUnknowns (which ``fmpy validate`` rejects):

* ``UnitDefinitions`` with SI base units and a ``unit`` attribute on every Real;
* ``ModelStructure`` with every output in ``Outputs`` and in ``InitialUnknowns``;
* the sha256 of the ``units`` sources in ``resources/units_source.sha256``, so a stale
  FMU (built from other sources) is detected by :func:`stale_units` and rebuilt.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib
import io
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Dict, Iterable, List
from xml.etree import ElementTree as ET

import pythonfmu
from pythonfmu.builder import FmuBuilder

from units import cfmu, native
from units.fmu_base import UNIT_BASE, UnitSlave

UNITS_DIR = Path(__file__).resolve().parent
PROJECT_DIR = UNITS_DIR.parent
FMU_DIR = PROJECT_DIR / "fmus"
HASH_MEMBER = "resources/units_source.sha256"

#: unit name -> adapter module in units/ (one FMU each)
ADAPTERS: Dict[str, str] = {
    "coupling": "coupling_fmu",
    "path": "path_fmu",
    "extruder": "extruder_fmu",
    "flow_controller": "flow_controller_fmu",
    "arm": "arm_fmu",
}


def source_hash() -> str:
    """sha256 over the units package sources and the pythonfmu version."""
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    for path in sorted([*UNITS_DIR.rglob("*.py"), native.SHIM_SOURCE]):
        digest.update(path.relative_to(UNITS_DIR).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def fmu_path(unit: str, dest: Path = FMU_DIR) -> Path:
    return Path(dest) / f"{unit}.fmu"


def built_hash(fmu: Path) -> str | None:
    """The source hash stored in a built FMU, or None if absent or unreadable."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            return archive.read(HASH_MEMBER).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def stale_units(dest: Path = FMU_DIR) -> List[str]:
    """Units whose FMU is missing or was built from other sources."""
    current = source_hash()
    return ([u for u in ADAPTERS if built_hash(fmu_path(u, dest)) != current]
            + [u for u in cfmu.C_UNITS if built_hash(fmu_path(u, dest)) != cfmu.c_unit_hash(u)])


def adapter_class(unit: str) -> type:
    module = importlib.import_module(f"units.{ADAPTERS[unit]}")
    classes = [c for c in vars(module).values()
               if isinstance(c, type) and issubclass(c, UnitSlave) and c is not UnitSlave
               and c.__module__ == module.__name__]
    if len(classes) != 1:
        raise RuntimeError(f"units/{ADAPTERS[unit]}.py must define exactly one UnitSlave, found {classes}")
    return classes[0]


def _fix_model_description(xml: bytes, ports_by_name: dict) -> bytes:
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables")
    used_units = []
    outputs = []
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        port = ports_by_name[sv.get("name")]
        real = sv.find("Real")
        if real is not None:
            real.set("unit", port.unit)
            if port.unit not in used_units:
                used_units.append(port.unit)
        if sv.get("causality") == "output":
            outputs.append(index)

    # FMI 2.0 order: UnitDefinitions comes before LogCategories/DefaultExperiment/ModelVariables
    unit_defs = ET.Element("UnitDefinitions")
    for unit in used_units:
        node = ET.SubElement(unit_defs, "Unit", name=unit)
        ET.SubElement(node, "BaseUnit", {k: str(v) for k, v in UNIT_BASE[unit].items()})
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, unit_defs)

    old = root.find("ModelStructure")
    root.remove(old)
    structure = ET.SubElement(root, "ModelStructure")
    if outputs:
        out_node = ET.SubElement(structure, "Outputs")
        init_node = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(out_node, "Unknown", index=str(index))
            ET.SubElement(init_node, "Unknown", index=str(index))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def package_fmu(script: Path, ports, target: Path, project_files=(UNITS_DIR,),
                extra_members: Dict[str, str] | None = None, **options) -> Path:
    """pythonfmu-build ``script`` into ``target`` with our modelDescription fix-up.

    ports: the adapter's PORTS (units and causalities for the fix-up); extra_members:
    archive name -> text added to the FMU; options: pythonfmu model options (for example
    canGetAndSetFMUstate=True). Written atomically (a reader never sees half an FMU).
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    by_name = {p.name: p for p in ports}
    with tempfile.TemporaryDirectory(prefix=f"build_{target.stem}_") as tmp:
        raw = FmuBuilder.build_FMU(script, dest=Path(tmp) / target.name,
                                   project_files=list(project_files), **options)
        out = io.BytesIO()
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = _fix_model_description(data, by_name)
                dst.writestr(item.filename, data)
            for name, text in (extra_members or {}).items():
                dst.writestr(name, text)
        tmp_target = target.with_suffix(".fmu.tmp")
        tmp_target.write_bytes(out.getvalue())
        native.make_host_independent(tmp_target)  # loads in non-Python hosts too
        tmp_target.replace(target)
    return target


def build_unit(unit: str, dest: Path = FMU_DIR) -> Path:
    """Build one unit's FMU into dest and return its path."""
    return package_fmu(UNITS_DIR / f"{ADAPTERS[unit]}.py", adapter_class(unit).PORTS, fmu_path(unit, dest),
                       extra_members={HASH_MEMBER: source_hash() + "\n"},
                       canGetAndSetFMUstate=True, canSerializeFMUstate=True)


def build(units: Iterable[str] | None = None, dest: Path = FMU_DIR, force: bool = False,
          log=print) -> List[Path]:
    """Build the given units (default all); unless force, only the stale ones."""
    known = [*ADAPTERS, *cfmu.C_UNITS]  # Python adapters, then units written in C
    names = list(units) if units else known
    unknown = [u for u in names if u not in known]
    if unknown:
        raise SystemExit(f"unknown unit(s) {unknown}; known: {sorted(known)}")
    stale = set(stale_units(dest))
    built = []
    for unit in names:
        if force or unit in stale:
            built.append(build_unit(unit, dest) if unit in ADAPTERS
                         else cfmu.build_c_unit(unit, fmu_path(unit, dest)))
            log(f"built {built[-1]}")
        else:
            log(f"up to date {fmu_path(unit, dest)}")
    return built


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m units.build", description=__doc__.splitlines()[0])
    parser.add_argument("units", nargs="*", help=f"units to build (default all: {', '.join(ADAPTERS)})")
    parser.add_argument("--force", action="store_true", help="rebuild even if up to date")
    parser.add_argument("--dest", type=Path, default=FMU_DIR, help="output folder (default fmus/)")
    args = parser.parse_args(argv)
    build(args.units, args.dest, args.force)
    return 0


if __name__ == "__main__":
    sys.exit(main())
