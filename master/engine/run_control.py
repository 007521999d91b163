"""What steers a run from outside the algorithms' arithmetic, in one object the execution
owns and hands to the :class:`master.engine.system.System`:

* the stop request: the stop signals received (Ctrl-C, SIGTERM); the stepping loop and
  algorithms with long inner loops look at it between steps;
* the terminate requests: the units that completed a step asking to end the run (FMI 3.0
  terminateSimulation); a rolled-back step takes its units' requests back;
* the rollback permission: the units a step may be repeated for from a saved state
  (``on_discard: retry`` or an algorithm's declared need), so their doStep is not told
  ``noSetFMUStatePriorToCurrentPoint``.
"""
from __future__ import annotations

import ctypes
from typing import FrozenSet, Iterable, List


class RunControl:
    """The stop request, the units' terminate requests and the rollback permission of one run."""

    def __init__(self, rollback_units: Iterable[str] = ()):
        #: the signals received, in order (read in the hot loop as a plain list)
        self.stop_signals: List[int] = []
        #: units that completed a step asking to end the run, in order
        self.terminate_requests: List[str] = []
        #: units whose steps may be repeated from a saved state
        self.rollback_units: FrozenSet[str] = frozenset(rollback_units)
        #: non-zero once a stop signal arrived: the compiled core looks at it after every step
        self.stop_flag = ctypes.c_int32(0)

    # -- stop request ------------------------------------------------------------------
    def request_stop(self, signum: int) -> None:
        self.stop_signals.append(signum)
        self.stop_flag.value = 1

    def flag_stop(self) -> None:
        """A stop signal arrived while the main thread may be inside C (called from the
        abort watch's thread): the compiled core ends its block after the step in
        progress, and the signal's handler then stops the run there."""
        self.stop_flag.value = 1

    @property
    def stop_requested(self) -> bool:
        return bool(self.stop_signals)

    # -- terminate requests --------------------------------------------------------------
    def request_terminate(self, unit: str) -> None:
        self.terminate_requests.append(unit)

    def withdraw_terminate_requests(self, units: Iterable[str]) -> None:
        """The requests of ``units`` taken back (their step was rolled back)."""
        if self.terminate_requests:
            gone = set(units)
            self.terminate_requests[:] = [u for u in self.terminate_requests if u not in gone]

    # -- rollback permission -------------------------------------------------------------
    def may_roll_back(self, unit: str) -> bool:
        return unit in self.rollback_units
