"""C twins of the Python units: FMI 2.0 co-simulation FMUs that run with no Python.

Each twin ``<role>_c`` has the variables of the Python unit ``<role>`` (names, value
references, causality, variability, units, descriptions, start values) and the same
physics, written in C99 in ``units/c_twins/<role>.c`` on the hooks of
``units/cfmu_src/cfmu.h``. One source of truth:

* the model description is generated from the Python adapter (its ``PORTS``, through
  pythonfmu's own ``to_xml`` and :func:`units.adapters.fix_model_description`, exactly as
  the Python FMU's), then given the twin's identity, ``DefaultExperiment`` (1 ms), the
  ``SourceFiles``; its DefaultExperiment and the outputs' ``dependencies`` (the
  adapter's ``FEEDTHROUGH``) are the Python FMU's;
* ``<role>_params.h`` holds every constant the C code needs beyond the FMI variables
  (model constants, geometry, quadrature nodes), generated from the Python parameter
  modules;
* ``cfmu_vars.h`` comes from :func:`units.cfmu.generate_vars_header`, with the twin's
  private state (``TwinState`` of ``units/c_twins/<role>_state.h``: what the Python unit
  keeps outside its FMI variables) appended to ``ModelValues``, so FMU state
  get/set/serialise stays a copy of one struct.

Generated files are written at build time into the FMU's ``sources/`` (with the C files,
so the FMU can be rebuilt from them) and never committed. The FMU carries
``binaries/linux64/<id>.so`` (gcc) and, when ``x86_64-w64-mingw32-gcc`` is on PATH,
``binaries/win64/<id>.dll``; without that compiler the win64 binary is skipped with a
logged note.
"""
from __future__ import annotations

import hashlib
import inspect
import logging
import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Sequence, Tuple
from xml.etree import ElementTree as ET

import pythonfmu

from units import cfmu
from units.adapters import adapter_class, fix_model_description

log = logging.getLogger(__name__)

TWIN_DIR = cfmu.UNITS_DIR / "c_twins"
MINGW_GCC = "x86_64-w64-mingw32-gcc"


def _define(name: str, value) -> str:
    if isinstance(value, bool):
        return f"#define {name} {int(value)}"
    if isinstance(value, int):
        return f"#define {name} {value}"
    if isinstance(value, float):
        return f"#define {name} ({cfmu._c_real(repr(value))})"
    if isinstance(value, str):
        return f"#define {name} {cfmu._c_string(value)}"
    values = [float(v) for v in value]
    return f"static const double {name}[{len(values)}] = {{{', '.join(cfmu._c_real(repr(v)) for v in values)}}};"


@dataclass(frozen=True)
class Twin:
    """One C twin: the Python role it mirrors and what the build needs to know about it.

    role: key of :data:`units.adapters.ADAPTERS`. constants: function returning name ->
    value for ``<role>_params.h`` (numbers, strings, float sequences as static arrays).
    Which outputs feed through from which inputs is the adapter's ``FEEDTHROUGH``.
    """

    role: str
    constants: Callable[[], Mapping[str, object]] = dict

    @property
    def feedthrough(self) -> Mapping[str, Tuple[str, ...]]:
        """Output -> inputs it depends on directly (the Python adapter's FEEDTHROUGH)."""
        return adapter_class(self.role).FEEDTHROUGH

    @property
    def input_hook(self) -> bool:
        """The model defines ``cfmu_inputs_set``, called after every set in step mode:
        exactly the twins with direct feedthrough."""
        return bool(self.feedthrough)

    @property
    def identifier(self) -> str:
        return f"{self.role}_c"

    @property
    def c_file(self) -> Path:
        return TWIN_DIR / f"{self.role}.c"

    @property
    def own_sources(self) -> List[Path]:
        """Hand-written C of this twin: the model file and its headers."""
        return sorted(p for p in TWIN_DIR.iterdir()
                      if p.suffix in (".c", ".h") and (p.stem == self.role or p.stem.startswith(self.role + "_")))


# -- constants of each role, from the Python parameter modules -----------------------------
def _coupling_constants():
    from units.coupling import SERIES_THRESHOLD
    return {"COUPLING_SERIES_THRESHOLD": float(SERIES_THRESHOLD)}


