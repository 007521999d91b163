"""The base class of a pythonfmu adapter and its variable declarations (:class:`Port`).

An adapter declares its interface as a tuple of :class:`Port` (name, causality, SI unit,
description, start) and implements two hooks:

* ``initialize(self)``: called at fmi2ExitInitializationMode, after parameters and start
  values have been set, and in initialization mode before a get that follows a set;
  builds the physics object from parameters and inputs and computes the first outputs
  (so it must depend on parameters, start values and inputs only: idempotent). A bad
  parameter or start value raises ``ValueError`` naming it: at
  fmi2ExitInitializationMode (where the values are final) the message is logged as an
  fmi2Error and the call returns fmi2Error (the Python-host shim turns the logged error into
  the status, ``fmukit/c/python_shim.c``); in a get in initialization mode the
  outputs keep their values and the error waits for fmi2ExitInitializationMode.
* ``advance(self, t, h)``: called by fmi2DoStep; integrates the physics from t to t + h
  and copies outputs into the output attributes.

(A model written in C has the same two hooks, ``cfmu_initialize`` and ``cfmu_advance``:
``fmukit/c/cfmu.h``.)

The base class states no DefaultExperiment: an adapter (or a base class of its project)
sets pythonfmu's ``default_experiment`` itself.

Everything else (variable registration, FMU state save/restore of the *whole* instance,
pickle serialisation) lives here, so adapters only copy values in and out.

The unit strings of the ports are written into modelDescription.xml by
:mod:`fmukit.model_description` (pythonfmu itself writes no units) with the SI base
exponents of :data:`UNIT_BASE`; a port whose unit is not in that table declares its
exponents itself (``Port.unit_base``).
"""
from __future__ import annotations

import copy
import pickle
from dataclasses import dataclass, field
from typing import Any, ClassVar, Dict, Mapping, Optional, Tuple

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, Integer, Boolean, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

#: SI base-unit exponents of the unit strings a Port may use without declaring them (FMI 2.0
#: BaseUnit attributes: kg, m, s, A, K, mol, cd, rad). "1" is dimensionless.
UNIT_BASE: Dict[str, Dict[str, int]] = {
    "1": {},
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m2": {"m": 2},
    "m3": {"m": 3},
    "m3/s": {"m": 3, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Pa.s/m3": {"kg": 1, "m": -4, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "1/s": {"s": -1},
}
#: the FMI 2.0 BaseUnit exponent attributes
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
    "local": Fmi2Causality.local,
}
_VARIABLE_CLASS = {float: Real, int: Integer, bool: Boolean, str: String}


@dataclass(frozen=True)
class Port:
    """One FMI variable of an adapter.

    name: FMI name (also the adapter attribute). causality: parameter | input | output |
    local. unit: key of :data:`UNIT_BASE` ("1" dimensionless; ignored for non-Real), or
    any unit string whose SI base exponents are given as unit_base (for example
    ``{"kg": 1, "s": -2}`` for "N/m"); the build writes them into the FMU's
    UnitDefinitions. start: start value; its Python type picks the FMI type (float Real,
    int Integer, bool Boolean, str String).
    """

    name: str
    causality: str
    unit: str
    description: str
    start: Any = 0.0
    unit_base: Optional[Mapping[str, int]] = field(default=None, hash=False)

    def __post_init__(self):
        if self.causality not in _CAUSALITY:
            raise ValueError(f"port {self.name!r}: causality {self.causality!r} not in {sorted(_CAUSALITY)}")
        if self.unit_base is not None:
            unknown = set(self.unit_base) - set(BASE_UNITS)
            if unknown:
                raise ValueError(f"port {self.name!r}: unit_base has {sorted(unknown)}, not FMI base units {BASE_UNITS}")
            if self.unit in UNIT_BASE and dict(self.unit_base) != UNIT_BASE[self.unit]:
                raise ValueError(f"port {self.name!r}: unit_base {dict(self.unit_base)} contradicts "
                                 f"UNIT_BASE[{self.unit!r}] = {UNIT_BASE[self.unit]}")
        elif type(self.start) is float and self.unit not in UNIT_BASE:
            raise ValueError(f"port {self.name!r}: unit {self.unit!r} is not in UNIT_BASE "
                             "(declare its SI base exponents with unit_base=...)")

    @property
    def base_exponents(self) -> Dict[str, int]:
        """SI base exponents of :attr:`unit` (FMI BaseUnit attributes; empty if dimensionless)."""
        return dict(self.unit_base) if self.unit_base is not None else dict(UNIT_BASE[self.unit])

    @property
    def fmi_type(self) -> type:
        return _VARIABLE_CLASS[type(self.start)]


