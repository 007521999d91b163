"""Shared fixtures: our units' FMUs and the test FMUs of ``tests/helpers``, built into
temporary folders (never into the checkout)."""
from __future__ import annotations

import contextlib
import fcntl
import os
import shutil

import pytest

from tests import helpers
from tests.helpers import unit_fmus


@pytest.fixture(autouse=True)
def _fmpy_logger_proxy_alive():
    """fmpy formats log messages in one process-wide C proxy (fmpy.logging.addLoggerProxy)
    that calls the Python logger of the *last* callbacks it was given; simulate_fmu(...,
    logger=...) leaves it pointing at a callback freed on return, so a later message
    through fmpy's default callbacks (FMU2Slave.instantiate() without callbacks) would
    crash the process. After each test it points at a live printing logger again."""
    yield
    import ctypes

    from fmpy import fmi2
    from fmpy.logging import addLoggerProxy

    global _LIVE_LOGGER
    if _LIVE_LOGGER is None:
        _LIVE_LOGGER = fmi2.fmi2CallbackLoggerTYPE(_print_log_message)
    callbacks = fmi2.fmi2CallbackFunctions()  # fresh: the proxy ignores one it already wraps
    callbacks.logger = _LIVE_LOGGER
    addLoggerProxy(ctypes.byref(callbacks))


def _print_log_message(env, instance, status, category, message):
    from fmpy.fmi1 import printLogMessage

    printLogMessage(env, instance, status, category, message)


_LIVE_LOGGER = None  # the ctypes callback the proxy calls between tests (kept alive here)

unit_fmus.default_dest = None  # every test names its FMU folder (the fmu_dir fixture's)


@pytest.fixture(scope="session")
def shared_tmp(tmp_path_factory):
    """Factory shared_tmp(name): a context manager that holds an exclusive file lock and
    yields the folder <name> of this session, one folder for all xdist workers (under
    the session's base temporary folder; the workers' own are popen-gwN inside it). What
    one worker makes there inside the lock, the others find made."""
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent

    @contextlib.contextmanager
    def locked(name: str):
        with open(root / f"{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            folder = root / name
            folder.mkdir(exist_ok=True)
            yield folder

    return locked


@pytest.fixture(scope="session")
def fmu_dir(shared_tmp):
    """A temporary folder with every unit's FMU built from the current sources, built once
    for the session by the first worker to take the lock (the others find them up to date).
    The checkout's fmus/ are copied in first: the kit rebuilds every one whose sources'
    hash differs from the one it holds, so only the stale ones are built again.
    Pass it as RunRequest(..., fmu_dir=...) or --fmu-dir to run the checkout's scenarios
    (whose units say ../fmus/x.fmu) on these FMUs."""
    with shared_tmp("unit_fmus") as folder:
        if not any(folder.glob("*.fmu")):
            for fmu in unit_fmus.CHECKOUT_FMUS.glob("*.fmu"):
                shutil.copy2(fmu, folder / fmu.name)
        unit_fmus.build(dest=folder, log=lambda *_: None)
    return folder


class OpenedFmu:
    """A raw fmpy FMU2Slave in initialization mode, with its value references by name."""

    def __init__(self, path, name):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        from master.engine import fmi as mfmi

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


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory):
    """Folder with the engine's test FMUs: ramp, latch (pythonfmu), integrator,
    integrator_mm, integrator_degC, integrator_K, counter (C); see tests/helpers."""
    return helpers.build_engine_fmus(tmp_path_factory.mktemp("engine_fmus"))


@pytest.fixture(scope="session")
def study_fmus(tmp_path_factory):
    """name -> path of mass.fmu and mass_nostate.fmu (the two-mass test problem)."""
    return helpers.build_study_fmus(tmp_path_factory.mktemp("study_fmus"))
