"""The contract of a master algorithm: how the units are advanced over one communication step.

A new algorithm subclasses :class:`Algorithm` in its own module of this package (importing
only this module and the pure maths beside it) and is listed in the registry of
``master/engine/algorithms/__init__.py``. Contract:

* ``NAME`` (and optional ``ALIASES``): the name used in the scenario's ``algorithm.name``
  and on the command line.
* ``OPTIONS``: option name -> :class:`Option` (default, doc). Unknown options are
  rejected by the scenario check with a did-you-mean.
* ``NEEDS``: what the algorithm needs from the units, as :class:`Need` entries (saving
  and restoring FMU states, a variable communication step); the scenario check reads
  them and names every unit that lacks one, before anything is instantiated.
* ``ANY_STEP``: step() may be called with any h and again from a restored state.
* ``check_options(options, context) -> (normalized, problems)`` (classmethod): called
  by the scenario check *before any FMU is instantiated*; ``context`` is a
  :class:`master.engine.scenario.CheckContext` (unit names in scenario order, the dependency
  order, the connections, the :class:`master.engine.fmi.FmuInfo` of every unit).
  ``problems`` is a list of ``(key, message)`` where key is the option name
  (e.g. ``"order"``); the scenario prefixes it with ``algorithm.``. Return the options
  completed with defaults in ``normalized`` (plain Python values; they are frozen by the
  scenario).
* ``__init__(self, system, options)``: ``system`` is a prepared :class:`master.engine.system.System`
  (instances created, initialised, outputs read into the exchange banks).
* ``initialize(self, t0, h)``: once, after initialisation and before the first step.
* ``step(self, k, t, h)``: advance every unit from ``t = t0 + k h`` to ``t + h``. On
  return the system's output banks (``system.out_real`` ...) hold every exchanged output
  at ``t + h``. Time is always computed by the caller as ``t0 + k h`` (never accumulated).
  Errors are raised as :class:`master.engine.fmi.FmiCallError` (use ``Instance.check``).
* ``finish(self)``: release resources (e.g. saved FMU states); called on every exit path.
* ``stats(self) -> dict``: algorithm-specific numbers for the run report
  (e.g. iterations per step).

Time spent inside fmi2DoStep is measured by :meth:`master.engine.system.System.step_unit`
(``UnitRuntime.step_ns``); time inside the exchange's
fmi2Get/Set calls by ``System.set_inputs``/``get_outputs`` (``UnitRuntime.io_ns``).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from enum import Enum
from typing import Any, Callable, ClassVar, Dict, List, Mapping, Optional, Sequence, Tuple

from master.engine.patterns import hint as _hint, select

Problems = List[Tuple[str, str]]


class UnitEnded(Exception):
    """A unit completed a step asking to end the run (FMI 3.0 terminateSimulation).
    ``time``: where it ended, when that lies inside a communication step (an algorithm's
    sub-step); None when it is the communication point just completed."""

    def __init__(self, time: Optional[float] = None):
        self.time = time
        super().__init__("a unit asked to end the run" + ("" if time is None else f" at t = {time:.9g} s"))


class AlgorithmError(RuntimeError):
    """An algorithm cannot advance the system (no convergence, step size underflow): the
    run stops with status error and the message, its results kept."""


@dataclass(frozen=True)
class Option:
    default: Any
    doc: str


class Capability(Enum):
    """A capability flag of the CoSimulation element: (flag, FmuInfo attribute, what the
    one who needs it does with it)."""

    STATE = ("canGetAndSetFMUstate", "can_get_set_state", "repeats steps from a saved state")
    VARIABLE_STEP = ("canHandleVariableCommunicationStepSize", "variable_step", "varies the communication step")

    def __init__(self, flag: str, attribute: str, use: str):
        self.flag, self.attribute, self.use = flag, attribute, use


@dataclass(frozen=True)
class Need:
    """A capability needed of every unit (``units="all"``) or of the units with a
    connected input (``units="fed"``: the ones an iteration repeats)."""

    capability: Capability
    units: str = "all"

    def units_of(self, names: Sequence[str], connections) -> List[str]:
        """The names among ``names`` this need applies to (scenario connections)."""
        if self.units == "all":
            return list(names)
        fed = {c.dst_unit for c in connections}
        return [n for n in names if n in fed]


def unmet_needs(who: str, needs: Sequence[Need], context) -> List[Tuple[str, str]]:
    """(unit, message) for every unit that lacks a capability ``who`` needs; one wording
    for every algorithm and option: "<who> repeats steps from a saved state, but unit
    'u' (u.fmu) declares canGetAndSetFMUstate=false"."""
    found = []
    for need in needs:
        cap = need.capability
        for name in need.units_of(context.units, context.connections):
            info = context.infos.get(name)
            if info is None or getattr(info, cap.attribute):
                continue
            found.append((name, f"{who} {cap.use}, but unit '{name}' ({info.path.name}) declares {cap.flag}=false"))
    return found


