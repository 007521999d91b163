"""Flow controller: the law, its clipping, and the closed-loop fixed point with the extruder."""
from __future__ import annotations

from dataclasses import replace

import pytest

from units.extruder import EXTRUDER, Extruder
from units.flow_controller import FlowControllerParameters, closed_loop_flow, control_flow

Q_REF = 2e-9


def test_law_by_hand():
    # f Q_ref + k (Q_ref - Q_out) = 1 * 2 + 3 * (2 - 1.5) = 3.5 (x 1e-9)
    assert control_flow(2e-9, 1.5e-9, gain=3.0, feedforward=1.0) == pytest.approx(3.5e-9, rel=1e-14)
    assert control_flow(2e-9, 1.5e-9, gain=3.0, feedforward=0.0) == pytest.approx(1.5e-9, rel=1e-14)


def test_clipping_and_retraction():
    # overshoot: 1 * 1 + 5 * (1 - 3) = -9 (x 1e-9)
    assert control_flow(1e-9, 3e-9, gain=5.0) == 0.0
    assert control_flow(1e-9, 3e-9, gain=5.0, allow_retraction=True) == pytest.approx(-9e-9, rel=1e-14)
    assert control_flow(0.0, 1e-9, gain=5.0) == 0.0


@pytest.mark.parametrize("field", ["gain", "feedforward"])
def test_bad_gain_is_named(field):
    with pytest.raises(ValueError, match=rf"{field} .*\[1\]"):
        FlowControllerParameters(**{field: -1.0})


def closed_loop(model, gain, feedforward, duration=60.0, h=0.01):
    """Sampled loop: the controller sees Q_out at the start of each step (zero-order hold)."""
    ext = Extruder(replace(EXTRUDER, resistance_model=model))
    for _ in range(int(round(duration / h))):
        ext.step(control_flow(Q_REF, ext.Q_out, gain, feedforward), h)
    return ext


@pytest.mark.parametrize("model,gain,feedforward", [
    ("linear", 5.0, 1.0), ("linear", 5.0, 0.0), ("linear", 2.0, 0.5),
    ("nonlinear", 5.0, 1.0), ("nonlinear", 5.0, 0.0),
])
def test_closed_loop_fixed_point(model, gain, feedforward):
    """At steady state Q_out = Q_in (mass balance) and Q_in = f Q_ref + k (Q_ref - Q_out):
    Q_out = (f + k) / (1 + k) Q_ref."""
    expected = (feedforward + gain) / (1 + gain) * Q_REF
    assert closed_loop_flow(Q_REF, gain, feedforward) == pytest.approx(expected, rel=1e-14)
    ext = closed_loop(model, gain, feedforward, duration=40.0, h=0.05)
    assert ext.Q_out == pytest.approx(expected, rel=1e-6)
    assert ext.Q_prime == pytest.approx(expected, rel=1e-6)


def test_closed_loop_is_faster_than_open_loop():
    """With k = 5 the loop settles within 10 s, where the open loop needs tens of seconds."""
    ext = closed_loop("linear", 5.0, 1.0, duration=10.0)
    assert ext.Q_out == pytest.approx(Q_REF, rel=2e-2)
    open_loop = Extruder(EXTRUDER)
    for _ in range(500):
        open_loop.step(Q_REF, 0.01)
    assert open_loop.Q_out < 0.5 * Q_REF


def test_fmu_direct_feedthrough(fmu_dir, open_fmu):
    """Q_in follows Q_out as soon as it is set, without a step (algebraic unit)."""
    opened = open_fmu(fmu_dir / "flow_controller.fmu", "fc")
    fmu, vr = opened.slave, opened.vr
    fmu.setReal([vr["gain"]], [4.0])
    fmu.exitInitializationMode()
    fmu.setReal(opened.refs("Q_ref", "Q_out"), [2e-9, 1e-9])
    assert fmu.getReal([vr["Q_in"]])[0] == pytest.approx(2e-9 + 4.0 * 1e-9, rel=1e-14)
    fmu.doStep(0.0, 0.01)
    fmu.setReal([vr["Q_out"]], [4e-9])  # 2 + 4 (2 - 4) < 0: clipped
    assert fmu.getReal([vr["Q_in"]])[0] == 0.0
    fmu.terminate()
