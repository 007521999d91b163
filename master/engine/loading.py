"""Scenario files by format: YAML (``.yaml``/``.yml`` and anything else) or SSP 1.0 (``.ssp``,
or an unpacked SSP folder with a SystemStructure.ssd)."""
from __future__ import annotations

from pathlib import Path

from master.engine import scenario, ssp
from master.engine.scenario import LoadOptions, Problem, Scenario, ScenarioError


def is_ssp(path: Path) -> bool:
    path = Path(path)
    return path.suffix.lower() == ".ssp" or (path.is_dir() and (path / ssp.SSD_NAME).exists())


def load(path, options: LoadOptions = LoadOptions()) -> Scenario:
    """The checked scenario of a YAML or SSP file; every problem raised as ScenarioError."""
    path = Path(path)
    if not is_ssp(path):
        return scenario.load(path, options)
    try:
        return ssp.load_ssp(path, options)
    except ScenarioError:
        raise
    except Exception as exc:  # unreadable archive etc.: a bad scenario, exit code 2
        raise ScenarioError([Problem(str(path), "", str(exc))]) from exc
