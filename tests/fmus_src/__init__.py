"""Test-only pythonfmu units of the master tests and benchmarks, built on demand.

:func:`build_test_fmu(module, dest_dir)` builds ``tests/fmus_src/<module>.py`` (one
``units.fmu_base.UnitSlave`` subclass) into ``dest_dir/<module without _fmu>.fmu`` with the
same modelDescription fix-up as our units (units, ModelStructure).
"""
from __future__ import annotations

import importlib
import io
import sys
import tempfile
import zipfile
from pathlib import Path

from pythonfmu.builder import FmuBuilder

HERE = Path(__file__).resolve().parent
UNITS_DIR = HERE.parents[1] / "units"


def build_test_fmu(module: str, dest_dir: Path) -> Path:
    from units.build import _fix_model_description
    from units.fmu_base import UnitSlave

    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    mod = importlib.import_module(module)
    cls = next(c for c in vars(mod).values() if isinstance(c, type) and issubclass(c, UnitSlave)
               and c is not UnitSlave and c.__module__ == mod.__name__)
    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    target = dest_dir / f"{module.removesuffix('_fmu')}.fmu"
    with tempfile.TemporaryDirectory(prefix=f"build_{module}_") as tmp:
        raw = FmuBuilder.build_FMU(HERE / f"{module}.py", dest=Path(tmp) / target.name,
                                   project_files=[UNITS_DIR], canGetAndSetFMUstate=True,
                                   canSerializeFMUstate=True)
        ports = {p.name: p for p in cls.PORTS}
        out = io.BytesIO()
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = _fix_model_description(data, ports)
                dst.writestr(item.filename, data)
        target.write_bytes(out.getvalue())
    return target
