"""C twins of Python adapters: FMI 2.0 and FMI 3.0 co-simulation FMUs that run with no Python.

Each twin ``<role>_c`` (FMI 2.0) of a :class:`~fmukit.catalogue.Catalogue` has the
variables of the Python unit ``<role>`` (names, value references, causality,
variability, units, descriptions, start values) and the same physics, written in C99 in
``<c_dir>/<role>.c`` on the hooks of ``fmukit/c/cfmu.h``. The same C file is also built
as the FMI 3.0 FMU ``<role>_c3``: its model description is the FMI 2.0 twin's converted
by :func:`fmukit.model_description.to_fmi3`, its binary the model compiled with
``fmukit/c/fmi3_slave.c``, its ``sources/`` described by ``buildDescription.xml``. An FMI
2.0 twin with a :class:`~fmukit.catalogue.ModelExchange` is a model-exchange FMU too, from
the same binary (the ``cfmu_me_*`` hooks of its C file; :mod:`fmukit.me_description`
adds the interface, its states and their derivatives to the description). One
source of truth:

* the model description is generated from the Python adapter (its ``PORTS``, through
  pythonfmu's own ``to_xml`` and :func:`fmukit.model_description.fix_model_description`,
  exactly as the Python FMU's), then given the twin's identity and ``SourceFiles``; its
  DefaultExperiment and the outputs' ``dependencies`` (the adapter's ``FEEDTHROUGH``)
  are the Python FMU's;
* ``<role>_params.h`` holds every constant the C code needs beyond the FMI variables
  (model constants, geometry, quadrature nodes): the twin's ``constants()``, computed
  from the project's Python modules;
* ``cfmu_vars.h`` comes from :func:`fmukit.c_slave.generate_vars_header`, with the twin's
  private state (``TwinState`` of ``<c_dir>/<role>_state.h``: what the Python unit keeps
  outside its FMI variables) appended to ``ModelValues``, so FMU state
  get/set/serialise stays a copy of one struct.

Generated files are written at build time into the FMU's ``sources/`` (with the C files,
so the FMU can be rebuilt from them) and never committed. The FMU carries
``binaries/linux64/<id>.so`` (gcc) and, when ``x86_64-w64-mingw32-gcc`` is on PATH,
``binaries/win64/<id>.dll`` (FMI 3.0: ``x86_64-linux``, ``x86_64-windows``); without
that compiler the Windows binary is skipped with a logged note.
"""
from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Dict, List, Sequence
from xml.etree import ElementTree as ET

import pythonfmu

from fmukit import c_slave
from fmukit import me_description
from fmukit import model_description as md
from fmukit import slave
from fmukit import catalogue as catalogue_module
from fmukit.catalogue import Catalogue, Twin

log = logging.getLogger(__name__)

MINGW_GCC = "x86_64-w64-mingw32-gcc"
#: the kind of FMU a twin is, in its description
TWIN_KIND = "C twin of the Python unit, no Python"


def _define(name: str, value) -> str:
    if isinstance(value, bool):
        return f"#define {name} {int(value)}"
    if isinstance(value, int):
        return f"#define {name} {value}"
    if isinstance(value, float):
        return f"#define {name} ({c_slave._c_real(repr(value))})"
    if isinstance(value, str):
        return f"#define {name} {c_slave._c_string(value)}"
    values = [float(v) for v in value]
    return f"static const double {name}[{len(values)}] = {{{', '.join(c_slave._c_real(repr(v)) for v in values)}}};"


def input_hook(catalogue: Catalogue, twin: Twin) -> bool:
    """The model defines ``cfmu_inputs_set``, called after every set in step mode:
    exactly the twins with direct feedthrough."""
    return bool(catalogue.feedthrough(twin.role))


def c_file(catalogue: Catalogue, twin: Twin) -> Path:
    return Path(catalogue.c_dir) / f"{twin.role}.c"


def own_sources(catalogue: Catalogue, twin: Twin) -> List[Path]:
    """Hand-written C of this twin: the model file, its headers and the shared headers it names."""
    return sorted(p for p in Path(catalogue.c_dir).iterdir()
                  if p.suffix in (".c", ".h") and (p.stem == twin.role or p.stem.startswith(twin.role + "_")
                                                   or p.name in twin.headers))


