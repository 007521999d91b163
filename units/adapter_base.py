"""The base class of the Endo AM adapters (``units/*_fmu.py``): the kit's
:class:`fmukit.slave.UnitSlave` with the DefaultExperiment of the paper.

The paper's communication step [s] and the stop of its cases [s] (the default raster
takes 111.08 s, its 3 s dwell included), so a tool's plain "run" of one of our FMUs
covers what a paper case covers; the C twins take it from their Python unit's model
description.
"""
from pythonfmu import DefaultExperiment

from fmukit.slave import UnitSlave

DEFAULT_START = 0.0
DEFAULT_STEP = 1e-3
DEFAULT_STOP = 112.0


class EndoAmUnit(UnitSlave):
    """An Endo AM unit's adapter (subclass it; see :class:`fmukit.slave.UnitSlave`)."""

    default_experiment = DefaultExperiment(start_time=DEFAULT_START, stop_time=DEFAULT_STOP, step_size=DEFAULT_STEP)
