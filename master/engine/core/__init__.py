"""The compiled stepping core: fixed-step Jacobi (with or without the propagation of
consistent communication points) and Gauss-Seidel in C over the FMUs' own function
pointers, a block of steps at a time (``core.h``: the data, the call order, the stop
reasons; ``core.c``; :mod:`.build` compiles and loads it, :mod:`.binding` fills its
structures from a prepared system, :mod:`.loop` runs blocks and acts on their stops).

:func:`choose` decides which loop a run takes. The core runs a scenario whose algorithm
is ``jacobi`` or ``gauss-seidel`` without ``on_discard: retry`` and whose units are all
FMUs called through their C interface in this process or through the out-of-process
proxy (pythonfmu FMUs included); table units, model-exchange units and groups keep the
Python loop, as do the other algorithms (strong coupling, adaptive, extrapolation),
``loop: python`` and a machine without a C compiler. Both loops give the same results,
bit for bit.
"""
from __future__ import annotations

from typing import Optional, Tuple

from master.engine.algorithms.fixed_step import GaussSeidel, Jacobi
from master.engine.core.build import CoreUnavailable, library
from master.engine.core.loop import BLOCK_SECONDS, CompiledLoop
from master.engine.fmi.fmi2 import Fmi2Instance
from master.engine.fmi.fmi3 import Fmi3Instance

COMPILED, PYTHON = "compiled", "python"
LOOPS = (COMPILED, PYTHON)

#: the doStep of the instances the core calls in their place
_C_STEPS = (Fmi2Instance.do_step, Fmi3Instance.do_step)


def python_only(system, algorithm, scenario) -> str:
    """Why the scenario keeps the Python loop whatever the machine ('' when the core can run it)."""
    if scenario.loop == PYTHON:
        return "the scenario's loop: python"
    if type(algorithm) not in (Jacobi, GaussSeidel):
        return f"algorithm {scenario.algorithm.name} runs on the Python loop (only jacobi and gauss-seidel run in C)"
    if scenario.on_discard == "retry":
        return "on_discard: retry repeats steps from saved states on the Python loop"
    if system.groups:
        return "model-exchange groups are integrated by the Python loop"
    for u in system.units:
        if getattr(type(u.inst), "do_step", None) not in _C_STEPS:
            what = "a table unit" if not hasattr(u.inst, "c_function") else "a model-exchange unit"
            return f"unit '{u.name}' is {what}, stepped by Python"
    return ""


def choose(system, algorithm, scenario) -> Tuple[Optional[CompiledLoop], str, bool]:
    """(the compiled loop or None, why that loop, whether the reason is worth a warning:
    the core was wanted and could run the scenario, but is not available here)."""
    why = python_only(system, algorithm, scenario)
    if why:
        return None, why, False
    try:
        lib = library()
    except CoreUnavailable as exc:
        return None, f"the compiled core is not available: {exc}; the Python loop runs (same results)", True
    loop = CompiledLoop(lib, system, algorithm, scenario, gauss_seidel=isinstance(algorithm, GaussSeidel))
    return loop, f"{scenario.algorithm.name} on the compiled core", False


__all__ = ["BLOCK_SECONDS", "COMPILED", "LOOPS", "PYTHON", "CompiledLoop", "CoreUnavailable", "choose",
           "library", "python_only"]
