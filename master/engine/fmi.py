"""Thin layer over fmpy's FMI 2.0 co-simulation interface (``fmpy.fmi2.FMU2Slave``).

Contract (what the system, the execution and the algorithms rely on):

* :class:`FmuInfo` reads an FMU's modelDescription.xml once (``fmpy.read_model_description``)
  and resolves variables by *name* (never by value-reference order).
* :class:`Instance` is one running FMU instance. It owns the fmpy ``FMU2Slave`` and keeps
  the raw ctypes functions (``fmi2GetReal``, ``fmi2SetReal``, ``fmi2DoStep``, ...) that fmpy
  loaded, so the hot loop calls C directly with prebuilt ctypes arrays: no per-step
  allocation, no fmpy wrapper, no name lookup.
* Every FMI status is checked. Anything worse than fmi2Warning raises
  :class:`FmiCallError` naming the unit, the FMI function, the status, the simulation time
  and the FMU's recent log messages (captured through the logger callback).
* Warnings are counted per instance and their messages kept in :attr:`Instance.log`.

The FMI 2.0 logger callback is variadic, so fmpy routes it through a small C proxy
(``fmpy.logging.addLoggerProxy``) that formats the message and calls *one* process-wide
Python callback; ours dispatches on the componentEnvironment pointer to the instance's log.
"""
from __future__ import annotations

import atexit
import collections
import math
import ctypes
import multiprocessing.util
import os
import shutil
import tempfile
import threading
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Deque, Dict, List, Optional, Sequence, Tuple

import fmpy
from fmpy import fmi2
from fmpy.logging import addLoggerProxy

from master.engine.processes import pid_alive

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

