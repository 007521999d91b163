"""The checked scenario as frozen objects, the problems found while checking it, and the
options the check applies (the loader's, from a run request)."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence, Tuple

from master.engine.algorithms import REGISTRY
from master.engine.fmi import FmuInfo

#: relative tolerance when checking that (stop - start) / step is a whole number of steps
STEP_RTOL = 1e-9


@dataclass(frozen=True)
class Problem:
    source: str
    key: str
    message: str

    def __str__(self) -> str:
        return f"{self.source}: {self.key}: {self.message}" if self.key else f"{self.source}: {self.message}"


class ScenarioError(Exception):
    """All problems found in a scenario, reported together."""

    def __init__(self, problems: Sequence[Problem], warnings: Sequence[Problem] = ()):
        self.problems = list(problems)
        self.warnings = list(warnings)
        lines = [f"{len(self.problems)} problem(s) in scenario:"] + [f"  - {p}" for p in self.problems]
        super().__init__("\n".join(lines))


@dataclass(frozen=True)
class UnitSpec:
    """One unit: its name in the scenario, its FMU file, overrides (FMU units, i.e. SI), and
    the solver tolerance it is given (None: none) with where it comes from: 'unit'
    (``units.<name>.tolerance``), 'scenario' (top-level ``tolerance``) or 'fmu' (its
    DefaultExperiment). A table unit (:mod:`master.engine.tables`): ``fmu`` is its table
    file and ``table`` its options (interpolation, extrapolate, units, matrix); None for
    an FMU. ``process``: 'same' (the FMU is loaded into the stepping process) or
    'separate' (a host process of its own, :mod:`master.engine.separate`). ``atol``,
    ``solver``: a model-exchange unit's integrator options (``units.<name>.atol``, top-level
    ``atol``; the same for ``solver``)."""

    name: str
    fmu: Path
    parameters: Mapping[str, Any]
    start: Mapping[str, Any]
    tolerance: Optional[float] = None
    tolerance_from: Optional[str] = None
    table: Optional[Mapping[str, Any]] = None
    process: str = "same"
    #: a model-exchange unit: the absolute tolerance of the master's integrator (times each
    #: state's nominal; None: the relative tolerance) and its solver (None: cvode)
    atol: Optional[float] = None
    solver: Optional[str] = None


@dataclass(frozen=True)
class Connection:
    """``src_unit.src_var -> dst_unit.dst_var``; the input receives ``scale * y + offset``:
    the unit conversion (unless ``unit_conversion`` is off) followed by the connection's
    own linear ``transform`` (factor, offset), composed."""

    src_unit: str
    src_var: str
    dst_unit: str
    dst_var: str
    type: str
    scale: float = 1.0
    offset: float = 0.0
    key: str = ""
    transform: Tuple[float, float] = (1.0, 0.0)
    unit_conversion: bool = True

    @property
    def converts(self) -> bool:
        return self.scale != 1.0 or self.offset != 0.0

    def __str__(self) -> str:
        return f"{self.src_unit}.{self.src_var} -> {self.dst_unit}.{self.dst_var}"


@dataclass(frozen=True)
class AlgorithmSpec:
    name: str
    options: Mapping[str, Any]
    cls: type = field(default=None, compare=False, repr=False)  # the class that runs it


@dataclass(frozen=True)
class Recording:
    variables: Tuple[Tuple[str, str], ...]   # (unit, variable) in column order
    interval: int                            # record every `interval` communication steps


@dataclass(frozen=True)
class Scenario:
    source: Path
    name: str
    description: str
    units: Tuple[UnitSpec, ...]
    connections: Tuple[Connection, ...]
    algorithm: AlgorithmSpec
    start: float
    stop: float
    step: float
    n_steps: int
    recording: Recording
    output: Path
    plots: Tuple[str, ...]
    warnings: Tuple[str, ...] = ()
    infos: Mapping[str, FmuInfo] = field(default_factory=dict, compare=False, repr=False)
    #: record NaN and inf outputs instead of stopping the run at the first one
    allow_non_finite: bool = False
    #: after fmi2Discard from a unit that does not ask to terminate: "stop" the run, or
    #: "retry" the step from the saved system state in halves (at most MAX_HALVINGS times)
    on_discard: str = "stop"
    #: groups of model-exchange units integrated together (unit names; master.engine.me_group)
    model_exchange_groups: Tuple[Tuple[str, ...], ...] = ()
    #: each group's own (atol, solver) (None: its members')
    model_exchange_group_options: Tuple[tuple, ...] = ()
    #: the stepping loop: "compiled" (the compiled core where it can run the scenario, see
    #: master.engine.core) or "python"
    loop: str = "compiled"

    def time(self, k: int) -> float:
        """Communication point k: t0 + k h (never accumulated)."""
        return self.start + k * self.step

    def unit(self, name: str) -> UnitSpec:
        for u in self.units:
            if u.name == name:
                return u
        raise KeyError(name)


@dataclass(frozen=True)
class CheckContext:
    """What an algorithm's check_options sees (before any instantiation)."""

    units: Tuple[str, ...]
    dependency_order: Tuple[str, ...]
    connections: Tuple[Connection, ...]
    infos: Mapping[str, FmuInfo]
    #: the communication step [s] (None where it is not known)
    step: Optional[float] = None




@dataclass(frozen=True)
class LoadOptions:
    """What a caller overrides in a scenario file, and what it is checked against.

    step, stop, start [s] (parameter and start values are a run request's, applied by the
    loader, :mod:`master.engine.loading`); output: the output folder, relative to the
    current directory; algorithm (a registered name) and algorithm_options replace the
    file's; algorithms: the registry names are looked up in; figures: the figure names
    ``plots:`` may list (None: not checked here);
    strict: an SSP archive that breaks the SSP 1.0 schemas is refused (else warned about).
    """

    step: Optional[float] = None
    stop: Optional[float] = None
    start: Optional[float] = None
    output: Optional[os.PathLike] = None
    algorithm: Optional[str] = None
    algorithm_options: Optional[Mapping[str, Any]] = None
    algorithms: Mapping[str, type] = field(default_factory=lambda: REGISTRY)
    figures: Optional[Sequence[str]] = None
    strict: bool = False
