"""FMI 3.0 co-simulation instance, on the ctypes types and function signatures of
``fmpy.fmi3``.

The shared library is loaded here, not through ``fmpy.fmi3.FMU3Slave`` (which insists
on every function of every interface type): the functions co-simulation needs are bound
with the argument types fmpy declares for them, and a missing optional one (state
serialisation) only fails when it is called.

Instantiation: ``fmi3InstantiateCoSimulation`` with eventModeUsed = false and
earlyReturnAllowed = false (the master has no event mode and no intermediate update), no
required intermediate variables. The start time, stop time and tolerance go to
``fmi3EnterInitializationMode`` (FMI 3.0 has no SetupExperiment).

doStep (:meth:`Fmi3Instance.do_step`). Its out-arguments are prebuilt ctypes objects
(no allocation per step) and map onto the engine's handling of FMI 2.0 as follows:

* terminateSimulation with the step completed (status OK or Warning, no early return,
  lastSuccessfulTime = t + h): the step counts and the unit's name goes to
  :attr:`Instance.on_terminate_request` (the run control's terminate requests); the run
  ends there, its status 'terminated'.
* fmi3Discard with the step completed all the same (lastSuccessfulTime = t + h, no early
  return): the step's outputs count and the run ends there
  (:meth:`Instance.ends_with_completed_step`), as for fmi2Discard.
* terminateSimulation otherwise (Discard, or an early return): reported as a Discard of
  fmi3DoStep that asks to terminate (as fmi2Discard with fmi2Terminated): the run ends at
  the last communication point every unit completed.
* earlyReturn without terminateSimulation (which an FMU must not do when early return is
  not allowed) and fmi3Discard: a Discard that does not ask to terminate (an error, or a
  step repeated in halves with ``on_discard: retry``).
* eventHandlingNeeded is ignored: without event mode the FMU handles its events itself.
"""
from __future__ import annotations

import ctypes
import inspect
import math
import os
import types
import typing
from pathlib import Path
from typing import Optional, Sequence

import fmpy
from fmpy import fmi3

from master.engine.fmi.common import (LOGS, ORPHAN_LOG, Instance, completes_step, extracted, log_text, register,
                                      register_log)
from master.engine.fmi.errors import FmiCallError, FmiLoadError

