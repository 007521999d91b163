"""What a run did: its status, why it ended short (a frozen :class:`Failure`), its numbers.

Three words that sound alike stay apart:

* :attr:`RunStatus.UNIT_ENDED` (report status ``terminated``): a unit asked to end the
  run (FMI 3.0 terminateSimulation, fmi2Discard with fmi2Terminated); not an error;
* :attr:`RunResult.terminate_called`: the units that were given fmi2Terminate /
  fmi3Terminate at the end of the run (report key ``terminated_units``);
* stopped by SIGTERM: status ``interrupted`` with the failure's ``signal`` ``SIGTERM``
  (the command line's exit code 143).

:meth:`Failure.to_report` is the one serialiser of the report's ``error`` entry.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field, replace
from typing import Any, Dict, List, Optional, Sequence, Tuple

from master.engine.fmi import FmiCallError
from master.engine.fmi.errors import STATUS_NAMES, FmiValueError
from master.engine.scenario import Scenario


class RunStatus(enum.StrEnum):
    """How a run ended (the report's ``status``; a str, so it compares with and is written
    as its value)."""

    OK = "ok"
    ERROR = "error"
    INTERRUPTED = "interrupted"
    #: a unit asked to end the run: results up to that point, not an error
    UNIT_ENDED = "terminated"


class FailureKind(enum.StrEnum):
    """Why a run ended before its stop time (the report's ``error.kind``)."""

    FMI = "fmi"                              # an FMI function returned Discard, Error or Fatal
    NON_FINITE = "non_finite"                # an exchanged or recorded output became NaN or inf
    TERMINATE_REQUEST = "terminate_request"  # a unit asked to end the run (status terminated)
    INTERRUPTED = "interrupted"              # a stop signal between two steps
    ABORTED = "aborted"                      # a second stop signal inside an FMU call
    ALGORITHM = "algorithm"                  # the algorithm cannot advance (no convergence ...)
    LOADING = "loading"                      # an FMU could not be loaded
    VALUE_RANGE = "value_range"              # a value does not fit the FMU's type (Int8 300, Float32 1e39)
    OUTPUT = "output"                        # the results could not be written (disk full ...)
    SHUTDOWN = "shutdown"                    # fmi2Terminate / fmi3Terminate failed after a good run
    PROCESS = "process"                      # the stepping process died or was killed (a supervised run)


@dataclass(frozen=True)
class Failure:
    """Why a run ended short. ``status``: the FMI status name (Discard, Error, Fatal);
    ``variable``: the first non-finite output, ``variables`` every one ('unit.variable');
    ``errors``: the failure of each unit of a phase in which several failed."""

    kind: FailureKind
    message: str
    phase: Optional[str] = None
    unit: Optional[str] = None
    function: Optional[str] = None
    status: Optional[str] = None
    time: Optional[float] = None
    variable: Optional[str] = None
    variables: Tuple[str, ...] = ()
    log_messages: Optional[Tuple[str, ...]] = None
    errors: Tuple["Failure", ...] = ()
    signal: Optional[str] = None
    last_successful_time: Optional[float] = None
    algorithm: Optional[str] = None

    def but(self, **changes) -> "Failure":
        """A copy with ``changes`` (the record itself is frozen)."""
        return replace(self, **changes)

    def to_report(self) -> Dict[str, Any]:
        """The report's ``error`` entry: the fields that are set; ``non_finite`` lists the
        non-finite outputs, ``aborted`` is true for a run ended inside an FMU call, and an
        FMI call's record always has its ``time`` and ``log_messages``."""
        out: Dict[str, Any] = {"kind": str(self.kind), "message": self.message}
        for key in ("phase", "unit", "variable", "function", "status", "time", "last_successful_time",
                    "algorithm", "signal"):
            value = getattr(self, key)
            if value is not None or (key == "time" and self.function is not None):
                out[key] = value
        if self.log_messages is not None:
            out["log_messages"] = list(self.log_messages)
        if self.variables:
            out["non_finite"] = list(self.variables)
        if self.errors:
            out["errors"] = [e.to_report() for e in self.errors]
        if self.kind is FailureKind.ABORTED:
            out["aborted"] = True
        return out


class RunError(Exception):
    """One or more FMI failures of one phase; ``errors`` holds the :class:`FmiCallError`
    (or another FmiError)."""

    def __init__(self, phase: str, errors: Sequence[Exception]):
        self.phase = phase
        self.errors = list(errors)
        super().__init__(f"{phase} failed: " + "; ".join(str(e) for e in self.errors))


class NonFiniteOutput(Exception):
    """An exchanged or recorded output became NaN or inf; ``failure`` is its record."""

    def __init__(self, failure: Failure):
        self.failure = failure
        super().__init__(failure.message)


def non_finite_failure(bad: Sequence[Tuple[str, str, float]], t: float, what: str, kept: str) -> Failure:
    """The record of the non-finite outputs ``bad`` [(unit, variable, value)] found at t
    (the first one named); ``what``: which outputs were screened ("exchanged outputs",
    "recorded outputs"); ``kept``: where the results end."""
    unit, var, value = bad[0]
    more = f" ({len(bad)} {what} in all)" if len(bad) > 1 else ""
    return Failure(FailureKind.NON_FINITE,
                   f"unit '{unit}': output '{var}' is {value} at t = {t:.9g} s{more}; results are kept to {kept} "
                   "(set allow_non_finite: true in the scenario to record it)",
                   "stepping", unit, time=t, variable=var, variables=tuple(f"{a}.{b}" for a, b, _ in bad))


def output_failure(exc: Exception, kept: str, t: Optional[float] = None, phase: str = "stepping") -> Failure:
    """The record of results that could not be written (disk full, file size limit)."""
    return Failure(FailureKind.OUTPUT, f"{exc}; {kept}", phase, time=t)


def call_failure(exc: FmiCallError, phase: Optional[str] = None) -> Failure:
    """The record of one failed FMI call."""
    status = STATUS_NAMES[exc.status] if 0 <= exc.status < 6 else str(exc.status)
    return Failure(FailureKind.FMI, str(exc), phase, exc.unit, exc.function, status, exc.time,
                   log_messages=tuple(exc.log_messages))


def failure_of(exc: Exception) -> Failure:
    """The record of an FMI failure: a gathered phase (:class:`RunError`), one call
    during stepping, or an FMU that could not be loaded."""
    if isinstance(exc, RunError):
        each = tuple(call_failure(e) if isinstance(e, FmiCallError) else
                     Failure(FailureKind.VALUE_RANGE if isinstance(e, FmiValueError) else FailureKind.FMI, str(e))
                     for e in exc.errors)
        if len(exc.errors) == 1 and isinstance(exc.errors[0], (FmiCallError, FmiValueError)):
            return each[0].but(message=str(exc), phase=exc.phase, errors=each)
        return Failure(FailureKind.FMI, str(exc), exc.phase, errors=each)
    if isinstance(exc, FmiCallError):
        return call_failure(exc, "stepping")
    if isinstance(exc, FmiValueError):
        return Failure(FailureKind.VALUE_RANGE, str(exc), "stepping")
    return Failure(FailureKind.LOADING, str(exc), "loading")


@dataclass
class RunResult:
    """What a run did: ``status`` and, unless ok, ``failure``; the measured numbers."""

    scenario: Scenario
    status: RunStatus = RunStatus.OK
    steps_taken: int = 0
    time_reached: float = 0.0
    wall_time: float = 0.0
    init_time: float = 0.0
    stepping_time: float = 0.0   # wall time of the stepping loop alone [s]
    dostep_ns: Dict[str, int] = field(default_factory=dict)
    io_ns: Dict[str, int] = field(default_factory=dict)   # inside fmi2Get/Set of the exchange
    failure: Optional[Failure] = None
    warnings: List[str] = field(default_factory=list)
    algorithm_stats: Dict[str, Any] = field(default_factory=dict)
    fmu_warnings: Dict[str, int] = field(default_factory=dict)
    init_sweeps: Dict[str, int] = field(default_factory=dict)
    terminate_called: List[str] = field(default_factory=list)   # units given fmi2Terminate
    discarded_steps: List[dict] = field(default_factory=list)   # steps repeated in halves
    loop: str = "python"      # the stepping loop that ran: "compiled" (master.engine.core) or "python"
    loop_reason: str = ""     # why that one

    def end(self, status: RunStatus, failure: Optional[Failure]) -> None:
        self.status, self.failure = status, failure

    @property
    def non_finite(self) -> bool:
        """The run stopped at a non-finite exchanged output (the engine's screening)."""
        return self.failure is not None and self.failure.kind is FailureKind.NON_FINITE

    @property
    def message(self) -> str:
        """The failure's message, or the status when there is none."""
        return self.failure.message if self.failure is not None else str(self.status)

    @property
    def realtime_factor(self) -> Optional[float]:
        """Simulated time over the wall time of the stepping loop (None before any step)."""
        if self.stepping_time <= 0:
            return None
        return (self.time_reached - self.scenario.start) / self.stepping_time
