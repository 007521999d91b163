"""The ctypes mirror of ``core.h`` and its filling from a prepared
:class:`master.engine.system.System`: every pointer points into the system's own banks,
its prepared :class:`master.engine.fmi.Transfer` buffers and value references, and the
FMUs' own function pointers, so the core and the Python loop read and write the same
memory (a run may switch between them at any step).
"""
from __future__ import annotations

import ctypes
from ctypes import POINTER, Structure, c_bool, c_double, c_int32, c_int64, c_void_p
from typing import List, Optional

import numpy as np

from master.engine.algorithms.propagation import LOOP_CYCLE_RTOL, LOOP_MAX_SWEEPS, LOOP_RTOL

ABI = 2
JACOBI, GAUSS_SEIDEL = 0, 1
REAL, INT, BOOL = 0, 1, 2
KINDS = {"real": REAL, "int": INT, "bool": BOOL}
CALL_SET, CALL_STEP, CALL_GET = 1, 2, 3
(FINISHED, BUDGET, STOPPED, STOP_STATUS, STOP_NON_FINITE, STOP_RANGE, STOP_LOOP,
 STOP_INVALID) = range(8)

#: the element type code of a transfer's buffer: (ctypes size, kind) -> code
_ELEM = {(8, "f"): 0, (4, "f"): 1, (1, "i"): 2, (1, "u"): 3, (2, "i"): 4, (2, "u"): 5, (4, "i"): 6, (4, "u"): 7,
         (8, "i"): 8, (8, "u"): 9, (1, "b"): 10}


class Transfer(Structure):
    _fields_ = [("fn", c_void_p), ("vrs", c_void_p), ("n", c_int64), ("elem", c_int32), ("kind", c_int32),
                ("values", c_void_p), ("bank", c_void_p), ("staged", c_int32), ("check", c_int32)]


class Gather(Structure):
    _fields_ = [("kind", c_int32), ("n", c_int32), ("dst", c_int64), ("src", c_void_p), ("n_conv", c_int32),
                ("at", c_void_p), ("scale", c_void_p), ("offset", c_void_p)]


class Unit(Structure):
    _fields_ = [("fmi", c_int32), ("no_prior_state", c_int32), ("component", c_void_p), ("do_step", c_void_p),
                ("sets", POINTER(Transfer)), ("n_sets", c_int32), ("gets", POINTER(Transfer)), ("n_gets", c_int32),
                ("gathers", POINTER(Gather)), ("n_gathers", c_int32), ("marks", c_int64 * 3),
                ("step_ns", c_int64), ("io_ns", c_int64), ("warnings", c_int64),
                ("event_needed", c_void_p), ("terminate", c_void_p), ("early_return", c_void_p),
                ("last_successful_time", c_void_p), ("step_ticks", c_int64), ("io_ticks", c_int64)]


class Banks(Structure):
    _fields_ = [("out_real", c_void_p), ("out_int", c_void_p), ("out_bool", c_void_p), ("in_real", c_void_p),
                ("in_int", c_void_p), ("in_bool", c_void_p), ("n_out", c_int64 * 3), ("before_real", c_void_p),
                ("before_int", c_void_p), ("before_bool", c_void_p), ("before2_real", c_void_p),
                ("before2_int", c_void_p), ("before2_bool", c_void_p)]


class Visit(Structure):
    _fields_ = [("first", c_int32), ("n", c_int32), ("loop", c_int32), ("sweeps", c_int32),
                ("max_sweeps", c_int32)]


class Plan(Structure):
    _fields_ = [("visits", POINTER(Visit)), ("n_visits", c_int32), ("units", c_void_p), ("final_sets", c_void_p),
                ("n_final", c_int32), ("rtol", c_double), ("max_sweeps", c_int32), ("cycle_rtol", c_double)]


class CoreSystem(Structure):
    _fields_ = [("abi", c_int32), ("algorithm", c_int32), ("units", POINTER(Unit)), ("n_units", c_int32),
                ("order", c_void_p), ("n_order", c_int32), ("plan", POINTER(Plan)), ("banks", Banks),
                ("screen", c_int32), ("beacon_ints", c_void_p), ("beacon_reals", c_void_p),
                ("stop_flag", c_void_p), ("clock_origin_ns", c_int64), ("clock_origin_ticks", c_int64),
                ("steps_entered", c_int64), ("steps_timed", c_int64)]


class Stop(Structure):
    _fields_ = [("reason", c_int32), ("unit", c_int32), ("call", c_int32), ("transfer", c_int32),
                ("status", c_int32), ("resume", c_int32), ("visit", c_int32), ("pad", c_int32),
                ("k", c_int64), ("time", c_double)]


def _address(fn) -> int:
    return ctypes.cast(fn, c_void_p).value


def _elem(buf) -> int:
    ctype = buf._type_
    kind = "b" if ctype is c_bool else np.dtype(ctype).kind
    return _ELEM[(ctypes.sizeof(ctype), kind)]