#: FMI 3.0 type -> (ctypes element type, Get function, Set function)
CTYPES = {name: (getattr(fmi3, f"fmi3{name}"), f"fmi3Get{name}", f"fmi3Set{name}")
          for name in ("Float64", "Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                       "Int64", "UInt64", "Boolean", "String")}

#: the functions a co-simulation run calls (all must exist) and the optional ones
REQUIRED = ("fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3EnterInitializationMode",
            "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3DoStep",
            *(f for _, get, put in CTYPES.values() for f in (get, put)))
OPTIONAL = ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize",
            "fmi3SerializeFMUState", "fmi3DeserializeFMUState")


def _bind(dll, name: str):
    """The C function ``name`` with the argument and result types fmpy declares for it."""
    c_fun = getattr(dll, name)
    sig = inspect.signature(getattr(fmi3._FMU3, name))
    argtypes = []
    for param in list(sig.parameters.values())[1:]:  # without self
        ann = param.annotation
        argtypes.append(typing.get_args(ann)[0] if isinstance(ann, types.UnionType) else ann)
    c_fun.argtypes = argtypes
    res = sig.return_annotation
    c_fun.restype = ctypes.c_int if res is int else (ctypes.c_char_p if res is bytes else res)
    return c_fun


def _load(info, name: str, required=REQUIRED, optional=OPTIONAL) -> dict:
    unzip = extracted(info.path)
    library = Path(unzip, "binaries", fmpy.platform_tuple, info.cs.modelIdentifier + fmpy.sharedLibraryExtension)
    try:
        dll = ctypes.CDLL(str(library))
    except OSError as exc:
        raise FmiLoadError(f"unit '{name}': cannot load the binary of {info.path}: {exc}") from exc
    functions = {}
    for fname in required + optional:
        try:
            functions[fname] = _bind(dll, fname)
        except AttributeError:
            if fname in required:
                raise FmiLoadError(f"unit '{name}': {info.path.name} does not export {fname}") from None
    return functions


def _logger(env, status, category, message):
    """Process-wide FMI 3.0 logger: 'STATUS [category] message' into the instance's log."""
    LOGS.get(env or 0, ORPHAN_LOG).append(log_text(status, category, message))


_LOGGER_C = fmi3.fmi3LogMessageCallback(_logger)
_NO_INTERMEDIATE = fmi3.fmi3IntermediateUpdateCallback()


def vr_array(vrs: Sequence[int]):
    """A prebuilt ctypes fmi3ValueReference array."""
    return (fmi3.fmi3ValueReference * len(vrs))(*vrs)


@register(3)
class Fmi3Instance(Instance):
    """One instantiated FMI 3.0 co-simulation FMU (see module doc and
    :class:`master.engine.fmi.common.Instance`)."""

    DO_STEP = "fmi3DoStep"
    CTYPES = CTYPES
    vr_array = staticmethod(vr_array)
    #: the functions this interface type needs (all must exist) and the optional ones
    REQUIRED, OPTIONAL = REQUIRED, OPTIONAL

    def __init__(self, name, info, logging_on: bool = True):
        super().__init__(name, info, logging_on)
        self._f = _load(info, name, self.REQUIRED, self.OPTIONAL)
        self._unzip = extracted(info.path)
        self._env = register_log(self.log)
        self._start, self._stop = 0.0, None
        self._event, self._term = fmi3.fmi3Boolean(False), fmi3.fmi3Boolean(False)
        self._early, self._last = fmi3.fmi3Boolean(False), fmi3.fmi3Float64(math.nan)
        self._refs = tuple(ctypes.byref(x) for x in (self._event, self._term, self._early, self._last))
        self._do_step = self._f.get("fmi3DoStep")
        self._asks_to_terminate: Optional[bool] = False
        self._last_time: Optional[float] = None

    # -- life cycle -----------------------------------------------------------------------
    def instantiate(self) -> None:
        resource = os.path.join(self._unzip, "resources") + os.path.sep
        self.component = self._f["fmi3InstantiateCoSimulation"](
            self.name.encode(), self.info.md.guid.encode(), resource.encode(), False, self.logging_on,
            False, False, None, 0, self._env, _LOGGER_C, _NO_INTERMEDIATE)
        if not self.component:
            self.component = None
            raise FmiCallError(self.name, "fmi3InstantiateCoSimulation", -1, None, list(self.log))

    def setup_experiment(self, start: float, stop: Optional[float], tolerance: Optional[float] = None):
        """Kept for fmi3EnterInitializationMode, which takes them."""
        self.time, self._start, self._stop, self.tolerance = start, start, stop, tolerance

    def enter_initialization_mode(self):
        tol, stop = self.tolerance, self._stop
        self._call("fmi3EnterInitializationMode", self.component, tol is not None, tol or 0.0,
                   self._start, stop is not None, stop or 0.0)

    def exit_initialization_mode(self):
        self._call("fmi3ExitInitializationMode", self.component)
        self.initialized = True

    def terminate(self):
        self._call("fmi3Terminate", self.component)
        self.terminated = True

    def free(self) -> None:
        if self.component is not None:
            self._f["fmi3FreeInstance"](self.component)
            self.component = None
        LOGS.pop(self._env, None)

    # -- stepping --------------------------------------------------------------------------
    def do_step(self, t: float, h: float, no_prior_state: bool) -> int:
        event, term, early, last = self._refs
        st = self._do_step(self.component, t, h, no_prior_state, event, term, early, last)
        return self.step_outcome(st, t, h)

    def step_outcome(self, st: int, t: float, h: float) -> int:
        """The status the engine sees for fmi3DoStep's status ``st`` and the out-arguments
        it left in this instance's buffers (module doc; called by :meth:`do_step` and by the
        compiled core's caller, the core writing into the same buffers)."""
        if st > 1 or self._term.value or self._early.value:
            return self._unusual_step(st, t, h)
        return st

    def _unusual_step(self, st: int, t: float, h: float) -> int:
        """The status the engine sees for an unusual doStep (module doc)."""
        term, early, last = self._term.value, self._early.value, float(self._last.value)
        self._asks_to_terminate, self._last_time = bool(term), last
        end = t + h
        completed = not early and completes_step(last, t, h)
        if term and completed and st <= 1:
            self.log.append(f"OK [master] terminateSimulation at t = {end:.9g} s after a completed step")
            self.on_terminate_request(self.name)
            return st
        if st == 2 and completed and self.ends_with_completed_step(t, h):
            return 0
        if early:
            self.log.append(f"Discard [master] returned early at t = {last:.9g} s of a step to {end:.9g} s"
                            + (" asking to terminate" if term else ""))
        return 2 if st <= 2 else st

    def asks_to_terminate(self) -> Optional[bool]:
        """terminateSimulation of the last unusual doStep."""
        return self._asks_to_terminate

    def last_successful_time(self) -> Optional[float]:
        """lastSuccessfulTime of the last unusual doStep [s]."""
        return self._last_time

    # -- values by value reference (slow path: setting parameters and start values) -------
    def set(self, vtype: str, vrs: Sequence[int], values: Sequence) -> None:
        ctype, _, setter = CTYPES[vtype]
        n = len(vrs)
        if vtype == "String":
            vals = (ctype * n)(*[str(x).encode() for x in values])
        elif vtype in ("Float64", "Float32"):
            vals = (ctype * n)(*[float(x) for x in values])
        elif vtype == "Boolean":
            vals = (ctype * n)(*[bool(x) for x in values])
        else:
            vals = (ctype * n)(*[int(x) for x in values])
        self._call(setter, self.component, vr_array(vrs), n, vals, n)

    # -- FMU state (for rollback algorithms) ----------------------------------------------
    def get_state(self):
        state = fmi3.fmi3FMUState()
        self._call("fmi3GetFMUState", self.component, ctypes.byref(state))
        return state

    def set_state(self, state) -> None:
        self._call("fmi3SetFMUState", self.component, state)

    def free_state(self, state) -> None:
        self._call("fmi3FreeFMUState", self.component, ctypes.byref(state))

    def serialize_state(self, state) -> bytes:
        size = ctypes.c_size_t()
        self._call("fmi3SerializedFMUStateSize", self.component, state, ctypes.byref(size))
        data = (fmi3.fmi3Byte * size.value)()
        self._call("fmi3SerializeFMUState", self.component, state, data, size.value)
        return bytes(data)

    def deserialize_state(self, data: bytes):
        state = fmi3.fmi3FMUState()
        buf = (fmi3.fmi3Byte * len(data)).from_buffer_copy(data)
        self._call("fmi3DeserializeFMUState", self.component, buf, len(data), ctypes.byref(state))
        return state

    def c_function(self, name: str):
        if name not in self._f:
            raise FmiLoadError(f"unit '{self.name}': {self.info.path.name} does not export {name}")
        return self._f[name]

    def _call(self, function: str, *args, time=None) -> int:
        return super()._call(function, *args, time=time) if function in self._f else self._missing(function)

    def _missing(self, function: str) -> int:
        raise FmiLoadError(f"unit '{self.name}': {self.info.path.name} does not export {function}")
