"""The container library of an exported FMU: the container's C sources (``c/``) and the
compiled core (``master/engine/core/core.c``, the master inside the FMU) compiled into one
shared library per platform: linux64 with gcc (``CC``), win64 with
``x86_64-w64-mingw32-gcc`` when it is installed.

``-ffp-contract=off`` as for the core in ``master run``: a connection's ``x * scale +
offset`` is rounded twice, as numpy computes it, so the FMU gives the master's numbers.
The core's entry points are compiled without export (``CORE_API`` empty): the library
exports the FMI functions only.

A library does not depend on the scenario (the configuration is read at instantiation)
nor on its file name, so each (platform, FMI version) is compiled once per version of
the sources, compiler and flags into the cache folder (``MASTER_CACHE`` or
``~/.cache/endo-am-master``, as the core's library) and copied from there.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Dict, List, Optional

import fmpy

from master.engine.core.build import HERE as CORE_DIR
from master.engine.separate import cache_folder

C_DIR = Path(__file__).resolve().parent / "c"
FMI_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
COMMON = ("container_config.c", "container_units.c", "container_system.c", "container_run.c")
INTERFACE = {2: "container_fmi2.c", 3: "container_fmi3.c"}
FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math", "-shared", "-Wall", "-DCORE_API=")
MINGW_GCC = "x86_64-w64-mingw32-gcc"
#: container platform -> (binaries/ folder of FMI 2.0, of FMI 3.0, file suffix)
FOLDERS = {"linux64": ("linux64", "x86_64-linux", ".so"), "win64": ("win64", "x86_64-windows", ".dll")}


class BuildError(RuntimeError):
    """The container library does not compile; the compiler's message."""


def compilers() -> Dict[str, Optional[str]]:
    """Container platform -> the compiler for it (None: not installed)."""
    return {"linux64": os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc"),
            "win64": shutil.which(MINGW_GCC)}


def sources(fmi: int) -> List[Path]:
    return [C_DIR / name for name in (*COMMON, INTERFACE[fmi])] + [CORE_DIR / "core.c"]


def binary_member(platform: str, fmi: int, identifier: str) -> str:
    """The archive member of the container library of a platform."""
    folder2, folder3, suffix = FOLDERS[platform]
    return f"binaries/{folder2 if fmi == 2 else folder3}/{identifier}{suffix}"


def compile_library(platform: str, fmi: int, out: Path) -> Path:
    """The container library for ``platform`` (FMI ``fmi`` interface) at ``out``."""
    cc = compilers()[platform]
    if cc is None:
        raise BuildError(f"no C compiler for {platform} (gcc, or {MINGW_GCC} for win64)")
    extra = ["-fPIC", "-fvisibility=hidden", "-ldl"] if platform == "linux64" else ["-static-libgcc"]
    cmd = [cc, *FLAGS, f"-I{C_DIR}", f"-I{CORE_DIR}", f"-I{FMI_HEADERS}", *map(str, sources(fmi)), "-o", str(out),
           *extra, "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{proc.stderr.strip()}")
    return out


def cached_library(platform: str, fmi: int) -> Path:
    """The container library of a platform and FMI version, compiled once per version of
    the sources, compiler and flags (module doc)."""
    digest = hashlib.sha256()
    for path in [*sources(fmi), *C_DIR.glob("*.h"), CORE_DIR / "core.h"]:
        digest.update(path.name.encode() + path.read_bytes())
    digest.update(" ".join((str(compilers()[platform]), platform, str(fmi), *FLAGS)).encode())
    target = cache_folder() / f"fmu_container_{digest.hexdigest()[:16]}" / f"container{FOLDERS[platform][2]}"
    if not target.is_file():
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
            out = compile_library(platform, fmi, Path(tmp) / target.name)
            os.replace(out, target)   # no half-built library is ever used
    return target


def libraries(fmi: int, identifier: str, platforms) -> Dict[str, bytes]:
    """Archive member -> library bytes for every platform in ``platforms`` that has a
    compiler here (linux64 always needs one)."""
    return {binary_member(platform, fmi, identifier): cached_library(platform, fmi).read_bytes()
            for platform in platforms if compilers()[platform] is not None or platform == "linux64"}
