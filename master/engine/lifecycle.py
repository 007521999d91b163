"""The units' FMI life cycle around the stepping: instantiation and initialisation (steps
2-7 of the call order in :mod:`master.engine.execution`) and the shutdown (step 10).

Failures of several units in one phase are gathered and raised once as
:class:`master.engine.outcome.RunError`; no unit of an FMU one of whose instances returned
fmi2Fatal gets any further call (FMI 2.0 sec. 2.1.3).
"""
from __future__ import annotations

from typing import Dict, List

import numpy as np

from master.engine.fmi import FmiError
from master.engine.outcome import RunError
from master.engine.scenario import Scenario, dependency_order
from master.engine.beacon import CODES, INITIALISING, SHUTTING_DOWN, beacon
from master.engine.system import System

INIT_RTOL = 1e-12
INIT_MAX_SWEEPS = 100


def _scope(u):
    """What a Fatal of unit u ends: its FMU in this process (every instance of that FMU
    file), or the unit alone when its FMU runs in a host process of its own."""
    return (u.info.path, u.name) if getattr(u.inst, "own_process", False) else u.info.path


def _fatal_fmus(units) -> set:
    """The scopes (:func:`_scope`) of the units that returned fmi2Fatal. FMI 2.0 (2.1.3):
    then "it is not possible to call any other function for any of the FMU instances"."""
    return {_scope(u) for u in units if u.inst.fatal}


def _mark(u, kind: int) -> None:
    """The supervisor's beacon: unit u is inside a life-cycle call."""
    where = beacon().ints
    where[0] = u.index * CODES + kind
    where[1] += 1


def _each(units, phase: str, fn):
    """fn(u) for every unit; FmiErrors of all units gathered into one RunError."""
    errors = []
    for u in units:
        if _scope(u) in _fatal_fmus(units):
            continue
        _mark(u, INITIALISING)
        try:
            fn(u)
        except FmiError as exc:
            errors.append(exc)
    if errors:
        raise RunError(phase, errors)


#: the FMI function of each initialisation phase, by FMI major version (FMI 3.0 has no
#: set-up call: start, stop and tolerance go to fmi3EnterInitializationMode)
PHASES = {
    "instantiate": {2: "fmi2Instantiate", 3: "fmi3InstantiateCoSimulation"},
    "setup": {2: "fmi2SetupExperiment", 3: "experiment set-up"},
    "enter": {2: "fmi2EnterInitializationMode", 3: "fmi3EnterInitializationMode"},
    "exit": {2: "fmi2ExitInitializationMode", 3: "fmi3ExitInitializationMode"},
}


def phase(units, name: str) -> str:
    """The label of an initialisation phase: its FMI function for the versions present
    (``fmi2ExitInitializationMode / fmi3ExitInitializationMode`` in a mixed system)."""
    majors = sorted({u.info.fmi_major for u in units} - {None})  # None: a table unit, no FMI version
    labels = [PHASES[name][m] for m in majors]
    if name == "instantiate" and any(getattr(u.info, "model_exchange", False) and u.info.fmi_major == 3
                                     for u in units):
        labels.append("fmi3InstantiateModelExchange")
    return " / ".join(labels) or name


def _setup(u, scenario: Scenario) -> None:
    spec = scenario.unit(u.name)
    u.inst.setup_experiment(scenario.start, scenario.stop, spec.tolerance)
    configure = getattr(u.inst, "set_integrator", None)  # a model-exchange unit: the master's integrator
    if configure is not None:
        configure(spec.atol, spec.solver)


