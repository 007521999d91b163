"""The compiled core's shared library: ``core.c`` compiled once per source version with
the system's C compiler (``CC``, else ``gcc``, else ``cc``) into the cache folder
(``MASTER_CACHE`` or ``~/.cache/endo-am-master``, as the out-of-process host), keyed by
the hash of the sources and the flags, and loaded with ctypes.

``-ffp-contract=off``: no fused multiply-add, so a connection's ``x * scale + offset`` is
rounded twice, as numpy computes it in the Python loop (bit-identical results).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Dict, Optional, Tuple

from master.engine.separate import cache_folder

HERE = Path(__file__).resolve().parent
SOURCES = ("core.h", "core.c")
FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math", "-shared", "-fPIC", "-fvisibility=hidden")
SUFFIX = ".dll" if sys.platform == "win32" else ".so"

#: folder -> (library, '') or (None, why it is not available)
_LOADED: Dict[str, Tuple[Optional[ctypes.CDLL], str]] = {}


class CoreUnavailable(RuntimeError):
    """The compiled core cannot be built or loaded here (the message says why)."""


def compiler() -> Optional[str]:
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


def folder() -> Path:
    digest = hashlib.sha256(b"".join((HERE / name).read_bytes() for name in SOURCES)
                            + " ".join(FLAGS).encode()).hexdigest()[:16]
    return cache_folder() / f"core_{digest}"


def _compile(target: Path, cc: str) -> None:
    """core.c into ``target`` through a temporary file beside it (no half-built library is used)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        out = Path(tmp) / target.name
        cmd = [cc, *FLAGS, str(HERE / "core.c"), "-o", str(out), "-lm"]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as exc:
            raise CoreUnavailable(f"the C compiler {cc!r} cannot be run ({exc.strerror or exc}); install gcc or "
                                  "set CC") from None
        if proc.returncode != 0:
            raise CoreUnavailable(f"{' '.join(cmd)} failed:\n{proc.stderr.strip()}")
        os.replace(out, target)


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    lib.core_abi_version.restype = ctypes.c_int32
    lib.core_clock_ns.restype = ctypes.c_int64
    lib.core_run_block.restype = ctypes.c_int64
    lib.core_run_block.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int64,
                                   ctypes.c_int64, ctypes.c_int32, ctypes.c_int64, ctypes.c_void_p]
    return lib


def library() -> ctypes.CDLL:
    """The loaded core, built first when the cache has none of this source version;
    :class:`CoreUnavailable` naming why not (no compiler, a failed build, a failed load)."""
    where = folder()
    key = str(where)
    if key not in _LOADED:
        _LOADED[key] = _load(where / f"core{SUFFIX}")
    lib, why = _LOADED[key]
    if lib is None:
        raise CoreUnavailable(why)
    return lib


def _load(target: Path) -> Tuple[Optional[ctypes.CDLL], str]:
    try:
        if not target.exists():
            cc = compiler()
            if cc is None:
                raise CoreUnavailable("no C compiler found to build the compiled core (gcc, cc or CC)")
            _compile(target, cc)
        return _declare(ctypes.CDLL(str(target))), ""
    except CoreUnavailable as exc:
        return None, str(exc)
    except OSError as exc:
        return None, f"cannot load {target}: {exc}"


def forget() -> None:
    """Load again on the next :func:`library` (tests that change CC or MASTER_CACHE)."""
    _LOADED.clear()
