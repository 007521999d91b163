"""The Python-host shim: pythonfmu FMUs that load in hosts that are not Python (C/C++
tools, Simulink, ...).

pythonfmu 0.7.0's Linux binary ``libpythonfmu-export.so`` calls the Python C API but
does not link libpython (no DT_NEEDED): in a Python host the symbols are already there,
anywhere else ``dlopen`` fails with ``undefined symbol: _Py_NoneStruct``
(NTNU-IHB/PythonFMU issues #202, #206). :func:`make_host_independent` replaces the FMU's
``binaries/linux64/<id>.so`` by a small C shim (``fmukit/c/python_shim.c``) and
keeps pythonfmu's library beside it as ``<id>.pythonfmu.so``. On the first fmi2 call the
shim loads libpython (``RTLD_GLOBAL``) unless the host already has it, starts the
interpreter as the build's Python (so its venv's numpy/scipy are found), releases the
GIL and forwards every fmi2 function to the pythonfmu library.

Environment of a host machine (defaults are the build machine's paths, written into the
shim and into ``resources/python_host.txt``):

* ``ENDO_AM_LIBPYTHON``: path of ``libpython3.X.so.1.0`` (same X as the build);
* ``ENDO_AM_PYTHON``: Python executable whose environment has numpy, scipy (a venv's
  ``bin/python`` works: its ``pyvenv.cfg`` is honoured); ``PYTHONHOME``/``PYTHONPATH``
  are honoured too. If the path is not an executable file the FMU refuses to
  instantiate and says so through the FMI logger (Python would otherwise quietly run
  from its compiled-in prefix, without the venv's packages); in a Python host, where the
  host's interpreter runs the FMU, a set ENDO_AM_PYTHON that does not exist is refused
  too and one that exists but is not the host's interpreter is logged as a warning.

The shim also checks, at fmi2Instantiate, the GUID (written into its binary here, see
:data:`GUID_SLOT`) and that the interpreter can import the FMU's code
(``fmukit/c/python_check.py``, compiled in): a missing module is logged as an
fmi2Error naming the interpreter, the module and its pip requirement, read from
``resources/requirements.txt``, which :func:`make_host_independent` writes from the
third-party imports of the packed code (pinocchio's pip package is ``pin``), leaving out
the imports its project declares optional (no FMU call executes them).
"""
from __future__ import annotations

import ast
import functools
import importlib.metadata
import io
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from typing import Dict, Iterable, List, Sequence
from xml.etree import ElementTree as ET

import pythonfmu

from fmukit.c_slave import C_DIR, FMI2_HEADERS, CFmuBuildError

SHIM_SOURCE = C_DIR / "python_shim.c"
#: the Python check the shim runs at fmi2Instantiate (compiled into the shim as text)
CHECK_SOURCE = C_DIR / "python_check.py"
PYTHONFMU_LINUX_BINARY = (Path(pythonfmu.__file__).resolve().parent / "resources" / "binaries"
                          / "linux64" / "libpythonfmu-export.so")
INFO_MEMBER = "resources/python_host.txt"
REQUIREMENTS_MEMBER = "resources/requirements.txt"
#: bytes of the shim's endo_am_guid array before packing: replaced by the FMU's GUID
#: (padded with NULs to the same length) in each FMU's copy of the binary
GUID_SLOT = b"@ENDO_AM_GUID_SLOT@" + b"." * (95 - len(b"@ENDO_AM_GUID_SLOT@"))
#: import name -> pip package where they differ and the installed metadata does not say
PIP_NAMES = {"pinocchio": "pin"}


def default_libpython() -> str:
    """Path of the shared libpython of the running interpreter (the shim's default).

    Also for interpreters linked statically (Debian's python3 with the separate
    libpython3.X package): LIBDIR/INSTSONAME is where that library lives; if it does not
    exist the shim says so at run time and ENDO_AM_LIBPYTHON points elsewhere.
    """
    version = f"{sys.version_info[0]}.{sys.version_info[1]}"
    libdir = sysconfig.get_config_var("LIBDIR") or "/usr/lib"
    soname = sysconfig.get_config_var("INSTSONAME") or f"libpython{version}.so.1.0"
    if soname.endswith(".a"):  # static-only build: name the shared library it would have
        soname = f"libpython{version}{getattr(sys, 'abiflags', '')}.so.1.0"
    return str(Path(libdir) / soname)


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