#: FMI type name -> (ctypes element type, Get function, Set function)
CTYPES = {
    "Real": (fmi2.fmi2Real, "fmi2GetReal", "fmi2SetReal"),
    "Integer": (fmi2.fmi2Integer, "fmi2GetInteger", "fmi2SetInteger"),
    "Enumeration": (fmi2.fmi2Integer, "fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": (fmi2.fmi2Boolean, "fmi2GetBoolean", "fmi2SetBoolean"),
    "String": (fmi2.fmi2String, "fmi2GetString", "fmi2SetString"),
}

#: how many log messages an instance keeps (oldest dropped first)
LOG_KEEP = 200


class FmiError(Exception):
    """Base of the errors raised by the FMI layer."""


class FmiLoadError(FmiError):
    """An FMU that cannot be read, extracted or loaded."""


class FmiCallError(FmiError):
    """An fmi2 function returned fmi2Discard, fmi2Error or fmi2Fatal (or instantiate failed).

    unit: instance name; function: FMI function name; status: fmi2Status (int, -1 when a
    call returned NULL); time: simulation time of the call [s] (None before the run);
    log_messages: the FMU's recent log messages, oldest first.
    """

    def __init__(self, unit: str, function: str, status: int, time: Optional[float],
                 log_messages: Sequence[str] = ()):
        self.unit = unit
        self.function = function
        self.status = status
        self.time = time
        self.log_messages = list(log_messages)
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else "failed"
        where = "" if time is None else f" at t = {time:.9g} s"
        text = f"unit '{unit}': {function} returned {label}{where}"
        if self.log_messages:
            text += "; FMU log: " + " | ".join(m.strip() for m in self.log_messages[-5:])
        super().__init__(text)

    def to_dict(self) -> dict:
        return {"unit": self.unit, "function": self.function,
                "status": STATUS_NAMES[self.status] if 0 <= self.status < 6 else str(self.status),
                "time": self.time, "log_messages": self.log_messages, "message": str(self)}


# --------------------------------------------------------------------------- logging
_LOGS: Dict[int, Deque[str]] = {}
_LOG_LOCK = threading.Lock()
_ORPHAN_LOG: Deque[str] = collections.deque(maxlen=LOG_KEEP)


def _logger(env, instance_name, status, category, message):
    """Process-wide FMI logger: appends 'STATUS [category] message' to the instance's log."""
    try:
        text = (f"{STATUS_NAMES[status] if 0 <= status < 6 else status} "
                f"[{(category or b'').decode(errors='replace')}] "
                f"{(message or b'').decode(errors='replace')}")
    except Exception:  # never let an exception cross the C boundary
        text = repr(message)
    _LOGS.get(env or 0, _ORPHAN_LOG).append(text)


_LOGGER_C = fmi2.fmi2CallbackLoggerTYPE(_logger)
_next_env = [1]


def _make_callbacks(log: Deque[str]) -> Tuple[fmi2.fmi2CallbackFunctions, int]:
    with _LOG_LOCK:
        env = _next_env[0]
        _next_env[0] += 1
        _LOGS[env] = log
    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = _LOGGER_C
    callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    callbacks.componentEnvironment = env
    addLoggerProxy(ctypes.byref(callbacks))  # formats the variadic message in C
    return callbacks, env


# --------------------------------------------------------------------------- model description
@dataclass(frozen=True)
class Variable:
    """One scalar variable as the master sees it (names, not indices)."""

    name: str
    vr: int
    type: str          # Real | Integer | Enumeration | Boolean | String
    causality: str     # parameter | calculatedParameter | input | output | local | independent
    variability: str   # constant | fixed | tunable | discrete | continuous
    initial: Optional[str]
    start: Optional[str]
    unit: Optional[str]
    description: Optional[str]

    @property
    def settable_start(self) -> bool:
        """May be set before fmi2EnterInitializationMode (FMI 2.0 sec. 3.2.3)."""
        return (self.variability != "constant"
                and (self.causality in ("parameter", "input") or self.initial in ("exact", "approx")))


class FmuInfo:
    """What modelDescription.xml says about one FMU, read once with fmpy."""

    def __init__(self, path: os.PathLike):
        self.path = Path(path)
        if not self.path.exists():
            raise FmiLoadError(f"FMU file {self.path} does not exist")
        try:
            self.md = fmpy.read_model_description(str(self.path), validate=False)
        except Exception as exc:  # fmpy raises plain Exceptions with a message
            raise FmiLoadError(f"cannot read modelDescription.xml of {self.path}: {exc}") from exc
        if self.md.fmiVersion != "2.0":
            raise FmiLoadError(f"{self.path}: FMI version {self.md.fmiVersion}, only 2.0 is supported")
        if self.md.coSimulation is None:
            raise FmiLoadError(f"{self.path}: not a co-simulation FMU (no <CoSimulation> element)")
        self.cs = self.md.coSimulation
        self.variables: Dict[str, Variable] = {}
        for v in self.md.modelVariables:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None
                              and getattr(v.declaredType, "unit", None) else None)
            self.variables[v.name] = Variable(
                v.name, v.valueReference, v.type, v.causality, v.variability, v.initial,
                v.start, unit, v.description)
        #: unit name -> fmpy BaseUnit (exponents, factor, offset) from <UnitDefinitions>
        self.unit_definitions = {u.name: u.baseUnit for u in self.md.unitDefinitions
                                 if u.baseUnit is not None}

    @property
    def model_name(self) -> str:
        return self.md.modelName

    @property
    def default_step(self) -> Optional[float]:
        de = self.md.defaultExperiment
        return float(de.stepSize) if de is not None and de.stepSize is not None else None

    @property
    def variable_step(self) -> bool:
        return bool(self.cs.canHandleVariableCommunicationStepSize)

    @property
    def can_get_set_state(self) -> bool:
        return bool(self.cs.canGetAndSetFMUstate)

    def by_causality(self, *causalities: str) -> List[Variable]:
        return [v for v in self.variables.values() if v.causality in causalities]

    @property
    def platforms(self) -> List[str]:
        """The platform folders under binaries/ that hold this FMU's shared library."""
        name = self.cs.modelIdentifier
        try:
            with zipfile.ZipFile(self.path) as archive:
                members = archive.namelist()
        except (zipfile.BadZipFile, OSError):  # an unpacked FMU folder
            members = [p.relative_to(self.path).as_posix() for p in self.path.glob("binaries/*/*")]
        found = []
        for member in members:
            parts = member.split("/")
            if len(parts) == 3 and parts[0] == "binaries" and parts[2].rsplit(".", 1)[0] == name:
                found.append(parts[1])
        return sorted(set(found))

    def binary_problem(self) -> str:
        """Why this FMU cannot be loaded on this platform ('' when it can)."""
        have = self.platforms
        if fmpy.platform in have:
            return ""
        shown = ", ".join(have) if have else "none"
        return (f"{self.path.name} has no binary for this platform ({fmpy.platform}: binaries/{fmpy.platform}/"
                f"{self.cs.modelIdentifier}{fmpy.sharedLibraryExtension}); platforms it has: {shown}")


# --------------------------------------------------------------------------- extraction cache
_EXTRACTED: Dict[Path, str] = {}
_TMP_ROOT: List[Tuple[int, str]] = []   # (pid, folder) of this process


#: prefix of the folders FMUs are unpacked into: master_fmus_<pid>_<random>
TMP_PREFIX = "master_fmus_"


