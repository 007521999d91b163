"""Make our pythonfmu FMUs load in hosts that are not Python (C/C++ tools, Simulink, ...).

pythonfmu 0.7.0's Linux binary ``libpythonfmu-export.so`` calls the Python C API but
does not link libpython (no DT_NEEDED): in a Python host the symbols are already there,
anywhere else ``dlopen`` fails with ``undefined symbol: _Py_NoneStruct``
(NTNU-IHB/PythonFMU issues #202, #206). :func:`make_host_independent` replaces the FMU's
``binaries/linux64/<id>.so`` by a small C shim (``units/cfmu_src/python_shim.c``) and
keeps pythonfmu's library beside it as ``<id>.pythonfmu.so``. On the first fmi2 call the
shim loads libpython (``RTLD_GLOBAL``) unless the host already has it, starts the
interpreter as the build's Python (so its venv's numpy/scipy are found), releases the
GIL and forwards every fmi2 function to the pythonfmu library.

Environment of a host machine (defaults are the build machine's paths, written into the
shim and into ``resources/native_host.txt``):

* ``ENDO_AM_LIBPYTHON``: path of ``libpython3.X.so.1.0`` (same X as the build);
* ``ENDO_AM_PYTHON``: Python executable whose environment has numpy, scipy (a venv's
  ``bin/python`` works: its ``pyvenv.cfg`` is honoured); ``PYTHONHOME``/``PYTHONPATH``
  are honoured too. If the path is not an executable file the FMU refuses to
  instantiate and says so on stderr (Python would otherwise quietly run from its
  compiled-in prefix, without the venv's packages).
"""
from __future__ import annotations

import functools
import io
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pythonfmu

from units.cfmu import CFMU_SRC, FMI2_HEADERS, CFmuBuildError

SHIM_SOURCE = CFMU_SRC / "python_shim.c"
PYTHONFMU_LINUX_BINARY = (Path(pythonfmu.__file__).resolve().parent / "resources" / "binaries"
                          / "linux64" / "libpythonfmu-export.so")
INFO_MEMBER = "resources/native_host.txt"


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
        raise CFmuBuildError("gcc not found on PATH: needed to build the non-Python-host shim")
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise CFmuBuildError(f"Python.h not found in {include}: the non-Python-host shim needs the Python "
                             f"development headers (Debian/Ubuntu: python{sys.version_info[0]}.{sys.version_info[1]}-dev)")
    with tempfile.TemporaryDirectory(prefix="pyshim_") as tmp:
        out = Path(tmp) / "shim.so"
        cmd = [gcc, "-shared", "-fPIC", "-O2", "-Wall", "-Wno-unused-variable", "-fvisibility=hidden",
               f"-I{include}", f"-I{FMI2_HEADERS}",
               f"-DENDO_AM_DEFAULT_LIBPYTHON={_c_string(libpython)}",
               f"-DENDO_AM_DEFAULT_PYTHON={_c_string(python)}",
               str(SHIM_SOURCE), "-o", str(out), "-ldl", "-lpthread"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise CFmuBuildError(f"gcc failed building the Python shim (exit {proc.returncode}):\n{proc.stderr}")
        return out.read_bytes()


def host_info(libpython: str, python: str) -> str:
    """Text of resources/native_host.txt: what a non-Python host machine needs."""
    version = ".".join(map(str, sys.version_info[:3]))
    return (f"This FMU runs Python code (pythonfmu {pythonfmu.__version__}).\n"
            f"Built with Python {version}; a host needs Python {sys.version_info[0]}.{sys.version_info[1]}.x "
            "with numpy and scipy importable.\n"
            f"ENDO_AM_LIBPYTHON  shared Python library (default {libpython})\n"
            f"ENDO_AM_PYTHON     Python executable/venv to run as (default {python}; must exist)\n"
            "PYTHONHOME / PYTHONPATH are honoured as by python itself.\n")


def make_host_independent(fmu_zip: Path, libpython: str | None = None, python: str | None = None) -> None:
    """Rewrite a pythonfmu FMU in place so its linux64 binary loads in any host process.

    libpython / python: defaults compiled into the shim (default: the running
    interpreter's shared library and sys.executable). Idempotent.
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
        shim = shim_binary(libpython, python)
        out = io.BytesIO()
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == member:
                    dst.writestr(real_member, data)
                    data = shim
                dst.writestr(item.filename, data)
            dst.writestr(INFO_MEMBER, host_info(libpython, python))
    tmp = fmu_zip.with_name(fmu_zip.name + ".native.tmp")
    tmp.write_bytes(out.getvalue())
    tmp.replace(fmu_zip)
