"""FMI 2.0 co-simulation instance over fmpy's ``fmpy.fmi2.FMU2Slave``.

The instance keeps the raw ctypes functions (``fmi2GetReal``, ``fmi2DoStep``, ...) fmpy
loaded, so the step loop calls C directly with prebuilt ctypes arrays: no per-step
allocation, no fmpy wrapper, no name lookup.

The FMI 2.0 logger callback is variadic, so fmpy routes it through a small C proxy
(``fmpy.logging.addLoggerProxy``) that formats the message and calls *one* process-wide
Python callback; ours dispatches on the componentEnvironment pointer to the instance's log.
"""
from __future__ import annotations

import ctypes
import math
import threading
from pathlib import Path
from typing import Optional, Sequence

import fmpy
from fmpy import fmi2
from fmpy.logging import addLoggerProxy

from master.engine.fmi.common import LOGS, ORPHAN_LOG, Instance, extracted, log_text, register, register_log
from master.engine.fmi.errors import FmiCallError, FmiLoadError

#: FMI type name -> (ctypes element type, Get function, Set function)
CTYPES = {
    "Real": (fmi2.fmi2Real, "fmi2GetReal", "fmi2SetReal"),
    "Integer": (fmi2.fmi2Integer, "fmi2GetInteger", "fmi2SetInteger"),
    "Enumeration": (fmi2.fmi2Integer, "fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": (fmi2.fmi2Boolean, "fmi2GetBoolean", "fmi2SetBoolean"),
    "String": (fmi2.fmi2String, "fmi2GetString", "fmi2SetString"),
}

_LOG_LOCK = threading.Lock()


def _logger(env, instance_name, status, category, message):
    """Process-wide FMI 2.0 logger: 'STATUS [category] message' into the instance's log."""
    LOGS.get(env or 0, ORPHAN_LOG).append(log_text(status, category, message))


_LOGGER_C = fmi2.fmi2CallbackLoggerTYPE(_logger)


def _make_callbacks(log):
    with _LOG_LOCK:
        env = register_log(log)
    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = _LOGGER_C
    callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    callbacks.componentEnvironment = env
    addLoggerProxy(ctypes.byref(callbacks))  # formats the variadic message in C
    return callbacks, env


def vr_array(vrs: Sequence[int]):
    """A prebuilt ctypes fmi2ValueReference array."""
    return (fmi2.fmi2ValueReference * len(vrs))(*vrs)


@register(2)
class Fmi2Instance(Instance):
    """One instantiated FMI 2.0 FMU (see :class:`master.engine.fmi.common.Instance`).

    ``get_real``, ``set_real``, ``do_step_c`` (and the Integer/Boolean variants) are the
    raw ctypes functions, e.g. ``st = inst.do_step_c(inst.component, t, h, 1)``.
    """

    DO_STEP = "fmi2DoStep"
    CTYPES = CTYPES
    vr_array = staticmethod(vr_array)
    #: fmpy's class that loads the binary, and the interface type given to fmi2Instantiate
    FMU_CLASS, FMU_TYPE = fmi2.FMU2Slave, fmi2.fmi2CoSimulation

    def __init__(self, name, info, logging_on: bool = True):
        super().__init__(name, info, logging_on)
        unzip = extracted(info.path)
        try:
            self.fmu = self.FMU_CLASS(guid=info.md.guid, unzipDirectory=unzip,
                                      modelIdentifier=info.cs.modelIdentifier, instanceName=name,
                                      libraryPath=self.library_path(unzip))
        except Exception as exc:
            raise FmiLoadError(f"unit '{name}': cannot load the binary of {info.path}: {exc}") from exc
        f = self._f = self.fmu._functions
        self.get_real, self.set_real = f["fmi2GetReal"], f["fmi2SetReal"]
        self.get_integer, self.set_integer = f["fmi2GetInteger"], f["fmi2SetInteger"]
        self.get_boolean, self.set_boolean = f["fmi2GetBoolean"], f["fmi2SetBoolean"]
        self.do_step_c = f.get("fmi2DoStep")
        self._callbacks, self._env = _make_callbacks(self.log)

    def library_path(self, unzip: str) -> Optional[str]:
        """The shared library to load in place of the FMU's binary (None: the FMU's own)."""
        return None

    # -- life cycle -----------------------------------------------------------------------
    def instantiate(self) -> None:
        resource = Path(self.fmu.unzipDirectory, "resources").as_uri()
        self.component = self._f["fmi2Instantiate"](
            self.name.encode(), self.FMU_TYPE, self.info.md.guid.encode(),
            resource.encode(), ctypes.byref(self._callbacks), fmi2.fmi2False,
            fmi2.fmi2True if self.logging_on else fmi2.fmi2False)
        if not self.component:
            self.component = None
            raise FmiCallError(self.name, "fmi2Instantiate", -1, None, list(self.log))
        self.fmu.component = self.component

    def setup_experiment(self, start: float, stop: Optional[float], tolerance: Optional[float] = None):
        self.time = start
        self.tolerance = tolerance
        self._call("fmi2SetupExperiment", self.component,
                   fmi2.fmi2True if tolerance is not None else fmi2.fmi2False, tolerance or 0.0,
                   start, fmi2.fmi2True if stop is not None else fmi2.fmi2False, stop or 0.0)

    def enter_initialization_mode(self):
        self._call("fmi2EnterInitializationMode", self.component)

    def exit_initialization_mode(self):
        self._call("fmi2ExitInitializationMode", self.component)
        self.initialized = True

    def terminate(self):
        self._call("fmi2Terminate", self.component)
        self.terminated = True

    def free(self) -> None:
        """fmi2FreeInstance (the shared library stays loaded until the process ends)."""
        if self.component is not None:
            self._f["fmi2FreeInstance"](self.component)
            self.component = None
        LOGS.pop(self._env, None)

    # -- stepping --------------------------------------------------------------------------
    def do_step(self, t: float, h: float, no_prior_state: bool) -> int:
        st = self.do_step_c(self.component, t, h, 1 if no_prior_state else 0)
        return self.step_outcome(st, t, h) if st == 2 else st

    def step_outcome(self, st: int, t: float, h: float) -> int:
        """The status the engine sees for fmi2DoStep's status ``st`` (of the step t -> t + h,
        called by :meth:`do_step` and by the compiled core's caller): a Discard whose last
        successful time is the step's end is a completed step (0, the run ends after it)."""
        if st == 2 and self.ends_with_completed_step(t, h):
            return 0
        return st

    # -- values by value reference (slow path: setting parameters and start values) -------
    def set(self, vtype: str, vrs: Sequence[int], values: Sequence) -> None:
        ctype, _, setter = CTYPES[vtype]
        n = len(vrs)
        vr = vr_array(vrs)
        if vtype == "String":
            vals = (ctype * n)(*[str(x).encode() for x in values])
        elif vtype == "Real":
            vals = (ctype * n)(*[float(x) for x in values])
        else:
            vals = (ctype * n)(*[int(x) for x in values])
        self._call(setter, self.component, vr, n, vals)

    # -- status queries after fmi2Discard (FMI 2.0 sec. 4.2.3) ---------------------------
    def asks_to_terminate(self) -> Optional[bool]:
        """fmi2GetBooleanStatus(fmi2Terminated): the slave wants to end the simulation;
        None when it cannot say (the query returned anything but fmi2OK)."""
        value = fmi2.fmi2Boolean(fmi2.fmi2False)
        status = self._f["fmi2GetBooleanStatus"](self.component, fmi2.fmi2Terminated, ctypes.byref(value))
        return bool(value.value) if status == 0 else None

    def last_successful_time(self) -> Optional[float]:
        """fmi2GetRealStatus(fmi2LastSuccessfulTime) [s], or None when it cannot say."""
        value = fmi2.fmi2Real(math.nan)
        status = self._f["fmi2GetRealStatus"](self.component, fmi2.fmi2LastSuccessfulTime, ctypes.byref(value))
        return float(value.value) if status == 0 else None

    # -- FMU state (for rollback algorithms) ----------------------------------------------
    def get_state(self) -> ctypes.c_void_p:
        """fmi2GetFMUstate: a new state handle (free it with :meth:`free_state`)."""
        state = fmi2.fmi2FMUstate()
        self._call("fmi2GetFMUstate", self.component, ctypes.byref(state))
        return state

    def set_state(self, state) -> None:
        self._call("fmi2SetFMUstate", self.component, state)

    def free_state(self, state) -> None:
        self._call("fmi2FreeFMUstate", self.component, ctypes.byref(state))

    def serialize_state(self, state) -> bytes:
        """fmi2SerializedFMUstateSize + fmi2SerializeFMUstate: the state as bytes."""
        size = ctypes.c_size_t()
        self._call("fmi2SerializedFMUstateSize", self.component, state, ctypes.byref(size))
        data = (fmi2.fmi2Byte * size.value)()
        self._call("fmi2SerializeFMUstate", self.component, state, data, size.value)
        return bytes(data)

    def deserialize_state(self, data: bytes):
        """fmi2DeSerializeFMUstate: a new state handle from bytes."""
        state = fmi2.fmi2FMUstate()
        buf = (fmi2.fmi2Byte * len(data)).from_buffer_copy(data)
        self._call("fmi2DeSerializeFMUstate", self.component, buf, len(data), ctypes.byref(state))
        return state