def _flow_controller_constants():
    return {}


def _extruder_constants():
    from units.extruder import Extruder
    return {"EXTRUDER_MAX_VOLUME_CHANGE": float(Extruder.MAX_VOLUME_CHANGE),
            "EXTRUDER_MAX_SUBSTEPS": int(Extruder.MAX_SUBSTEPS)}


def _geometry_constants():
    from units.arm_parameters import ARM_GEOMETRY as g
    return {"ARM_A1": g.a1, "ARM_A2": g.a2, "ARM_A3": g.a3, "ARM_A4": g.a4, "ARM_D7": g.d7, "ARM_A8": g.a8,
            "ARM_NOZZLE_LENGTH": g.nozzle_length, "ARM_RCM_HEIGHT": g.rcm_height,
            "ARM_RCM_DISTANCE": g.rcm_distance, "ARM_LINK3_ANGLE": g.link3_angle, "ARM_ELBOW": int(g.elbow),
            "ARM_JOINT_LOWER": g.joint_lower, "ARM_JOINT_UPPER": g.joint_upper,
            "ARM_GRAVITY": g.gravity}


def _path_constants():
    import numpy as np
    from units import path
    from units.path import PATH_PARAMETERS as p
    # the U-turn's lateral shift and overshoot per unit turn length, as RasterPath computes them
    shift = float(path._GL_W @ np.sin(np.pi * path.smoothstep5(path._GL_X)))
    over = 0.5 * float(path._GL_W @ np.cos(np.pi * path.smoothstep5(0.5 * path._GL_X)))
    flow = inspect.signature(path.FlowSchedule.__init__).parameters
    return {"PATH_SIDE": p.side, "PATH_DOME_HEIGHT": p.dome_height, "PATH_RAMP": p.ramp,
            "PATH_APEX_FROM_RCM": p.apex_from_rcm, "PATH_SAMPLE_SPACING": p.sample_spacing,
            "PATH_GL_N": len(path._GL_X), "PATH_GL_X": path._GL_X.tolist(), "PATH_GL_W": path._GL_W.tolist(),
            "PATH_TURN_SHIFT": shift, "PATH_TURN_OVER": over,
            "PATH_FLOW_GRID": float(flow["grid"].default), "PATH_FLOW_TOL": float(flow["tol"].default),
            "PATH_FLOW_CONSTANT": path.FLOW_CONSTANT, "PATH_FLOW_PULSED": path.FLOW_PULSED,
            **_geometry_constants()}


def _arm_constants():
    import numpy as np
    from units import arm_dynamics as dyn
    from units.arm_fmu import MAX_SATURATION_WARNINGS, tool_frame
    from units.arm_kinematics import dh_table
    from units.arm_parameters import ARM_DYNAMICS, ARM_GEOMETRY
    rows = dh_table(ARM_GEOMETRY)
    body = dyn.ArmRigidBody(rows, ARM_DYNAMICS, ARM_GEOMETRY.gravity, tool_frame(ARM_GEOMETRY))
    placements = [dyn.joint_placement(*row[:4]) for row in rows]
    inertials = dyn.link_inertials(rows, ARM_DYNAMICS)
    tool_r, tool_p = tool_frame(ARM_GEOMETRY)
    flat = lambda arrays: np.concatenate([np.ravel(a) for a in arrays]).tolist()  # noqa: E731
    return {
        "ARM_N_JOINTS": len(rows), "ARM_N_RIGID": dyn.N_RIGID, "ARM_PRISMATIC": dyn.PRISMATIC,
        # joint placement of every D-H row (rotation row-major, translation) [1, m]
        "ARM_PLACEMENT_R": flat(r for r, _ in placements), "ARM_PLACEMENT_P": flat(p for _, p in placements),
        "ARM_JOINT_IS_PRISMATIC": [float(row.joint_type == "P") for row in rows],
        # links 1..6: mass [kg], centre of mass [m], inertia about it (row-major) [kg m^2]
        "ARM_LINK_MASS": [float(i.mass) for i in inertials], "ARM_LINK_COM": flat(i.com for i in inertials),
        "ARM_LINK_INERTIA": flat(i.inertia for i in inertials),
        "ARM_ARMATURE": body.armature.tolist(), "ARM_COULOMB": body.coulomb.tolist(),
        "ARM_VISCOUS": body.viscous.tolist(), "ARM_V_SCALE": body.v_scale.tolist(),
        "ARM_INV_V_SCALE": body.inv_v_scale.tolist(), "ARM_TAU_MAX": body.tau_max.tolist(),
        "ARM_INV_TAU_MAX": body.inv_tau_max.tolist(), "ARM_GRAVITY_VECTOR": list(ARM_GEOMETRY.gravity),
        # nozzle tip frame in frame 9 (rotation row-major, offset [m])
        "ARM_TOOL_R": np.ravel(tool_r).tolist(), "ARM_TOOL_P": np.ravel(tool_p).tolist(),
        # saturation onsets logged per instance
        "ARM_MAX_SATURATION_WARNINGS": int(MAX_SATURATION_WARNINGS),
    }