class Algorithm:
    NAME: ClassVar[str] = ""
    ALIASES: ClassVar[Tuple[str, ...]] = ()
    OPTIONS: ClassVar[Mapping[str, Option]] = {}
    #: step() may be called with any h, and again from a restored state (no history kept
    #: across steps): the master may then split a discarded step into smaller ones
    ANY_STEP: ClassVar[bool] = False
    #: what the units must offer (read by the scenario check)
    NEEDS: ClassVar[Tuple[Need, ...]] = ()

    def __init__(self, system, options: Mapping[str, Any]):
        self.system = system
        self.options = dict(options)

    @classmethod
    def check_options(cls, options: Mapping[str, Any], context) -> Tuple[Dict[str, Any], Problems]:
        """Default check: known option names only; fill defaults."""
        return known_options(cls, options)

    def initialize(self, t0: float, h: float) -> None:
        pass

    def step(self, k: int, t: float, h: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def finish(self) -> None:
        pass

    def stats(self) -> Dict[str, Any]:
        return {}


# --------------------------------------------------------------------------- option checks
def known_options(cls, options: Mapping[str, Any]) -> Tuple[Dict[str, Any], Problems]:
    """The options completed with cls.OPTIONS defaults; unknown names are problems."""
    problems: Problems = []
    normalized = {k: o.default for k, o in cls.OPTIONS.items()}
    for key, value in options.items():
        if key not in cls.OPTIONS:
            hint = _hint(key, cls.OPTIONS) or (
                f"; known options: {sorted(cls.OPTIONS)}" if cls.OPTIONS else "; it takes no options")
            problems.append((key, f"unknown option '{key}' of algorithm '{cls.NAME}'{hint}"))
        else:
            normalized[key] = value
    return normalized, problems


def check_order(order, context) -> Tuple[List[str], Problems]:
    """A Gauss-Seidel stepping order: None means the dependency order; otherwise every
    unit exactly once. Returns (order, problems keyed by the option name 'order')."""
    if order is None:
        return list(context.dependency_order), []
    if isinstance(order, str) or not isinstance(order, Sequence):
        return [], [("order", f"must be a list of unit names, got {order!r}")]
    problems: Problems = []
    order = [str(x) for x in order]
    for i, name in enumerate(order):
        if name not in context.units:
            problems.append((f"order[{i}]", f"unknown unit '{name}'{_hint(name, context.units)}"))
    dupes = sorted({n for n in order if order.count(n) > 1})
    if dupes:
        problems.append(("order", f"units listed more than once: {dupes}"))
    missing = [n for n in context.units if n not in order]
    if missing:
        problems.append(("order", f"must list every unit exactly once; missing {missing}"))
    return order, problems


def connection_overrides(per, context_connections, allowed_keys: Sequence[str],
                         check_entry: Callable[[str, dict], Problems]) -> Tuple[dict, Problems]:
    """Validate per-connection overrides {pattern: {...}} keyed by the input 'unit.variable'
    (globs allowed); returns (clean, problems)."""
    if not isinstance(per, dict):
        return {}, [("connections", f"must be a mapping 'unit.variable' -> options, got {per!r}")]
    problems: Problems = []
    reals = sorted({f"{c.dst_unit}.{c.dst_var}" for c in context_connections if c.type == "Real"})
    clean = {}
    for target, entry in per.items():
        target = str(target)
        key = f"connections.{target}"
        if not select(target, reals):
            problems.append((key, f"'{target}' matches no connected Real input{_hint(target, reals)}"))
            continue
        if not isinstance(entry, dict) or not entry or not set(entry) <= set(allowed_keys):
            problems.append((key, f"must be a mapping with keys {', '.join(allowed_keys)}; got {entry!r}"))
            continue
        problems += check_entry(key + ".", entry)
        clean[target] = dict(entry)
    return clean, problems


def per_connection(system, options, names):
    """For every Real input-bank entry, the option values after the per-connection overrides."""
    reals = [s for s in system.connections if s.kind == "real"]
    n = len(reals)
    values = {name: [options[name]] * n for name in names}
    targets = [f"{s.connection.dst_unit}.{s.connection.dst_var}" for s in reals]
    for pattern, entry in options["connections"].items():  # later keys win
        chosen = set(select(pattern, targets))
        for slot, target in zip(reals, targets):
            if target in chosen:
                for name, value in entry.items():
                    values[name][slot.dst] = value
    return n, values


def renamed_option(options: Mapping[str, Any], old: str, new: str, values: Mapping[str, str],
                   where: str) -> Dict[str, Any]:
    """options with a deprecated spelling replaced: key ``old`` becomes ``new`` and each old
    value its ``values`` entry, with a DeprecationWarning that names the new spelling."""
    out = dict(options)
    if old in out:
        value = out.pop(old)
        mapped = values.get(value, value) if isinstance(value, str) else value
        also = f" ({old}: {value} is {new}: {mapped})" if mapped != value else ""
        warnings.warn(f"{where}: option '{old}' is deprecated; use '{new}'{also}", DeprecationWarning, stacklevel=3)
        out.setdefault(new, mapped)
    value = out.get(new)
    if isinstance(value, str) and value in values:
        warnings.warn(f"{where}: {new}: {value} is deprecated; use {new}: {values[value]}", DeprecationWarning,
                      stacklevel=3)
        out[new] = values[value]
    return out
