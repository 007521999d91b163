"""The configuration an exported FMU's container reads at instantiation
(``resources/container.txt``): the one writer (the one reader is
``master/engine/export/c/container_config.c``).

The format is plain text, one record per line, fields separated by single spaces; a
text field (a name, a token, a String value) has every byte outside ``!``..``~`` and
every ``%`` written as ``%XX`` (hexadecimal), so that no field holds a space; an empty
text is ``-`` (and the text ``-`` itself ``%2D``). Reals are
written in the shortest form that reads back to the same double (``repr``), so the
container starts from exactly the scenario's numbers. Units are numbered 0.. in the order
of their ``unit`` lines; bank indices count per kind (real, int, bool) from 0. Records
(docs/exchange.md, "master export-fmu", has the same table):

=========================================  =================================================
``fmu-container 1``                        first line: the format and its version
``time START STOP STEP``                   the scenario's start and stop, the inner step h
``algorithm jacobi PROPAGATE``             PROPAGATE 1: with the propagation plan below
``algorithm gauss-seidel``                 with the ``order`` record
``sweeps IRTOL IMAX LRTOL LMAX LCYCLE``    loops: initialisation (relative tolerance, most
                                           sweeps), propagation (the same, and the two-cycle
                                           tolerance)
``screen 1|0``                             stop at a non-finite exchanged Real (0: allow_non_finite)
``unit NAME FMI ID TOKEN FOLDER TOL``      an embedded FMU: FMI major version, model
                                           identifier, GUID / instantiation token, its
                                           folder under resources/, the solver tolerance
                                           it is given (``-``: none)
``out UNIT KIND VR INDEX NAME``            a connected output: out_bank[KIND][INDEX]
``in UNIT KIND VR INDEX NAME``             a connected input: in_bank[KIND][INDEX]
``link KIND SRC DST SCALE OFFSET``         in_bank[DST] = SCALE * out_bank[SRC] + OFFSET
``value UNIT KIND VR VALUE``               a parameter or start value (set in this order)
``init LOOP UNIT ...``                     an initialisation component (dependency order);
                                           LOOP 1: swept until its outputs settle
``visit LOOP UNIT ...``                    a visit of the propagation plan
``final UNIT ...``                         the plan's last input sets
``order UNIT ...``                         the Gauss-Seidel order
``expose VR CAUSALITY KIND UNIT UVR NAME`` the container's variable VR is unit UNIT's UVR
``end``                                    last line
=========================================  =================================================

KIND is ``real``, ``int``, ``bool`` (``value`` also ``string``); a Boolean value is 0/1.
Every unit's ``out`` (and ``in``) records of one kind have consecutive indices.
"""
from __future__ import annotations

from typing import List

from master.engine.algorithms.propagation import LOOP_CYCLE_RTOL, LOOP_MAX_SWEEPS, LOOP_RTOL
from master.engine.export.plan import ContainerPlan
from master.engine.lifecycle import INIT_MAX_SWEEPS, INIT_RTOL

FORMAT = "fmu-container 1"
FILE = "container.txt"


def encode(text: str) -> str:
    """A text field (module doc): bytes outside ``!``..``~`` and ``%`` as ``%XX``; the
    empty text as ``-``, the text ``-`` as ``%2D``."""
    if text in ("", "-"):
        return "-" if text == "" else "%2D"
    out = []
    for byte in text.encode("utf-8"):
        out.append(chr(byte) if 0x21 <= byte <= 0x7E and byte != 0x25 else f"%{byte:02X}")
    return "".join(out)


def _value(kind: str, value) -> str:
    if kind == "real":
        return repr(float(value))
    if kind == "bool":
        return "1" if value in (True, 1, "true", "1") else "0"
    if kind == "int":
        return str(int(value))
    return encode(str(value))


def text(p: ContainerPlan) -> str:
    """The configuration text of a plan."""
    sc = p.scenario
    lines: List[str] = [FORMAT, f"time {sc.start!r} {sc.stop!r} {sc.step!r}"]
    if sc.algorithm.name == "jacobi":
        lines.append(f"algorithm jacobi {1 if p.propagation is not None else 0}")
    else:
        lines.append("algorithm gauss-seidel")
    lines.append(f"sweeps {INIT_RTOL!r} {INIT_MAX_SWEEPS} {LOOP_RTOL!r} {LOOP_MAX_SWEEPS} {LOOP_CYCLE_RTOL!r}")
    lines.append(f"screen {0 if sc.allow_non_finite else 1}")
    for u in p.units:
        token = u.info.md.instantiationToken if u.info.fmi_major == 3 else u.info.md.guid
        tol = sc.unit(u.name).tolerance
        lines.append(f"unit {encode(u.name)} {u.info.fmi_major} {encode(u.info.cs.modelIdentifier)} "
                     f"{encode(token or '')} {encode(u.stem)} {'-' if tol is None else repr(float(tol))}")
    lines += [f"out {o.unit} {o.kind} {o.vr} {o.index} {encode(o.name)}" for o in p.outputs]
    lines += [f"in {i.unit} {i.kind} {i.vr} {i.index} {encode(i.name)}" for i in p.inputs]
    lines += [f"link {k.kind} {k.src} {k.dst} {k.scale!r} {k.offset!r}" for k in p.links]
    lines += [f"value {u} {kind} {vr} {_value(kind, v)}" for u, kind, vr, v in p.values]
    lines += [f"init {int(loop)} {' '.join(map(str, members))}" for loop, members in p.init]
    if p.propagation is not None:
        for visit in p.propagation.visits:
            lines.append(f"visit {int(visit.loop)} {' '.join(str(p.index(n)) for n in visit.units)}")
        if p.propagation.final_sets:
            lines.append(f"final {' '.join(str(p.index(n)) for n in p.propagation.final_sets)}")
    if p.order:
        lines.append(f"order {' '.join(map(str, p.order))}")
    for vr, e in enumerate(p.exposed, start=1):
        lines.append(f"expose {vr} {e.causality} {e.kind} {e.unit} {e.var.vr} {encode(e.name)}")
    lines.append("end")
    return "\n".join(lines) + "\n"