TWINS: Dict[str, Twin] = {t.identifier: t for t in (
    Twin("coupling", constants=_coupling_constants),  # torque updated at doStep: no feedthrough
    Twin("flow_controller", constants=_flow_controller_constants),  # Q_in feeds through (FEEDTHROUGH)
    Twin("extruder", constants=_extruder_constants),  # outputs follow the states: no feedthrough
    Twin("path", constants=_path_constants),           # no inputs
    Twin("arm", constants=_arm_constants),             # outputs at the step's end: no feedthrough
)}


# -- model description ------------------------------------------------------------------------
def python_model_description(role: str) -> ET.Element:
    """The model description of the Python FMU of ``role`` as units.build writes it."""
    cls = adapter_class(role)
    with tempfile.TemporaryDirectory(prefix="twin_md_") as tmp:
        instance = cls(instance_name="dummyInstance", resources=tmp)
        xml = ET.tostring(instance.to_xml({"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}))
    return ET.fromstring(fix_model_description(xml, {p.name: p for p in cls.PORTS}, cls.FEEDTHROUGH))


def source_file_names(twin: Twin) -> List[str]:
    """C files compiled into the binary (the SourceFiles of the model description)."""
    return ["fmi2_slave.c", twin.c_file.name]


def model_description(unit: str) -> str:
    """modelDescription.xml of the C twin ``unit`` (a key of :data:`TWINS`)."""
    twin = TWINS[unit]
    root = python_model_description(twin.role)
    variables = root.find("ModelVariables")
    interface = ET.tostring(variables)
    root.set("modelName", twin.identifier)
    root.set("guid", "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, f"endo-am/{unit}/" + hashlib.sha256(interface).hexdigest()))
    root.set("generationTool", "units/native_twins.py (C twin of the Python unit)")
    root.attrib.pop("generationDateAndTime", None)
    root.set("description", root.get("description", "") + " [C twin, no Python]")
    root.set("numberOfEventIndicators", "0")

    cs = root.find("CoSimulation")
    cs.attrib.clear()
    cs.attrib.update({"modelIdentifier": twin.identifier, "canHandleVariableCommunicationStepSize": "true",
                      "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
                      "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
                      "canNotUseMemoryManagementFunctions": "true"})
    files = ET.SubElement(cs, "SourceFiles")
    for name in source_file_names(twin):
        ET.SubElement(files, "File", name=name)

    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


# -- generated headers ----------------------------------------------------------------------
def params_header(twin: Twin) -> str:
    """Source of ``<role>_params.h``: the role's constants from the Python modules."""
    guard = f"{twin.role.upper()}_PARAMS_H"
    lines = ["/* generated by units/native_twins.py from the Python parameter modules: do not edit */",
             f"#ifndef {guard}", f"#define {guard}"]
    lines += [_define(name, value) for name, value in twin.constants().items()]
    lines += ["#endif", ""]
    return "\n".join(lines)


def vars_header(twin: Twin, description: str) -> str:
    """cfmu_vars.h with the twin's private state in ModelValues (and the input hook flag)."""
    text = cfmu.generate_vars_header(description)
    state = f"{twin.role}_state.h"
    if (TWIN_DIR / state).is_file():
        text = text.replace('#include "fmi2TypesPlatform.h"',
                            f'#include "fmi2TypesPlatform.h"\n#include "{state}"', 1)
        text = text.replace("} ModelValues;", "    TwinState x;  /* model state kept outside the FMI variables */\n"
                            "} ModelValues;", 1)
    if twin.input_hook:
        text = text.replace("#define CFMU_GUID", "#define CFMU_HAS_INPUT_HOOK 1\n#define CFMU_GUID", 1)
    return text


def generated_sources(unit: str) -> Dict[str, str]:
    """File name -> text of every file of the twin's sources/ folder."""
    twin = TWINS[unit]
    description = model_description(unit)
    files = {"cfmu_vars.h": vars_header(twin, description)}
    if twin.constants():
        files[f"{twin.role}_params.h"] = params_header(twin)
    for path in [*cfmu.slave_sources(), *twin.own_sources]:
        files[path.name] = path.read_text()
    return {"modelDescription.xml": description, **files}


# -- build --------------------------------------------------------------------------------------
def twin_sources(unit: str) -> List[Path]:
    """Every file the twin is built from: its C, the slave, the builders, the Python units."""
    return [*TWINS[unit].own_sources, *cfmu.slave_sources(), Path(cfmu.__file__).resolve(),
            Path(__file__).resolve(), *sorted(cfmu.UNITS_DIR.glob("*.py"))]


def twin_hash(unit: str) -> str:
    """sha256 over :func:`twin_sources` and pythonfmu's version (it writes the variable list)."""
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    for path in twin_sources(unit):
        digest.update(path.relative_to(cfmu.UNITS_DIR).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _compile(compiler: str, sources: Sequence[Path], include: Path, output: Path, windows: bool) -> None:
    cmd = [compiler, "-shared", "-O2", "-std=c99", "-Wall", "-Wextra", "-Wno-type-limits",
           f"-I{include}", f"-I{cfmu.FMI2_HEADERS}", *map(str, sources), "-o", str(output)]
    cmd += ["-static-libgcc"] if windows else ["-fPIC", "-fvisibility=hidden"]
    cmd += ["-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or not output.is_file():
        raise cfmu.CFmuBuildError(f"{compiler} failed building {output.name} (exit {proc.returncode}):\n{proc.stderr}")


def build_twin(unit: str, dest: Path) -> Path:
    """Build the C twin ``unit`` into the FMU file dest (atomically) and return dest."""
    twin = TWINS[unit]
    gcc = shutil.which(os.environ.get("CC", "gcc"))
    if gcc is None:
        raise cfmu.CFmuBuildError("gcc not found on PATH (set CC to a C compiler)")
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    files = generated_sources(unit)
    with tempfile.TemporaryDirectory(prefix=f"twin_{unit}_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, text in files.items():
            if name != "modelDescription.xml":
                (src / name).write_text(text)
        compiled = [src / name for name in source_file_names(twin)]
        binaries = {f"binaries/linux64/{twin.identifier}.so": Path(tmp) / f"{twin.identifier}.so"}
        _compile(gcc, compiled, src, binaries[f"binaries/linux64/{twin.identifier}.so"], windows=False)
        mingw = shutil.which(MINGW_GCC)
        if mingw:
            dll = Path(tmp) / f"{twin.identifier}.dll"
            _compile(mingw, compiled, src, dll, windows=True)
            binaries[f"binaries/win64/{twin.identifier}.dll"] = dll
        else:
            log.warning("%s: %s not on PATH, no binaries/win64 in %s", unit, MINGW_GCC, dest.name)
        tmp_dest = dest.with_name(dest.name + ".tmp")
        with zipfile.ZipFile(tmp_dest, "w", zipfile.ZIP_DEFLATED) as fmu:
            fmu.writestr("modelDescription.xml", files["modelDescription.xml"])
            for member, path in binaries.items():
                fmu.write(path, member)
            for name in sorted(files):
                if name != "modelDescription.xml":
                    fmu.writestr(f"sources/{name}", files[name])
            fmu.writestr(f"resources/{cfmu.HASH_RESOURCE}", twin_hash(unit) + "\n")
        tmp_dest.replace(dest)
    return dest