def initialize(system: System, scenario: Scenario) -> Dict[str, int]:
    """Steps 2-7 of the call order; returns the number of sweeps per loop component."""
    units = system.units
    _each(units, phase(units, "instantiate"), lambda u: u.inst.instantiate())
    system.bind()
    _each(units, phase(units, "setup"), lambda u: _setup(u, scenario))

    def set_values(u):
        spec = scenario.unit(u.name)
        for section in (spec.parameters, spec.start):
            for var, value in section.items():
                v = u.info.variables[var]
                u.inst.set(v.fmi_type, [v.vr], [value])
    _each(units, "setting parameters and start values", set_values)
    _each(units, phase(units, "enter"), lambda u: u.inst.enter_initialization_mode())

    t0 = scenario.start
    comps = dependency_order([u.name for u in units], [(c.src_unit, c.dst_unit) for c in scenario.connections])
    sweeps = _propagate(system, scenario, comps, t0, loops_only=False)
    _exit_initialization(system, comps, t0)
    # FMUs that compute their outputs only on exit: their loops are swept again, in step mode at t0
    for label, n in _propagate(system, scenario, comps, t0, loops_only=True).items():
        sweeps[label] += n
    # loop members that exited before their upstream units see the final values too
    system.gather()
    _each(units, "setting inputs after initialisation", lambda u: system.set_inputs(u, t0))
    return sweeps


def _propagate(system: System, scenario: Scenario, comps, t0: float, loops_only: bool) -> Dict[str, int]:
    """Step 6: outputs propagated to inputs component by component in dependency order (a
    component with a loop swept until its outputs change by less than INIT_RTOL relative,
    at most INIT_MAX_SWEEPS times); ``loops_only``: the components with a loop alone.
    Returns the sweeps per loop component."""
    sweeps = {}
    try:
        for comp in comps:
            members = [system.unit(n) for n in comp]
            loop = len(comp) > 1 or any(c.src_unit == c.dst_unit == comp[0] for c in scenario.connections)
            if loops_only and not loop:
                continue
            for sweep in range(1, (INIT_MAX_SWEEPS if loop else 1) + 1):  # noqa: B007 - the count is reported
                before = [system.out_bank[k].copy() for k in ("real", "int", "bool")] if loop else None
                for u in members:
                    system.gather_unit(u)
                    system.set_inputs(u, t0)
                    system.get_outputs(u, t0)
                if not loop:
                    break
                after = [system.out_bank[k] for k in ("real", "int", "bool")]
                if all(np.allclose(a, b, rtol=INIT_RTOL, atol=0.0) for a, b in zip(after, before)):
                    break
            if loop:
                sweeps["+".join(comp)] = sweep
    except FmiError as exc:
        raise RunError("initialisation (propagating outputs to inputs)", [exc]) from exc
    return sweeps


def _exit_initialization(system: System, comps, t0: float) -> None:
    """Step 7: exit in dependency order, each unit's inputs taken from the outputs of the
    units that exited before it: FMUs that compute outputs on exit (our pythonfmu units
    do) then hand consistent values downstream (e.g. the arm starts on the path's first
    command). Failures are gathered and raised together."""
    units = system.units
    errors = []
    for comp in comps:
        for u in (system.unit(n) for n in comp):
            if _scope(u) in _fatal_fmus(units):
                continue
            try:
                system.gather_unit(u)
                system.set_inputs(u, t0)
                _mark(u, INITIALISING)
                u.inst.exit_initialization_mode()
                system.get_outputs(u, t0)
            except FmiError as exc:
                errors.append(exc)
    if errors:
        raise RunError(phase(units, "exit"), errors)


def shutdown(system: System, terminate: bool = True) -> List[Exception]:
    """fmi2Terminate every initialised unit that has not failed (also after another unit's
    error or an interrupt: FMI 2.0 allows it in every state after initialisation but
    Error and Fatal), then fmi2FreeInstance; errors returned. Instances of an FMU that
    returned fmi2Fatal get no call at all."""
    errors: List[Exception] = []
    dead = _fatal_fmus(system.units)
    for u in system.units:
        if (terminate and u.inst.component is not None and u.inst.initialized and not u.inst.failed
                and _scope(u) not in dead):
            _mark(u, SHUTTING_DOWN)
            try:
                u.inst.terminate()
            except FmiError as exc:
                errors.append(exc)
    for u in system.units:
        if _scope(u) in dead:
            continue  # freeing an instance after fmi2Fatal is not allowed (and crashed pythonfmu)
        _mark(u, SHUTTING_DOWN)
        try:
            u.inst.free()
        except Exception as exc:  # a crashing free must not hide the run's own error
            errors.append(exc)
    beacon().ints[0] = -1
    return errors
