"""Build FMI 2.0 and 3.0 co-simulation FMUs from models written in C.

A C model is a modelDescription.xml (written by hand, the single source of truth for
names, value references, units and start values) plus one C file with two hooks,
``cfmu_initialize`` and ``cfmu_advance`` (see ``fmukit/c/cfmu.h``), the C names of the
Python adapter's ``initialize`` and ``advance``. Everything else of the API is the
shared ``fmukit/c/fmi2_slave.c`` (FMI 2.0) or ``fmukit/c/fmi3_slave.c`` with
``fmi3_unsupported.c`` (FMI 3.0): one model source builds with either.

:func:`build_c_fmu` generates ``cfmu_vars.h`` (one slot per variable, start values,
which variables may be set in which mode, the GUID or instantiation token) from the
model description, compiles the slave and the model with gcc against the FMI headers
shipped by fmpy, and zips ``modelDescription.xml``, ``binaries/linux64/<id>.so`` (FMI
3.0: ``binaries/x86_64-linux/<id>.so``) and the resources. An FMI 2.0 description that
also has ``<ModelExchange>`` makes the same binary a model-exchange FMU (cfmu_vars.h then
defines ``CFMU_MODEL_EXCHANGE`` and the states' slots; the model adds the ``cfmu_me_*``
hooks); a variable ``der(x)`` is ``R(der_x)`` in C.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from dataclasses import dataclass
from typing import Dict, List, Mapping, Sequence, Tuple
from xml.etree import ElementTree as ET

import fmpy

#: the kit's C sources (slave, Python-host shim) and headers
C_DIR = Path(__file__).resolve().parent / "c"
#: FMI 2.0 and 3.0 headers (fmi2Functions.h, fmi3Functions.h, ...) as shipped by fmpy
FMI2_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
FMI3_HEADERS = FMI2_HEADERS
#: fixed capacity of a String variable [bytes, incl. the terminating 0]: keeps the
#: whole instance one plain struct, so FMU state is a memcpy
STRING_MAX = 256
_TYPES = ("Real", "Integer", "Boolean", "String")
_TABLE = {"Real": "REAL", "Integer": "INTEGER", "Boolean": "BOOLEAN", "String": "STRING"}
_CTYPE = {"Real": "fmi2Real", "Integer": "fmi2Integer", "Boolean": "fmi2Boolean"}
#: the same tables in an FMI 3.0 build (its Float64, Int32, Boolean variables)
_CTYPE3 = {"Real": "fmi3Float64", "Integer": "fmi3Int32", "Boolean": "fmi3Boolean"}
#: FMI 3.0 variable element -> the FMI 2.0 kind of the slave's tables
FMI3_KIND = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}
_FIELD = {"Real": "r", "Integer": "i", "Boolean": "b", "String": "s"}


class CFmuBuildError(RuntimeError):
    """gcc failed or the model description is unusable; the message says why."""


def slave_sources(fmi_version: int = 2) -> List[Path]:
    """The generic sources every C FMU of an FMI version is built from (part of a C
    unit's source hash)."""
    if fmi_version == 3:
        return [C_DIR / "cfmu.h", C_DIR / "cfmu_slave.h", C_DIR / "fmi3_slave.c", C_DIR / "fmi3_unsupported.c"]
    return [C_DIR / "cfmu.h", C_DIR / "cfmu_slave.h", C_DIR / "fmi2_model_exchange.h", C_DIR / "fmi2_slave.c"]


def _c_identifier(name: str) -> str:
    derivative = re.fullmatch(r"der\((.+)\)", name)  # der(x) -> der_x (R(der_x) in the model)
    if derivative:
        return "der_" + _c_identifier(derivative.group(1)).lstrip("_")
    ident = re.sub(r"\W", "_", name)
    return "_" + ident if ident[:1].isdigit() else ident


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _c_real(text: str | None) -> str:
    value = float(text) if text is not None else 0.0
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(value)  # shortest round-trip form: gcc parses it back to the same double


def _default_initial(causality: str, variability: str) -> str | None:
    """FMI 2.0 table of default 'initial' (section 2.2.7; FMI 3.0 has the same for these)."""
    if variability == "constant":
        return "exact"
    return {"parameter": "exact", "calculatedParameter": "calculated", "output": "calculated",
            "local": "calculated"}.get(causality)


def _set_flags(causality: str, variability: str, initial: str | None) -> int:
    """bit 0: may be set before/in initialisation; bit 1: may be set in step mode."""
    flags = 0
    if variability != "constant" and (causality == "input" or initial in ("exact", "approx")):
        flags |= 1
    if causality == "input" or (causality == "parameter" and variability == "tunable"):
        flags |= 2
    return flags


@dataclass(frozen=True)
class _Variable:
    """One scalar variable of a model description, in FMI 2.0 terms (kind: Real, Integer,
    Boolean, String)."""

    name: str
    kind: str
    value_reference: int
    causality: str
    variability: str
    initial: str | None
    start: str | None


def _fmi2_variables(root: ET.Element) -> List[_Variable]:
    rows = []
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        name = sv.get("name")
        kind = next((child for child in sv if child.tag in _TYPES + ("Enumeration",)), None)
        if kind is None or kind.tag == "Enumeration":
            raise CFmuBuildError(f"modelDescription.xml: variable {name!r} has an unsupported type")
        causality = sv.get("causality", "local")
        variability = sv.get("variability", "continuous" if kind.tag == "Real" else "discrete")
        rows.append(_Variable(name, kind.tag, int(sv.get("valueReference")), causality, variability,
                              sv.get("initial") or _default_initial(causality, variability), kind.get("start")))
    return rows


def _fmi3_variables(root: ET.Element) -> Tuple[List[_Variable], int | None]:
    """The variables of an FMI 3.0 model description and the value reference of its
    independent variable (time, kept by the slave, not in the model's tables)."""
    rows, time_vr = [], None
    for var in root.find("ModelVariables"):
        name = var.get("name")
        kind = FMI3_KIND.get(var.tag)
        if kind is None or var.find("Dimension") is not None:
            raise CFmuBuildError(f"modelDescription.xml: variable {name!r} has an unsupported type "
                                 f"({var.tag}{' array' if kind else ''}; supported: scalar {', '.join(FMI3_KIND)})")
        causality = var.get("causality", "local")
        if causality == "independent":
            time_vr = int(var.get("valueReference"))
            continue
        variability = var.get("variability", "continuous" if kind == "Real" else "discrete")
        start = var.find("Start").get("value") if kind == "String" and var.find("Start") is not None \
            else var.get("start")
        rows.append(_Variable(name, kind, int(var.get("valueReference")), causality, variability,
                              var.get("initial") or _default_initial(causality, variability), start))
    return rows, time_vr


def generate_vars_header(model_description: str) -> str:
    """Source of cfmu_vars.h for a model description (XML text, FMI 2.0 or 3.0)."""
    root = ET.fromstring(model_description)
    fmi3 = root.get("fmiVersion", "").startswith("3")
    token = root.get("instantiationToken" if fmi3 else "guid")
    if not token:
        raise CFmuBuildError(f"modelDescription.xml: fmiModelDescription has no {'instantiationToken' if fmi3 else 'guid'}")
    variables, time_vr = _fmi3_variables(root) if fmi3 else (_fmi2_variables(root), None)
    tables: Dict[str, list] = {t: [] for t in _TYPES}
    defines = []
    seen = set()
    for var in variables:
        ident = _c_identifier(var.name)
        if ident in seen:
            raise CFmuBuildError(f"modelDescription.xml: variable {var.name!r} clashes with another as C name {ident}")
        seen.add(ident)
        slot = len(tables[var.kind])
        tables[var.kind].append((var.value_reference, var.start, _set_flags(var.causality, var.variability, var.initial),
                                 var.name))
        defines.append(f"#define V_{ident} {slot}  /* {var.kind} vr={var.value_reference} {var.causality} */")
    for kind, rows in tables.items():
        vrs = [r[0] for r in rows]
        if len(set(vrs)) != len(vrs):
            raise CFmuBuildError(f"modelDescription.xml: duplicate {kind} value references {sorted(vrs)}")
    if fmi3:
        every = [r[0] for rows in tables.values() for r in rows] + ([time_vr] if time_vr is not None else [])
        if len(set(every)) != len(every):
            raise CFmuBuildError(f"modelDescription.xml: duplicate value references {sorted(every)} "
                                 "(FMI 3.0: unique over all types)")

    ctype = _CTYPE3 if fmi3 else _CTYPE
    lines = ["/* generated by fmukit/c_slave.py from modelDescription.xml: do not edit */",
             "#ifndef CFMU_VARS_H", "#define CFMU_VARS_H", "#include <math.h>"]
    me_lines = [] if fmi3 else _model_exchange_lines(root, variables, tables)
    if fmi3:
        lines += ['#include "fmi3PlatformTypes.h"', "#define CFMU_FMI3 1  /* this build is the FMI 3.0 slave's */",
                  f"#define CFMU_TIME_VR {time_vr if time_vr is not None else -1}  /* the independent variable */"]
    else:
        lines.append('#include "fmi2TypesPlatform.h"')
    lines += [f"#define CFMU_GUID {_c_string(token)}  /* FMI 2.0 guid, FMI 3.0 instantiationToken */",
              f"#define CFMU_STRING_MAX {STRING_MAX}"]
    for kind in _TYPES:
        lines.append(f"#define CFMU_N_{_TABLE[kind]} {len(tables[kind])}")
    lines.append("typedef struct {")
    for kind in _TYPES:
        size = f"CFMU_N_{_TABLE[kind]} > 0 ? CFMU_N_{_TABLE[kind]} : 1"
        if kind == "String":
            lines.append(f"    char s[{size}][CFMU_STRING_MAX];")
        else:
            lines.append(f"    {ctype[kind]} {_FIELD[kind]}[{size}];")
    lines += ["} ModelValues;", *defines, *me_lines[:3], "#ifdef CFMU_TABLES"]
    for kind in _TYPES:
        lines += _table_lines(kind, tables[kind] or [(0, None, 0, "")], fmi3)
        lines += _slot_lines(kind, tables[kind])
    lines += [*me_lines[3:], "#endif", "#endif", ""]
    return "\n".join(lines)


def _model_exchange_lines(root: ET.Element, variables: List[_Variable], tables: Dict[str, list]) -> List[str]:
    """The model-exchange part of an FMI 2.0 cfmu_vars.h (none without <ModelExchange>):
    CFMU_MODEL_EXCHANGE, the numbers of states and event indicators (three lines), then
    the Real slots of the states and of their derivatives in ModelStructure/Derivatives
    order (the tables). A state is the variable its derivative's ``derivative`` names."""
    if root.find("ModelExchange") is None:
        return []
    slot_of = {}
    for var in variables:
        if var.kind == "Real":
            slot_of[var.value_reference] = len(slot_of)
    by_index = root.find("ModelVariables").findall("ScalarVariable")
    states, derivatives = [], []
    for unknown in root.findall("ModelStructure/Derivatives/Unknown"):
        sv = by_index[int(unknown.get("index")) - 1]
        real = sv.find("Real")
        if real is None or real.get("derivative") is None:
            raise CFmuBuildError(f"modelDescription.xml: derivative {sv.get('name')!r} is not a Real with a "
                                 "derivative attribute")
        state = by_index[int(real.get("derivative")) - 1]
        if state.find("Real") is None:
            raise CFmuBuildError(f"modelDescription.xml: state {state.get('name')!r} of {sv.get('name')!r} is not a Real")
        states.append(slot_of[int(state.get("valueReference"))])
        derivatives.append(slot_of[int(sv.get("valueReference"))])
    n_z = int(root.get("numberOfEventIndicators") or 0)
    return ["#define CFMU_MODEL_EXCHANGE 1  /* the binary offers model exchange too */",
            f"#define CFMU_N_STATES {len(states)}",
            f"#define CFMU_N_EVENT_INDICATORS {n_z}",
            f"static const unsigned CFMU_STATE_SLOT[] = {{{', '.join(map(str, states or [0]))}}};",
            f"static const unsigned CFMU_DERIVATIVE_SLOT[] = {{{', '.join(map(str, derivatives or [0]))}}};"]


def _table_lines(kind: str, rows: list, fmi3: bool = False) -> List[str]:
    """The C tables of one FMI type: value references, start values, set flags, names."""
    table = _TABLE[kind]
    ctype, prefix = (_CTYPE3, "fmi3") if fmi3 else (_CTYPE, "fmi2")
    if kind == "Real":
        starts = [_c_real(r[1]) for r in rows]
    elif kind == "Integer":
        starts = [str(int(r[1] or 0)) for r in rows]
    elif kind == "Boolean":
        starts = [f"{prefix}True" if r[1] in ("true", "1") else f"{prefix}False" for r in rows]
    else:
        starts = [_c_string(r[1] or "") for r in rows]
    start_type = "const char *const" if kind == "String" else f"const {ctype[kind]}"
    return [
        f"static const {prefix}ValueReference CFMU_{table}_VR[] = {{{', '.join(str(r[0]) for r in rows)}}};",
        f"static {start_type} CFMU_{table}_START[] = {{{', '.join(starts)}}};",
        f"static const unsigned char CFMU_{table}_SET[] = {{{', '.join(str(r[2]) for r in rows)}}};",
        f"static const char *const CFMU_{table}_NAME[] = {{{', '.join(_c_string(r[3]) for r in rows)}}};",
    ]


#: value references below this are looked up in a table indexed by the reference (one load
#: per get/set); an FMU with a larger one is searched through its type's references
DENSE_VR_LIMIT = 1 << 16


def _slot_lines(kind: str, rows: list) -> List[str]:
    """The slot of every value reference of one FMI type, indexed by the reference (-1:
    none of this type), and CFMU_<TYPE>_VR_LIMIT, the references it covers (0: none; the
    slave then searches CFMU_<TYPE>_VR)."""
    table = _TABLE[kind]
    refs = [int(r[0]) for r in rows]
    limit = max(refs) + 1 if refs and max(refs) < DENSE_VR_LIMIT else 0
    slot_of = [-1] * max(limit, 1)
    for slot, vr in enumerate(refs if limit else ()):
        slot_of[vr] = slot
    return [f"#define CFMU_{table}_VR_LIMIT {limit}u",
            f"static const long CFMU_{table}_SLOT_OF[] = {{{', '.join(map(str, slot_of))}}};"]


def with_input_hook(header: str) -> str:
    """cfmu_vars.h text with CFMU_HAS_INPUT_HOOK defined: the slave calls the model's
    cfmu_inputs_set after every set in step mode (outputs with direct feedthrough)."""
    return header.replace("#define CFMU_VARS_H\n", "#define CFMU_VARS_H\n#define CFMU_HAS_INPUT_HOOK 1\n", 1)


def build_c_fmu(model_identifier: str, c_sources: Sequence[Path], model_description: str | Path,
                dest: Path, resources: Mapping[str, bytes | str | Path] | None = None,
                input_hook: bool = False) -> Path:
    """Compile a C model into a co-simulation FMU at dest and return dest: FMI 2.0 or 3.0
    as the model description's fmiVersion says (the slave fmi2_slave.c or fmi3_slave.c).

    model_identifier: CoSimulation modelIdentifier (binary name). c_sources: the model's
    C files (hooks of cfmu.h). model_description: XML text or a path to it.
    resources: file name -> content (bytes, text or a path) put under resources/.
    input_hook: the model defines cfmu_inputs_set (direct feedthrough in step mode).
    Raises CFmuBuildError with gcc's stderr if compilation fails.
    """
    text = Path(model_description).read_text() if isinstance(model_description, Path) else model_description
    if not isinstance(model_description, Path) and "<" not in text and Path(text).is_file():
        text = Path(text).read_text()
    root = ET.fromstring(text)
    version = 3 if root.get("fmiVersion", "").startswith("3") else 2
    cs = root.find("CoSimulation")
    if cs is None or cs.get("modelIdentifier") != model_identifier:
        raise CFmuBuildError(f"modelDescription.xml: CoSimulation modelIdentifier must be {model_identifier!r}, "
                             f"found {None if cs is None else cs.get('modelIdentifier')!r}")
    gcc = shutil.which(os.environ.get("CC", "gcc"))
    if gcc is None:
        raise CFmuBuildError("gcc not found on PATH (set CC to a C compiler)")
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"cfmu_{model_identifier}_") as tmp:
        tmp = Path(tmp)
        header = generate_vars_header(text)
        (tmp / "cfmu_vars.h").write_text(with_input_hook(header) if input_hook else header)
        binary = tmp / f"{model_identifier}.so"
        sources = [*(p for p in slave_sources(version) if p.suffix == ".c"), *map(Path, c_sources)]
        # hidden visibility: only the fmi2* / fmi3* functions (FMI2_Export, FMI3_Export) leave the library
        cmd = [gcc, "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wextra", "-Wno-type-limits", "-fvisibility=hidden",
               f"-I{tmp}", f"-I{C_DIR}", f"-I{FMI2_HEADERS}",
               *{f"-I{Path(s).resolve().parent}" for s in c_sources},
               *map(str, sources), "-o", str(binary), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 or not binary.is_file():
            raise CFmuBuildError(f"gcc failed building {model_identifier} (exit {proc.returncode}):\n{proc.stderr}")
        tmp_dest = dest.with_name(dest.name + ".tmp")
        with zipfile.ZipFile(tmp_dest, "w", zipfile.ZIP_DEFLATED) as fmu:
            fmu.writestr("modelDescription.xml", text)
            platform = "x86_64-linux" if version == 3 else "linux64"
            fmu.write(binary, f"binaries/{platform}/{model_identifier}.so")
            for name, content in (resources or {}).items():
                if isinstance(content, Path):
                    content = content.read_bytes()
                fmu.writestr(f"resources/{name}", content)
        tmp_dest.replace(dest)  # atomic: a reader never sees half an FMU
    return dest


#: resource carrying an FMU's source hash (resources/source.sha256), by which a build
#: detects a stale FMU
HASH_RESOURCE = "source.sha256"