# -- model description ------------------------------------------------------------------------
def python_model_description(catalogue: Catalogue, role: str) -> ET.Element:
    """The model description of the Python FMU of ``role`` as :mod:`fmukit.pack` writes it."""
    cls = catalogue.adapter_class(role)
    with tempfile.TemporaryDirectory(prefix="twin_md_") as tmp:
        instance = cls(instance_name="dummyInstance", resources=tmp)
        xml = ET.tostring(instance.to_xml({"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}))
    return ET.fromstring(md.fix_model_description(xml, {p.name: p for p in cls.PORTS}, cls.FEEDTHROUGH))


def source_file_names(catalogue: Catalogue, twin: Twin, fmi_version: int = 2) -> List[str]:
    """C files compiled into the binary (FMI 2.0: the SourceFiles of the model
    description, FMI 3.0: of sources/buildDescription.xml)."""
    return [p.name for p in c_slave.slave_sources(fmi_version) if p.suffix == ".c"] + [c_file(catalogue, twin).name]


def _token(catalogue: Catalogue, unit: str, variables: ET.Element) -> str:
    """GUID (FMI 2.0) or instantiationToken (FMI 3.0): a uuid5 of the unit and its variables."""
    digest = hashlib.sha256(ET.tostring(variables)).hexdigest()
    return "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, f"{catalogue.guid_namespace}/{unit}/{digest}")


def _twin_root(catalogue: Catalogue, twin: Twin, unit: str) -> ET.Element:
    """The FMI 2.0 model description of the twin ``unit``, without SourceFiles."""
    root = python_model_description(catalogue, twin.role)
    root.set("modelName", unit)
    root.set("guid", _token(catalogue, unit, root.find("ModelVariables")))
    md.Identity(catalogue.generation_tool, TWIN_KIND).apply(root)
    root.set("numberOfEventIndicators", "0")
    cs = root.find("CoSimulation")
    cs.attrib.clear()
    cs.attrib.update({"modelIdentifier": unit, "canHandleVariableCommunicationStepSize": "true",
                      "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
                      "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
                      "canNotUseMemoryManagementFunctions": "true"})
    return root


#: CoSimulation of an FMI 3.0 twin: what fmi3_slave.c offers (no event mode, no early
#: return, no intermediate update, no derivatives)
FMI3_COSIMULATION = {"canHandleVariableCommunicationStepSize": "true", "canBeInstantiatedOnlyOncePerProcess": "false",
                     "canGetAndSetFMUState": "true", "canSerializeFMUState": "true", "hasEventMode": "false",
                     "providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep": "false",
                     "canReturnEarlyAfterIntermediateUpdate": "false", "maxOutputDerivativeOrder": "0"}


def model_description(catalogue: Catalogue, unit: str) -> str:
    """modelDescription.xml of the C twin ``unit`` (FMI 2.0 ``<role>_c`` or FMI 3.0 ``<role>_c3``;
    an FMI 2.0 twin with :attr:`Twin.model_exchange` offers model exchange too)."""
    twin, version = catalogue.twin_unit(unit)
    root = _twin_root(catalogue, twin, unit)
    if version == 3:
        root = md.to_fmi3(root, token=root.get("guid"), cosimulation={"modelIdentifier": unit, **FMI3_COSIMULATION})
    else:
        if twin.model_exchange is not None:
            me_description.add_model_exchange(root, twin.model_exchange, unit)
            root.set("guid", _token(catalogue, unit, root.find("ModelVariables")))
        for element in ("ModelExchange", "CoSimulation"):
            if root.find(element) is not None:
                files = ET.SubElement(root.find(element), "SourceFiles")
                for name in source_file_names(catalogue, twin):
                    ET.SubElement(files, "File", name=name)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def build_description(catalogue: Catalogue, unit: str) -> str:
    """sources/buildDescription.xml of an FMI 3.0 twin: its C99 files, the sources/ folder
    holding every header but the standard's."""
    twin, version = catalogue.twin_unit(unit)
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    files = ET.SubElement(ET.SubElement(root, "BuildConfiguration", modelIdentifier=unit), "SourceFileSet",
                          language="C99")
    for name in source_file_names(catalogue, twin, version):
        ET.SubElement(files, "SourceFile", name=name)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


# -- generated headers ----------------------------------------------------------------------
def params_header(twin: Twin) -> str:
    """Source of ``<role>_params.h``: the twin's constants from the Python modules."""
    guard = f"{twin.role.upper()}_PARAMS_H"
    lines = ["/* generated by fmukit/twins.py from the Python parameter modules: do not edit */",
             f"#ifndef {guard}", f"#define {guard}"]
    lines += [_define(name, value) for name, value in twin.constants().items()]
    lines += ["#endif", ""]
    return "\n".join(lines)


def vars_header(catalogue: Catalogue, twin: Twin, description: str) -> str:
    """cfmu_vars.h with the twin's private state in ModelValues (and the input hook flag)."""
    text = c_slave.generate_vars_header(description)
    state = f"{twin.role}_state.h"
    if (Path(catalogue.c_dir) / state).is_file():
        text = text.replace("typedef struct {", f'#include "{state}"\ntypedef struct {{', 1)
        text = text.replace("} ModelValues;", "    TwinState x;  /* model state kept outside the FMI variables */\n"
                            "} ModelValues;", 1)
    if input_hook(catalogue, twin):
        text = c_slave.with_input_hook(text)
    return text


def generated_sources(catalogue: Catalogue, unit: str) -> Dict[str, str]:
    """File name -> text of every file of the twin's sources/ folder (and modelDescription.xml)."""
    twin, version = catalogue.twin_unit(unit)
    description = model_description(catalogue, unit)
    files = {"cfmu_vars.h": vars_header(catalogue, twin, description)}
    if version == 3:
        files["buildDescription.xml"] = build_description(catalogue, unit)
    if twin.constants():
        files[f"{twin.role}_params.h"] = params_header(twin)
    for path in [*c_slave.slave_sources(version), *own_sources(catalogue, twin)]:
        files[path.name] = path.read_text()
    return {"modelDescription.xml": description, **files}


# -- build --------------------------------------------------------------------------------------
def twin_sources(catalogue: Catalogue, unit: str) -> Dict[str, Path]:
    """Every file the twin is built from, by a name for its hash: its C, the slave, the
    kit's modules that write it, the project's Python modules (its variables and
    constants come from them)."""
    kit = Path(__file__).resolve().parent
    package = catalogue.source_dir
    twin, version = catalogue.twin_unit(unit)
    files = {f"c/{p.name}": p for p in own_sources(catalogue, twin)}
    files.update({f"fmukit/{p.relative_to(kit).as_posix()}": p
                  for p in [*c_slave.slave_sources(version), Path(c_slave.__file__), Path(__file__), Path(md.__file__),
                            Path(me_description.__file__),
                            Path(slave.__file__), Path(catalogue_module.__file__)]})
    files.update({f"{catalogue.package}/{p.relative_to(package).as_posix()}": p
                  for p in sorted(package.rglob("*.py")) if "__pycache__" not in p.parts})
    return files


def twin_hash(catalogue: Catalogue, unit: str) -> str:
    """sha256 over :func:`twin_sources`, pythonfmu's version (it writes the variable list)
    and the generationTool."""
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    digest.update(md.Identity(catalogue.generation_tool, TWIN_KIND).digest())
    for name, path in twin_sources(catalogue, unit).items():
        digest.update(name.encode())
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def _compile(compiler: str, sources: Sequence[Path], include: Path, output: Path, windows: bool) -> None:
    cmd = [compiler, "-shared", "-O2", "-std=c99", "-Wall", "-Wextra", "-Wno-type-limits",
           f"-I{include}", f"-I{c_slave.FMI3_HEADERS}", *map(str, sources), "-o", str(output)]
    cmd += ["-static-libgcc"] if windows else ["-fPIC", "-fvisibility=hidden"]
    cmd += ["-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or not output.is_file():
        raise c_slave.CFmuBuildError(f"{compiler} failed building {output.name} (exit {proc.returncode}):\n{proc.stderr}")


#: binaries/ folders of Linux and Windows on x86_64, by FMI major version
PLATFORMS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}


def _binaries(catalogue: Catalogue, unit: str, src: Path, tmp: Path, gcc: str, dest: Path) -> Dict[str, Path]:
    """Archive name -> compiled binary: Linux always, Windows when mingw-w64 is on PATH."""
    twin, version = catalogue.twin_unit(unit)
    linux, windows = PLATFORMS[version]
    compiled = [src / name for name in source_file_names(catalogue, twin, version)]
    binaries = {f"binaries/{linux}/{unit}.so": tmp / f"{unit}.so"}
    _compile(gcc, compiled, src, binaries[f"binaries/{linux}/{unit}.so"], windows=False)
    mingw = shutil.which(MINGW_GCC)
    if mingw:
        dll = tmp / f"{unit}.dll"
        _compile(mingw, compiled, src, dll, windows=True)
        binaries[f"binaries/{windows}/{unit}.dll"] = dll
    else:
        log.warning("%s: %s not on PATH, no binaries/%s in %s", unit, MINGW_GCC, windows, dest.name)
    return binaries


def build_twin(catalogue: Catalogue, unit: str, dest: Path) -> Path:
    """Build the C twin ``unit`` (FMI 2.0 or 3.0) into the FMU file dest (atomically) and return dest."""
    gcc = shutil.which(os.environ.get("CC", "gcc"))
    if gcc is None:
        raise c_slave.CFmuBuildError("gcc not found on PATH (set CC to a C compiler)")
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    files = generated_sources(catalogue, unit)
    with tempfile.TemporaryDirectory(prefix=f"twin_{unit}_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, text in files.items():
            if name != "modelDescription.xml":
                (src / name).write_text(text)
        binaries = _binaries(catalogue, unit, src, Path(tmp), gcc, dest)
        tmp_dest = dest.with_name(dest.name + ".tmp")
        with zipfile.ZipFile(tmp_dest, "w", zipfile.ZIP_DEFLATED) as fmu:
            fmu.writestr("modelDescription.xml", files["modelDescription.xml"])
            for member, path in binaries.items():
                fmu.write(path, member)
            for name in sorted(files):
                if name != "modelDescription.xml":
                    fmu.writestr(f"sources/{name}", files[name])
            fmu.writestr(f"resources/{c_slave.HASH_RESOURCE}", twin_hash(catalogue, unit) + "\n")
        tmp_dest.replace(dest)
    return dest
