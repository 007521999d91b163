"""Test-only pythonfmu units of the master tests and benchmarks, built on demand.

:func:`build_test_fmu(module, dest_dir)` builds ``tests/fmus_src/<module>.py`` (one
``units.fmu_base.UnitSlave`` subclass) into ``dest_dir/<module without _fmu>.fmu`` with the
same modelDescription fix-up as our units (units, ModelStructure).
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
UNITS_DIR = HERE.parents[1] / "units"


def build_test_fmu(module: str, dest_dir: Path) -> Path:
    from units.build import package_fmu
    from units.fmu_base import UnitSlave

    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    mod = importlib.import_module(module)
    cls = next(c for c in vars(mod).values() if isinstance(c, type) and issubclass(c, UnitSlave)
               and c is not UnitSlave and c.__module__ == mod.__name__)
    target = Path(dest_dir) / f"{module.removesuffix('_fmu')}.fmu"
    return package_fmu(HERE / f"{module}.py", cls.PORTS, target, project_files=[UNITS_DIR],
                       canGetAndSetFMUstate=True, canSerializeFMUstate=True)
