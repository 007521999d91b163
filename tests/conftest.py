"""Shared fixtures: the FMUs are (re)built from units/ before any test uses them."""
from __future__ import annotations

import pytest

from units import build


@pytest.fixture(scope="session")
def fmu_dir():
    """fmus/ with every unit's FMU built from the current sources (stale ones rebuilt)."""
    build.build(log=lambda *_: None)
    return build.FMU_DIR
