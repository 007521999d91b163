"""Test-only FMUs of the coupling step-size study (two masses, see :mod:`two_mass`).

:func:`build_study_fmus` builds, into a folder:

* ``mass.fmu``: one mass, with state save/restore (canGetAndSetFMUstate true);
* ``mass_nostate.fmu``: the same model built WITHOUT state handling, which the master
  must refuse for strong coupling.
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict

HERE = Path(__file__).resolve().parent
UNITS_DIR = HERE.parents[1] / "units"


def _build(dest: Path, name: str, **options) -> Path:
    from units.build import package_fmu
    import mass_fmu  # noqa: F401  (importable once HERE is on sys.path, see below)

    return package_fmu(HERE / "mass_fmu.py", mass_fmu.Mass.PORTS, Path(dest) / f"{name}.fmu",
                       project_files=[UNITS_DIR, HERE / "two_mass.py"], **options)


def build_study_fmus(dest) -> Dict[str, Path]:
    """Build mass.fmu and mass_nostate.fmu into dest; returns name -> path."""
    import sys
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    return {
        "mass": _build(dest, "mass", canGetAndSetFMUstate=True, canSerializeFMUstate=True),
        "mass_nostate": _build(dest, "mass_nostate", canGetAndSetFMUstate=False,
                               canSerializeFMUstate=False),
    }
