"""The Endo AM units' FMUs for the tests and the benchmarks: the FMU kit
(:mod:`fmukit.build`) with the units' catalogue (:data:`units.catalogue.CATALOGUE`).

The tests build them into a temporary folder (the ``fmu_dir`` fixture of
``tests/conftest.py``) and pass it as ``dest``; their conftest sets
:data:`default_dest` to None, so a call without ``dest`` fails instead of reaching the
checkout. The benchmarks call without ``dest`` and get the checkout's ``fmus/``, where
the scenarios' ``../fmus/`` point.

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
CHECKOUT_FMUS = PROJECT_DIR / "fmus"

# the folder of a call without dest: the checkout's fmus/ for the benchmarks; None (no
# default: dest is required) under the tests
default_dest: Optional[Path] = CHECKOUT_FMUS


def _dest(dest: Optional[Path]) -> Path:
    if dest is not None:
        return Path(dest)
    if default_dest is None:
        raise TypeError("no FMU folder given: pass dest (in the tests, the fmu_dir fixture's folder)")
    return default_dest


def catalogue(units_dir: Optional[Path] = None):
    """The units' catalogue, with its Python sources in units_dir (default: the package's)."""
    return CATALOGUE if units_dir is None else dataclasses.replace(CATALOGUE, package_dir=Path(units_dir))


def fmu_path(unit: str, dest: Optional[Path] = None) -> Path:
    return kit.fmu_path(unit, _dest(dest))


def build(units: Optional[Iterable[str]] = None, dest: Optional[Path] = None, force: bool = False,
          log=print) -> List[Path]:
    """Build the given units (default all) into dest; unless force, only the stale ones."""
    return kit.build(CATALOGUE, _dest(dest), units, force, log)


def build_unit(unit: str, dest: Path, units_dir: Optional[Path] = None) -> Path:
    return kit.build_unit(catalogue(units_dir), unit, Path(dest))


def stale_units(dest: Path, units: Optional[Iterable[str]] = None,
                units_dir: Optional[Path] = None) -> List[str]:
    return kit.stale_units(catalogue(units_dir), Path(dest), units)