def remove_stale_folders(tmp: Optional[Path] = None) -> List[Path]:
    """Remove the unpack folders of master processes that no longer exist (killed runs,
    killed workers); returns what was removed."""
    removed = []
    for folder in Path(tmp or tempfile.gettempdir()).glob(f"{TMP_PREFIX}*_*"):
        pid = folder.name[len(TMP_PREFIX):].split("_", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not pid_alive(int(pid)):
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


def _tmp_root() -> str:
    """This process's unpack folder, removed when the process ends: at interpreter exit and,
    in a multiprocessing worker (which leaves through os._exit), by its finalizers."""
    if not _TMP_ROOT or _TMP_ROOT[0][0] != os.getpid():  # none yet, or inherited over a fork
        remove_stale_folders()
        root = tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{os.getpid()}_")
        _TMP_ROOT[:] = [(os.getpid(), root)]
        _EXTRACTED.clear()  # the parent's folders are the parent's to remove
        atexit.register(shutil.rmtree, root, True)
        multiprocessing.util.Finalize(None, shutil.rmtree, args=(root, True), exitpriority=0)
    return _TMP_ROOT[0][1]


def extracted(path: Path) -> str:
    """Folder where the FMU at path is unpacked (once per process and file)."""
    key = Path(path).resolve()
    root = _tmp_root()
    if key not in _EXTRACTED:
        target = tempfile.mkdtemp(prefix=key.stem + "_", dir=root)
        try:
            _EXTRACTED[key] = fmpy.extract(str(key), unzipdir=target)
        except Exception as exc:
            raise FmiLoadError(f"cannot extract {key}: {exc}") from exc
    return _EXTRACTED[key]


# --------------------------------------------------------------------------- instance
class Instance:
    """One instantiated FMU. Method names follow the FMI functions they call.

    The attributes ``get_real``, ``set_real``, ``do_step_c`` (and the Integer/Boolean
    variants) are the raw ctypes functions; hot code calls e.g.
    ``st = inst.do_step_c(inst.component, t, h, 1)`` and passes a non-zero status to
    :meth:`check`. Everything else goes through the checked methods below.
    """

    def __init__(self, name: str, info: FmuInfo, logging_on: bool = True):
        self.name = name
        self.info = info
        self.log: Deque[str] = collections.deque(maxlen=LOG_KEEP)
        self.warnings = 0
        self.time: Optional[float] = None   # last communication point, for error messages
        self.component = None
        self.failed = False   # returned Error or Fatal: no fmi2Terminate
        self.fatal = False    # returned Fatal: no further call to any instance of this FMU
        self.initialized = False  # left initialization mode: fmi2Terminate is allowed
        self.terminated = False   # fmi2Terminate returned
        unzip = extracted(info.path)
        try:
            self.fmu = fmi2.FMU2Slave(guid=info.md.guid, unzipDirectory=unzip,
                                      modelIdentifier=info.cs.modelIdentifier, instanceName=name)
        except Exception as exc:
            raise FmiLoadError(f"unit '{name}': cannot load the binary of {info.path}: {exc}") from exc
        f = self.fmu._functions
        self._f = f
        self.get_real, self.set_real = f["fmi2GetReal"], f["fmi2SetReal"]
        self.get_integer, self.set_integer = f["fmi2GetInteger"], f["fmi2SetInteger"]
        self.get_boolean, self.set_boolean = f["fmi2GetBoolean"], f["fmi2SetBoolean"]
        self.do_step_c = f["fmi2DoStep"]
        self._callbacks, self._env = _make_callbacks(self.log)
        self.logging_on = logging_on

    def c_function(self, name: str):
        """The raw ctypes function ``name`` (e.g. ``"fmi2GetReal"``) for prepared calls in
        the step loop; its status must go through :meth:`check`."""
        return self._f[name]

    # -- status ---------------------------------------------------------------------------
    def check(self, function: str, status: int, time: Optional[float] = None) -> None:
        """Raise FmiCallError for Discard/Error/Fatal; count a Warning."""
        if status == 0:
            return
        if status == 1:
            self.warnings += 1
            return
        self.failed = self.failed or status >= 3
        self.fatal = self.fatal or status == 4
        raise FmiCallError(self.name, function, status, time if time is not None else self.time,
                           list(self.log))

    def _call(self, function: str, *args, time=None) -> int:
        status = self._f[function](*args)
        self.check(function, status, time)
        return status

    # -- life cycle -----------------------------------------------------------------------
    def instantiate(self) -> None:
        resource = Path(self.fmu.unzipDirectory, "resources").as_uri()
        self.component = self._f["fmi2Instantiate"](
            self.name.encode(), fmi2.fmi2CoSimulation, self.info.md.guid.encode(),
            resource.encode(), ctypes.byref(self._callbacks), fmi2.fmi2False,
            fmi2.fmi2True if self.logging_on else fmi2.fmi2False)
        if not self.component:
            self.component = None
            raise FmiCallError(self.name, "fmi2Instantiate", -1, None, list(self.log))
        self.fmu.component = self.component

    def setup_experiment(self, start: float, stop: Optional[float], tolerance: Optional[float] = None):
        self.time = start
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
        _LOGS.pop(self._env, None)

    # -- values by value reference (slow path: setting parameters and start values) -------
    def set(self, vtype: str, vrs: Sequence[int], values: Sequence) -> None:
        ctype, _, setter = CTYPES[vtype]
        n = len(vrs)
        vr = (fmi2.fmi2ValueReference * n)(*vrs)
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


def vr_array(vrs: Sequence[int]):
    """A prebuilt ctypes fmi2ValueReference array."""
    return (fmi2.fmi2ValueReference * len(vrs))(*vrs)