class UnitSlave(Fmi2Slave):
    """Base of a pythonfmu adapter: registers :attr:`PORTS`, saves and restores all state.

    FEEDTHROUGH: output name -> the inputs it depends on directly, within one
    communication point (set an input, get the output: it has changed). An output not
    listed has no direct feedthrough: it changes only at fmi2DoStep (and in
    initialization mode). The build writes it as the ``dependencies`` of the output in
    ModelStructure/Outputs (:mod:`fmukit.model_description`).
    """

    PORTS: ClassVar[Tuple[Port, ...]] = ()
    FEEDTHROUGH: ClassVar[Dict[str, Tuple[str, ...]]] = {}
    #: attributes of Fmi2Slave itself, never part of the saved FMU state
    _NOT_STATE = frozenset({"vars", "log_queue", "instance_name", "resources", "visible", "guid",
                            "_real_names"})
    #: why fmi2ExitInitializationMode failed (None: it did not)
    _init_error = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for port in self.PORTS:
            setattr(self, port.name, port.start)
            self.register_variable(self._make_variable(port))
        self._real_names = {vr: v.name for vr, v in self.vars.items() if isinstance(v, Real)}

    # pythonfmu's get_real/set_real call a lambda per value (about 0.5 us each); for the ~50
    # values of an arm step that doubles its cost. Same semantics, straight to __dict__.
    def get_real(self, vrs):
        if self._outputs_stale:
            self._refresh_initial_outputs()
        names, d = self._real_names, self.__dict__
        try:
            return [float(d[names[vr]]) for vr in vrs]
        except KeyError as err:
            raise TypeError(f"{type(self).__name__}: valueReference {err} is not a Real variable") from None

    def set_real(self, vrs, values):
        names, d = self._real_names, self.__dict__
        try:
            for vr, value in zip(vrs, values):
                d[names[vr]] = value
        except KeyError as err:
            raise TypeError(f"{type(self).__name__}: valueReference {err} is not a Real variable") from None
        self._outputs_stale = self._initializing

    def get_integer(self, vrs):
        if self._outputs_stale:
            self._refresh_initial_outputs()
        return super().get_integer(vrs)

    def get_boolean(self, vrs):
        if self._outputs_stale:
            self._refresh_initial_outputs()
        return super().get_boolean(vrs)

    def set_integer(self, vrs, values):
        super().set_integer(vrs, values)
        self._outputs_stale = self._initializing

    def set_boolean(self, vrs, values):
        super().set_boolean(vrs, values)
        self._outputs_stale = self._initializing

    @staticmethod
    def _make_variable(port: Port):
        cls = port.fmi_type
        kwargs = dict(causality=_CAUSALITY[port.causality], description=f"{port.description} [{port.unit}]")
        if port.causality == "parameter":
            kwargs["variability"] = Fmi2Variability.fixed
        elif port.causality == "output" and cls in (Real,):
            kwargs["variability"] = Fmi2Variability.continuous
        elif cls is not Real:
            kwargs["variability"] = Fmi2Variability.discrete
        if port.causality == "local":
            kwargs["initial"] = Fmi2Initial.calculated
        return cls(port.name, **kwargs)

    # -- FMI call order: instantiate, set parameters/starts, enter/exit init, do_step ---------
    # In initialization mode a host may read outputs (libcosim does, before exiting), so
    # outputs are recomputed by initialize() on the first get after any set there.
    _initializing = False
    _outputs_stale = False

    def enter_initialization_mode(self):
        self._initializing = self._outputs_stale = True

    def _refresh_initial_outputs(self):
        self._outputs_stale = False
        try:
            self.initialize()
        except ValueError:
            pass  # reported by fmi2ExitInitializationMode, once the values are final

    def exit_initialization_mode(self):
        self._initializing = self._outputs_stale = False
        self._init_error = None
        try:
            self.initialize()
        except ValueError as err:
            # an exception would become fmi2Fatal with the cause only in pythonfmu's text:
            # log it as an error instead (the shim makes the call return fmi2Error)
            self._init_error = f"{type(self).__name__} {self.instance_name!r}: {err}"
            self.log(f"fmi2ExitInitializationMode: {self._init_error}", Fmi2Status.error, "logStatusError")

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._init_error is not None:
            raise RuntimeError(f"fmi2DoStep after a failed fmi2ExitInitializationMode: {self._init_error}")
        self.advance(current_time, step_size)
        return True  # a falsy return becomes fmi2Discard; errors are raised instead

    def parameter_values(self) -> Dict[str, Any]:
        """Every parameter port's current value by name (for the physics module's
        ``parameters_from_ports``)."""
        return {p.name: getattr(self, p.name) for p in self.PORTS if p.causality == "parameter"}

    def initialize(self) -> None:  # pragma: no cover - every adapter overrides
        raise NotImplementedError

    def advance(self, t: float, h: float) -> None:  # pragma: no cover - every adapter overrides
        raise NotImplementedError

    # -- FMU state: the whole instance, not only the registered variables -------------------
    def _get_fmu_state(self) -> Dict[str, Any]:
        return copy.deepcopy({k: v for k, v in self.__dict__.items() if k not in self._NOT_STATE})

    def _set_fmu_state(self, state: Dict[str, Any]):
        self.__dict__.update(copy.deepcopy(state))

    @staticmethod
    def _fmu_state_to_bytes(state: Dict[str, Any]) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> Dict[str, Any]:
        return pickle.loads(state)
