"""Master algorithms: how the units are advanced over one communication step.

Contract (stable; new algorithms such as input extrapolation or strong coupling with
rollback are added by subclassing :class:`Algorithm` and decorating with :func:`register`,
in an extension module ``master/ext_*.py`` that :mod:`master.plugins` imports whenever a
scenario is loaded):

* ``NAME`` (and optional ``ALIASES``): the name used in the scenario's ``algorithm.name``
  and on the command line.
* ``OPTIONS``: option name -> :class:`Option` (default, doc). Unknown options are
  rejected by the scenario check with a did-you-mean.
* ``check_options(options, context) -> (normalized, problems)`` (classmethod): called
  by :mod:`master.scenario` *before any FMU is instantiated*; ``context`` is a
  :class:`master.scenario.CheckContext` (unit names in scenario order, the dependency
  order, the connections, the :class:`master.fmi.FmuInfo` of every unit).
  ``problems`` is a list of ``(key, message)`` where key is the option name
  (e.g. ``"order"``); the scenario prefixes it with ``algorithm.``. Return the options
  completed with defaults in ``normalized`` (plain Python values; they are frozen by the
  scenario).
* ``__init__(self, system, options)``: ``system`` is a prepared :class:`master.system.System`
  (instances created, initialised, outputs read into the exchange banks).
* ``initialize(self, t0, h)``: once, after initialisation and before the first step.
* ``step(self, k, t, h)``: advance every unit from ``t = t0 + k h`` to ``t + h``. On
  return the system's output banks (``system.out_real`` ...) hold every exchanged output
  at ``t + h``. Time is always computed by the caller as ``t0 + k h`` (never accumulated).
  Errors are raised as :class:`master.fmi.FmiCallError` (use ``Instance.check``).
* ``finish(self)``: release resources (e.g. saved FMU states); called on every exit path.
* ``stats(self) -> dict``: algorithm-specific numbers for the run report
  (e.g. iterations per step).

Time spent inside fmi2DoStep is measured by :meth:`master.system.System.step_unit`
(``UnitRuntime.step_ns``); time inside the exchange's
fmi2Get/Set calls by ``System.set_inputs``/``get_outputs`` (``UnitRuntime.io_ns``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Dict, List, Mapping, Sequence, Tuple

Problems = List[Tuple[str, str]]


@dataclass(frozen=True)
class Option:
    default: Any
    doc: str


REGISTRY: Dict[str, type] = {}


def register(cls: type) -> type:
    """Class decorator: make an algorithm selectable by its NAME and ALIASES."""
    for name in (cls.NAME, *cls.ALIASES):
        if name in REGISTRY and REGISTRY[name] is not cls:
            raise ValueError(f"algorithm name {name!r} already registered by {REGISTRY[name].__name__}")
        REGISTRY[name] = cls
    return cls


def canonical_names() -> List[str]:
    return sorted({cls.NAME for cls in REGISTRY.values()})


class Algorithm:
    NAME: ClassVar[str] = ""
    ALIASES: ClassVar[Tuple[str, ...]] = ()
    OPTIONS: ClassVar[Mapping[str, Option]] = {}

    def __init__(self, system, options: Mapping[str, Any]):
        self.system = system
        self.options = dict(options)

    @classmethod
    def check_options(cls, options: Mapping[str, Any], context) -> Tuple[Dict[str, Any], Problems]:
        """Default check: known option names only; fill defaults."""
        import difflib
        problems: Problems = []
        normalized = {k: o.default for k, o in cls.OPTIONS.items()}
        for key, value in options.items():
            if key not in cls.OPTIONS:
                close = difflib.get_close_matches(key, list(cls.OPTIONS), n=1)
                hint = f"; did you mean '{close[0]}'?" if close else (
                    f"; known options: {sorted(cls.OPTIONS)}" if cls.OPTIONS else "; it takes no options")
                problems.append((key, f"unknown option '{key}' of algorithm '{cls.NAME}'{hint}"))
            else:
                normalized[key] = value
        return normalized, problems

    def initialize(self, t0: float, h: float) -> None:
        pass

    def step(self, k: int, t: float, h: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def finish(self) -> None:
        pass

    def stats(self) -> Dict[str, Any]:
        return {}


@register
class Jacobi(Algorithm):
    """Fixed-step Jacobi: every unit gets the outputs of t_k, all step in parallel.

    u_k = y_k (zero-order hold); so a unit sees another's output with one step of delay
    relative to Gauss-Seidel.
    """

    NAME = "jacobi"
    ALIASES = ("parallel",)

    def step(self, k, t, h):
        self.system.gather()
        self.system.step_all_in_parallel(t, h)


@register
class GaussSeidel(Algorithm):
    """Fixed-step Gauss-Seidel: units step one after another in ``order``; each takes the
    outputs already advanced to t_{k+1} by the units before it (no delay along the order),
    and the t_k outputs of the units after it.
    """

    NAME = "gauss-seidel"
    ALIASES = ("gauss_seidel", "gs", "sequential")
    OPTIONS = {"order": Option(None, "unit names in stepping order; default: the dependency "
                                     "(topological) order of the connections, loops broken in "
                                     "scenario order")}

    @classmethod
    def check_options(cls, options, context):
        normalized, problems = super().check_options(options, context)
        order = normalized.get("order")
        if order is None:
            normalized["order"] = list(context.dependency_order)
            return normalized, problems
        if isinstance(order, str) or not isinstance(order, Sequence):
            problems.append(("order", f"must be a list of unit names, got {order!r}"))
            return normalized, problems
        import difflib
        order = [str(x) for x in order]
        for i, name in enumerate(order):
            if name not in context.units:
                close = difflib.get_close_matches(name, context.units, n=1)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                problems.append((f"order[{i}]", f"unknown unit '{name}'{hint}"))
        dupes = sorted({n for n in order if order.count(n) > 1})
        if dupes:
            problems.append(("order", f"units listed more than once: {dupes}"))
        missing = [n for n in context.units if n not in order]
        if missing:
            problems.append(("order", f"must list every unit exactly once; missing {missing}"))
        normalized["order"] = order
        return normalized, problems

    def __init__(self, system, options):
        super().__init__(system, options)
        self.ordered = [system.unit(name) for name in self.options["order"]]

    def step(self, k, t, h):
        system = self.system
        for u in self.ordered:
            system.gather_unit(u)
            system.set_inputs(u, t)
            system.step_unit(u, t, h)
            system.get_outputs(u, t + h)


# -- study algorithms (issue 5: master/extrapolation.py, master/strong_coupling.py) ---------
# imported last: they subclass Algorithm and register themselves in REGISTRY
from master import extrapolation as _extrapolation, strong_coupling as _strong_coupling  # noqa: E402,F401