class Bound:
    """The core's view of one system (:attr:`system` the ctypes struct); keeps alive every
    array the struct points into."""

    def __init__(self, system, algorithm: int, order=(), propagation=None, screen: bool = True):
        self.keep: List[object] = []
        self.python = system
        units = (Unit * max(len(system.units), 1))()
        for i, u in enumerate(system.units):
            self._unit(units[i], u)
        s = self.system = CoreSystem(abi=ABI, algorithm=algorithm, n_units=len(system.units), screen=int(screen))
        s.units = units
        self.units = units
        index = {u.name: i for i, u in enumerate(system.units)}
        s.order = self._ints([index[u.name] for u in order])
        s.n_order = len(order)
        self.plan = self._plan(propagation, index) if propagation is not None else None
        if self.plan is not None:
            s.plan = ctypes.pointer(self.plan)
        self._banks(s.banks, system)
        self.beacon = ((c_int64 * len(system.where)).from_buffer(system.where),
                       (c_double * len(system.where_time)).from_buffer(system.where_time))
        s.beacon_ints, s.beacon_reals = ctypes.addressof(self.beacon[0]), ctypes.addressof(self.beacon[1])
        s.stop_flag = ctypes.addressof(system.control.stop_flag)

    def release(self) -> None:
        """Let go of the beacon's memory (its buffer may be closed after the run)."""
        self.system.beacon_ints = self.system.beacon_reals = None
        self.beacon = None

    # ---------------------------------------------------------------- parts
    def _ints(self, values) -> Optional[int]:
        arr = np.ascontiguousarray(values, dtype=np.int32)
        self.keep.append(arr)
        return arr.ctypes.data if len(arr) else None

    def _unit(self, cu: Unit, u) -> None:
        inst = u.inst
        cu.fmi = inst.info.fmi_major
        cu.no_prior_state = int(u.no_prior_state)
        cu.component = inst.component
        cu.do_step = _address(inst.c_function(inst.DO_STEP))
        cu.sets, cu.n_sets = self._transfers(u.set_calls, write=True), len(u.set_calls)
        cu.gets, cu.n_gets = self._transfers(u.get_calls, write=False), len(u.get_calls)
        cu.gathers, cu.n_gathers = self._gathers(u)
        cu.marks[:] = u.marks
        if cu.fmi == 3:
            cu.event_needed, cu.terminate, cu.early_return, cu.last_successful_time = (
                ctypes.addressof(x) for x in (inst._event, inst._term, inst._early, inst._last))

    def _transfers(self, calls, write: bool):
        arr = (Transfer * max(len(calls), 1))()
        self.keep.append(arr)
        for i, tr in enumerate(calls):
            c = arr[i]
            c.fn, c.vrs, c.n = _address(tr.fn), ctypes.addressof(tr.vrs), tr.n
            c.elem, c.kind = _elem(tr.buf), REAL if tr.array.dtype == np.float64 else INT
            c.values, c.bank = ctypes.addressof(tr.buf), tr.array.ctypes.data
            c.staged = int(tr.staging is not None)
            c.check = int(bool(tr.narrow if write else tr.wide))
        return arr

    def _gathers(self, u):
        kinds = list(u.in_range)   # the gather plan has one entry per kind with inputs, in this order
        arr = (Gather * max(len(kinds), 1))()
        self.keep.append(arr)
        for g, (kind, (_, src, _, conv)) in enumerate(zip(kinds, u.gather_plan)):
            c = arr[g]
            src = np.ascontiguousarray(src, dtype=np.int64)
            self.keep.append(src)
            c.kind, c.n, c.dst, c.src = KINDS[kind], len(src), u.in_range[kind][0], src.ctypes.data
            if conv is not None:
                at, scale, offset = (np.ascontiguousarray(a, dtype=d) for a, d in
                                     zip(conv, (np.int64, np.float64, np.float64)))
                self.keep += [at, scale, offset]
                c.n_conv, c.at, c.scale, c.offset = len(at), at.ctypes.data, scale.ctypes.data, offset.ctypes.data
        return arr, len(kinds)

    def _banks(self, b: Banks, system) -> None:
        out, inp = system.out_bank, system.in_bank
        b.out_real, b.out_int, b.out_bool = (out[k].ctypes.data for k in ("real", "int", "bool"))
        b.in_real, b.in_int, b.in_bool = (inp[k].ctypes.data for k in ("real", "int", "bool"))
        before = [np.empty_like(out[k]) for k in ("real", "int", "bool")]
        before2 = [np.empty_like(out[k]) for k in ("real", "int", "bool")]
        self.keep += before + before2
        b.before_real, b.before_int, b.before_bool = (a.ctypes.data for a in before)
        b.before2_real, b.before2_int, b.before2_bool = (a.ctypes.data for a in before2)
        b.n_out[:] = [len(out[k]) for k in ("real", "int", "bool")]

    def _plan(self, propagation, index) -> Plan:
        the_plan = propagation.plan
        visits = (Visit * max(len(the_plan.visits), 1))()
        members: List[int] = []
        for i, v in enumerate(the_plan.visits):
            visits[i].first, visits[i].n, visits[i].loop = len(members), len(v.units), int(v.loop)
            members += [index[n] for n in v.units]
        self.keep.append(visits)
        self.visits = visits
        return Plan(visits=visits, n_visits=len(the_plan.visits), units=self._ints(members),
                    final_sets=self._ints([index[n] for n in the_plan.final_sets]),
                    n_final=len(the_plan.final_sets), rtol=LOOP_RTOL, max_sweeps=LOOP_MAX_SWEEPS,
                    cycle_rtol=LOOP_CYCLE_RTOL)