@functools.lru_cache(maxsize=4)
def shim_binary(libpython: str, python: str) -> bytes:
    """The compiled shim with the given default libpython and Python executable paths."""
    gcc = shutil.which("gcc")
    if gcc is None:
        raise CFmuBuildError("gcc not found on PATH: needed to build the Python-host shim")
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise CFmuBuildError(f"Python.h not found in {include}: the Python-host shim needs the Python "
                             f"development headers (Debian/Ubuntu: python{sys.version_info[0]}.{sys.version_info[1]}-dev)")
    with tempfile.TemporaryDirectory(prefix="pyshim_") as tmp:
        out = Path(tmp) / "shim.so"
        check = CHECK_SOURCE.read_text()
        (Path(tmp) / "python_check.h").write_text(
            "/* generated by fmukit/python_host.py from python_check.py */\n#define ENDO_AM_CHECK_SOURCE "
            + " \\\n    ".join(_c_string(line)[:-1] + '\\n"' for line in check.splitlines()) + "\n")
        cmd = [gcc, "-shared", "-fPIC", "-O2", "-Wall", "-Wno-unused-variable", "-fvisibility=hidden",
               f"-I{include}", f"-I{FMI2_HEADERS}", f"-I{tmp}",
               f"-DENDO_AM_DEFAULT_LIBPYTHON={_c_string(libpython)}",
               f"-DENDO_AM_DEFAULT_PYTHON={_c_string(python)}",
               f"-DENDO_AM_GUID_SLOT={_c_string(GUID_SLOT.decode())}",
               str(SHIM_SOURCE), "-o", str(out), "-ldl", "-lpthread"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise CFmuBuildError(f"gcc failed building the Python shim (exit {proc.returncode}):\n{proc.stderr}")
        return out.read_bytes()


def with_guid(shim: bytes, guid: str) -> bytes:
    """The shim binary with the FMU's GUID in its endo_am_guid slot."""
    value = guid.encode()
    if shim.count(GUID_SLOT) != 1 or len(value) >= len(GUID_SLOT):
        raise CFmuBuildError(f"cannot write GUID {guid!r} into the shim (slot found {shim.count(GUID_SLOT)} times)")
    return shim.replace(GUID_SLOT, value.ljust(len(GUID_SLOT), b"\0"))


def _requirement(module: str) -> str:
    """pip requirement of an import name, pinned to the version installed here."""
    names = importlib.metadata.packages_distributions().get(module) or []
    dist = PIP_NAMES.get(module) or (names[0] if names else module)
    try:
        return f"{dist}=={importlib.metadata.version(dist)}"
    except importlib.metadata.PackageNotFoundError:
        return dist


def third_party_imports(sources: Dict[str, bytes], packed: Sequence[str] = (),
                        optional: Iterable[str] = ()) -> List[str]:
    """Top-level modules the Python files (archive name -> source) import that are neither
    the standard library, nor packed (top-level names in ``packed``), nor ``optional``
    (imports no FMU call executes); first seen first."""
    packed = set(packed) | set(optional)
    found: List[str] = []
    for name, source in sources.items():
        for node in ast.walk(ast.parse(source, filename=name)):
            if isinstance(node, ast.Import):
                modules = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules = [node.module]
            else:
                continue
            for module in (m.split(".")[0] for m in modules):
                if module not in packed and module not in sys.stdlib_module_names and module not in found:
                    found.append(module)
    return found


def requirements_text(modules: Sequence[str]) -> str:
    """resources/requirements.txt: pip requirements, each with the import it provides."""
    lines = ["# pip requirements of this FMU's Python code: python -m pip install -r requirements.txt"]
    lines += [f"{_requirement(m)}  # import {m}" for m in modules]
    return "\n".join(lines) + "\n"


def host_info(libpython: str, python: str, requirements: Sequence[str] = ()) -> str:
    """Text of resources/python_host.txt: what a non-Python host machine needs."""
    version = ".".join(map(str, sys.version_info[:3]))
    needs = ", ".join(requirements) or "no third-party packages"
    return (f"This FMU runs Python code (pythonfmu {pythonfmu.__version__}).\n"
            f"Built with Python {version}; a host needs Python {sys.version_info[0]}.{sys.version_info[1]}.x "
            f"with these pip requirements installed: {needs} (resources/requirements.txt;\n"
            "python -m pip install -r requirements.txt).\n"
            f"ENDO_AM_LIBPYTHON  shared Python library (default {libpython})\n"
            f"ENDO_AM_PYTHON     Python executable/venv to run as (default {python}; must exist)\n"
            "PYTHONHOME / PYTHONPATH are honoured as by python itself.\n")


def make_host_independent(fmu_zip: Path, libpython: str | None = None, python: str | None = None,
                          optional_imports: Iterable[str] = ()) -> None:
    """Rewrite a pythonfmu FMU in place so its linux64 binary loads in any host process.

    libpython / python: defaults compiled into the shim (default: the running
    interpreter's shared library and sys.executable). optional_imports: imports of the
    packed code no FMU call executes (left out of the requirements). Idempotent.
    """
    fmu_zip = Path(fmu_zip)
    libpython = libpython or default_libpython()
    python = python or sys.executable
    with zipfile.ZipFile(fmu_zip) as src:
        root = ET.fromstring(src.read("modelDescription.xml"))
        cs = root.find("CoSimulation")
        if cs is None:
            raise ValueError(f"{fmu_zip}: not a co-simulation FMU")
        identifier = cs.get("modelIdentifier")
        member = f"binaries/linux64/{identifier}.so"
        real_member = f"binaries/linux64/{identifier}.pythonfmu.so"
        names = src.namelist()
        if real_member in names:
            return  # already done
        if member not in names:
            raise ValueError(f"{fmu_zip}: no {member}")
        if src.read(member) != PYTHONFMU_LINUX_BINARY.read_bytes():
            raise ValueError(f"{fmu_zip}: {member} is not pythonfmu {pythonfmu.__version__}'s library")
        shim = with_guid(shim_binary(libpython, python), root.get("guid"))
        code = {n: src.read(n) for n in names if n.startswith("resources/") and n.endswith(".py")
                and not n.startswith("resources/pythonfmu/")}
        packed = {Path(n).parts[1].removesuffix(".py") for n in names
                  if n.startswith("resources/") and len(Path(n).parts) > 1}
        requirements = requirements_text(third_party_imports(code, packed, optional_imports))
        out = io.BytesIO()
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == member:
                    dst.writestr(real_member, data)
                    data = shim
                dst.writestr(item.filename, data)
            dst.writestr(REQUIREMENTS_MEMBER, requirements)
            dst.writestr(INFO_MEMBER, host_info(libpython, python, [
                line.split("#")[0].strip() for line in requirements.splitlines()[1:]]))
    tmp = fmu_zip.with_name(fmu_zip.name + ".host.tmp")
    tmp.write_bytes(out.getvalue())
    tmp.replace(fmu_zip)
