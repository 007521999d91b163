"""The Endo AM units' FMUs for the tests and the benchmarks: the FMU kit
(:mod:`fmukit.build`) with the units' catalogue (:data:`units.catalogue.CATALOGUE`),
by default in the checkout's ``fmus/`` (where the scenarios' ``../fmus/`` point).

``units_dir`` builds from a copy of the ``units`` sources elsewhere (the adapters'
PORTS still come from the imported package).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Iterable, List, Optional

from fmukit import build as kit
from fmukit.pack import HASH_MEMBER  # noqa: F401 - re-exported for the tests
from units.catalogue import ADAPTERS, CATALOGUE, TWINS  # noqa: F401 - re-exported for the tests

PROJECT_DIR = Path(__file__).resolve().parents[2]
FMU_DIR = PROJECT_DIR / "fmus"


def catalogue(units_dir: Optional[Path] = None):
    """The units' catalogue, with its Python sources in units_dir (default: the package's)."""
    return CATALOGUE if units_dir is None else dataclasses.replace(CATALOGUE, package_dir=Path(units_dir))


def fmu_path(unit: str, dest: Path = FMU_DIR) -> Path:
    return kit.fmu_path(unit, dest)


def build(units: Optional[Iterable[str]] = None, dest: Path = FMU_DIR, force: bool = False,
          log=print) -> List[Path]:
    """Build the given units (default all) into dest; unless force, only the stale ones."""
    return kit.build(CATALOGUE, dest, units, force, log)


def build_unit(unit: str, dest: Path = FMU_DIR, units_dir: Optional[Path] = None) -> Path:
    return kit.build_unit(catalogue(units_dir), unit, dest)


def stale_units(dest: Path = FMU_DIR, units: Optional[Iterable[str]] = None,
                units_dir: Optional[Path] = None) -> List[str]:
    return kit.stale_units(catalogue(units_dir), dest, units)
