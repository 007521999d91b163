"""FMU state save/restore (fmi2GetFMUstate / fmi2SetFMUstate), which strong coupling needs.

For every unit in units.catalogue.ADAPTERS: step, save, step A (twice), restore, step A
again (twice): the outputs after the repeated steps must be identical bit for bit. A
unit keeping physics state outside what UnitSlave saves would fail here. Units without
physics state (coupling, flow controller, path) pass that even if a restore does
nothing, so a second test sets inputs after the save and checks the restore reverts them.
"""
from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import unit_fmus

#: a plausible nonzero input per SI unit, so the units do something during the steps
INPUT_VALUE = {"rad": 0.3, "rad/s": 0.05, "rad/s2": 0.01, "m": 0.02, "m/s": 1e-3, "m/s2": 1e-4,
               "m3/s": 2e-9, "Pa": 2e5, "N.m": -1e-4, "1": 0.5}
H = 1e-3


def _reals(md, causality):
    return [v for v in md.modelVariables if v.type == "Real" and v.causality == causality]


@pytest.mark.parametrize("unit", sorted(unit_fmus.ADAPTERS))
def test_save_restore_reproduces_steps_bit_for_bit(fmu_dir, open_fmu, unit):
    opened = open_fmu(unit_fmus.fmu_path(unit, fmu_dir), f"{unit}_state")
    md, slave = opened.md, opened.slave
    slave.exitInitializationMode()
    assert md.coSimulation.canGetAndSetFMUstate, f"{unit}.fmu must declare canGetAndSetFMUstate"
    inputs = _reals(md, "input")
    observed = _reals(md, "output") + _reals(md, "local")
    in_vr = [v.valueReference for v in inputs]
    out_vr = [v.valueReference for v in observed]

    def set_inputs(scale):
        slave.setReal(in_vr, [scale * INPUT_VALUE.get(v.unit, 0.1) for v in inputs])

    t = 0.0
    for k in range(3):  # some history before the save
        set_inputs(1.0 + 0.1 * k)
        slave.doStep(t, H)
        t += H
    state = slave.getFMUstate()
    first = []
    for scale in (1.3, 0.7):  # step A, then step B: both repeated after the restore
        set_inputs(scale)
        slave.doStep(t + len(first) * H, H)
        first.append(np.array(slave.getReal(out_vr)))
    slave.setFMUstate(state)
    second = []
    for scale in (1.3, 0.7):
        set_inputs(scale)
        slave.doStep(t + len(second) * H, H)
        second.append(np.array(slave.getReal(out_vr)))
    slave.freeFMUstate(state)
    slave.terminate()
    for a, b in zip(first, second):
        assert a.tobytes() == b.tobytes(), (
            f"{unit}: outputs after restore differ: "
            f"{[(v.name, x, y) for v, x, y in zip(observed, a, b) if x != y]}")


@pytest.mark.parametrize("unit", sorted(unit_fmus.ADAPTERS))
def test_restore_reverts_values_set_after_the_save(fmu_dir, open_fmu, unit):
    """The units without physics state too: a restore brings back the saved inputs and
    outputs (read without a step), and a step after it sees the saved inputs, not the
    ones set after the save."""
    opened = open_fmu(unit_fmus.fmu_path(unit, fmu_dir), f"{unit}_revert")
    md, slave = opened.md, opened.slave
    if "dwell" in opened.vr:  # the path: move from the start, so its outputs change per step
        slave.setReal(opened.refs("dwell"), [0.0])
    slave.exitInitializationMode()
    inputs = _reals(md, "input")
    in_vr = [v.valueReference for v in inputs]
    out_vr = [v.valueReference for v in _reals(md, "output")]
    values = [INPUT_VALUE.get(v.unit, 0.1) for v in inputs]
    slave.setReal(in_vr, values)
    slave.doStep(0.0, H)
    saved = slave.getReal(in_vr + out_vr)
    state = slave.getFMUstate()

    slave.setReal(in_vr, [1.9 * x for x in values])  # set after the save
    slave.doStep(H, H)
    assert slave.getReal(in_vr + out_vr) != saved, f"{unit}: nothing changed after the save"
    slave.setFMUstate(state)
    assert slave.getReal(in_vr + out_vr) == saved, f"{unit}: the restore did not revert inputs and outputs"
    slave.doStep(H, H)
    after_restore = np.array(slave.getReal(out_vr))

    slave.setFMUstate(state)
    slave.setReal(in_vr, values)  # the same step with the saved inputs set explicitly
    slave.doStep(H, H)
    reference = np.array(slave.getReal(out_vr))
    slave.freeFMUstate(state)
    slave.terminate()
    assert after_restore.tobytes() == reference.tobytes(), (
        f"{unit}: the step after the restore did not use the saved inputs")
