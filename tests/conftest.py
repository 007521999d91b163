"""Shared fixtures: the FMUs are (re)built from units/ before any test uses them."""
from __future__ import annotations

import pytest

from units import build


@pytest.fixture(scope="session")
def fmu_dir():
    """fmus/ with every unit's FMU built from the current sources (stale ones rebuilt)."""
    build.build(log=lambda *_: None)
    return build.FMU_DIR


class OpenedFmu:
    """A raw fmpy FMU2Slave in initialization mode, with its value references by name."""

    def __init__(self, path, name):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        from master import fmi as mfmi

        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=mfmi.extracted(path),
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()

    def refs(self, *names):
        return [self.vr[n] for n in names]


@pytest.fixture
def open_fmu():
    """Factory open_fmu(path, name) -> OpenedFmu, in initialization mode (the test sets
    parameters, then calls slave.exitInitializationMode()); freed after the test."""
    opened = []

    def factory(path, name):
        opened.append(OpenedFmu(path, name))
        return opened[-1]

    yield factory
    for fmu in opened:
        fmu.slave.freeInstance()
