"""The sensor unit against its parameters: lag, sampling, noise statistics, quantisation,
reproducible noise (and its rollback through the FMU state), bad parameters named.

Expected values come from the definitions: a first-order lag T x' + x = u answers a unit
step with 1 - exp(-t / T); N independent N(0, sigma^2) samples have a mean within
4 sigma / sqrt(N) of 0 and a standard deviation within 4 sigma / sqrt(2 N) of sigma (the
standard error of the sample standard deviation), and lag-1 autocorrelation within
4 / sqrt(N) of 0 (each a 4-standard-error band: a wrong scale or a correlated generator
fails by far more).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tests.helpers import unit_fmus
from units.sensor import ChannelParameters, Sensor, SensorParameters, lag_step, quantise

H = 1e-3


def run(channel, inputs, n, h=H, sample_period=0.0, seed=0):
    s = Sensor((channel,), (inputs(0.0),), sample_period=sample_period, seed=seed)
    out = [s.outputs[0]]
    for k in range(n):
        out.append(s.step(k * h, h, (inputs((k + 1) * h),))[0])
    return np.array(out)


@pytest.mark.parametrize("T", [0.002, 0.05])
def test_lag_answers_a_step_with_its_time_constant(T):
    y = run(ChannelParameters(lag=T), lambda t: 0.0 if t == 0.0 else 1.0, 200)
    t = np.arange(201) * H
    # the input is 1 from the first step on (held over each step): x = 1 - exp(-t/T)
    np.testing.assert_allclose(y, 1.0 - np.exp(-t / T), rtol=0, atol=1e-14)


def test_no_lag_passes_the_input_at_the_step_end():
    y = run(ChannelParameters(), lambda t: math.sin(t), 10)
    np.testing.assert_array_equal(y, np.sin(np.arange(11) * H))


@pytest.mark.parametrize("sigma", [1.0e3, 2.5e-3])
def test_noise_has_the_given_mean_and_standard_deviation_and_no_memory(sigma):
    u, n = 2.0e5 if sigma > 1 else 1.3, 40000
    y = run(ChannelParameters(noise=sigma), lambda t: u, n, seed=11)[1:] - u
    assert abs(y.mean()) < 4 * sigma / math.sqrt(n)
    assert abs(y.std() - sigma) < 4 * sigma / math.sqrt(2 * n)
    r1 = np.corrcoef(y[:-1], y[1:])[0, 1]
    assert abs(r1) < 4 / math.sqrt(n)


def test_quantisation_rounds_to_the_step():
    q = 15.3
    y = run(ChannelParameters(quantum=q), lambda t: 1e5 + 7e4 * t, 1000)
    exact = 1e5 + 7e4 * np.arange(1001) * H
    assert np.all(np.abs(y - exact) <= q / 2 * (1 + 1e-12))
    np.testing.assert_allclose(y / q, np.round(y / q), rtol=0, atol=1e-9)
    assert quantise(1.26, 0.0) == 1.26 and quantise(-7.6, 1.0) == -8.0


def test_noise_and_quantisation_together_keep_the_mean():
    sigma, q, u, n = 10.0, 4.0, 101.3, 40000   # quantisation noise adds q^2 / 12 to the variance
    y = run(ChannelParameters(noise=sigma, quantum=q), lambda t: u, n, seed=5)[1:]
    assert abs(y.mean() - u) < 4 * math.sqrt(sigma ** 2 + q ** 2 / 12) / math.sqrt(n)


def test_sample_and_hold_at_the_sample_period():
    T, Ts = 0.01, 5 * H
    y = run(ChannelParameters(lag=T), lambda t: 0.0 if t == 0.0 else 1.0, 40, sample_period=Ts)
    for k in range(41):
        last_sample = (k // 5) * 5          # samples at 0, 5 h, 10 h, ...: held in between
        expected = 1.0 - math.exp(-last_sample * H / T)
        assert y[k] == pytest.approx(expected, abs=1e-14), k


def test_same_seed_same_noise_and_channels_independent():
    a = run(ChannelParameters(noise=1.0), lambda t: 0.0, 100, seed=3)
    b = run(ChannelParameters(noise=1.0), lambda t: 0.0, 100, seed=3)
    c = run(ChannelParameters(noise=1.0), lambda t: 0.0, 100, seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # the first channel's noise does not depend on whether the second one has any
    for other in (ChannelParameters(), ChannelParameters(noise=0.5)):
        s = Sensor((ChannelParameters(noise=1.0), other), (0.0, 0.0), seed=3)
        first = [s.outputs[0]] + [s.step(k * H, H, (0.0, 0.0))[0] for k in range(100)]
        np.testing.assert_array_equal(first, a)


def test_lag_step_is_exact_for_a_held_input():
    # two half steps equal one whole step (the exact solution composes)
    x = lag_step(lag_step(0.3, 1.0, 0.5e-3, 2e-3), 1.0, 0.5e-3, 2e-3)
    assert x == pytest.approx(lag_step(0.3, 1.0, 1e-3, 2e-3), rel=1e-15)


@pytest.mark.parametrize("bad, name", [(dict(pressure_source="P_1"), "pressure_source"),
                                       (dict(pressure=ChannelParameters(noise=-1.0)), "pressure_noise"),
                                       (dict(angle=ChannelParameters(lag=float("nan"))), "angle_lag"),
                                       (dict(sample_period=-1e-3), "sample_period")])
def test_bad_parameters_are_named(bad, name):
    with pytest.raises(ValueError, match=name):
        SensorParameters(**bad)


def test_fmu_rollback_repeats_the_noise(fmu_dir, open_fmu):
    """fmi2GetFMUstate / fmi2SetFMUstate: the generator is part of the state, so the noisy
    samples after a restore are the same, bit for bit."""
    o = open_fmu(unit_fmus.fmu_path("sensor", fmu_dir), "sensor_noise")
    s = o.slave
    s.setReal(o.refs("pressure_noise", "angle_noise", "P_2"), [1e3, 1e-3, 2.3e5])
    s.exitInitializationMode()
    out = o.refs("P_meas", "theta8_meas", "theta9_meas")
    for k in range(3):
        s.doStep(k * H, H)
    state = s.getFMUstate()
    first = []
    for k in range(3, 6):
        s.doStep(k * H, H)
        first.append(s.getReal(out))
    s.setFMUstate(state)
    second = []
    for k in range(3, 6):
        s.doStep(k * H, H)
        second.append(s.getReal(out))
    assert first == second
    assert len({row[0] for row in first}) == 3   # the noise is on: the samples differ


def test_fmu_outputs_change_only_in_do_step(fmu_dir, open_fmu):
    """No direct feedthrough (FEEDTHROUGH = {}): setting inputs leaves the outputs."""
    from units.sensor_fmu import SensorUnit

    assert SensorUnit.FEEDTHROUGH == {}
    o = open_fmu(unit_fmus.fmu_path("sensor", fmu_dir), "sensor_ft")
    s = o.slave
    s.setReal(o.refs("pressure_lag", "angle_lag"), [0.0, 0.0])
    s.exitInitializationMode()
    out = o.refs("P_meas", "theta8_meas", "theta9_meas")
    s.doStep(0.0, H)
    before = s.getReal(out)
    s.setReal(o.refs("P_2", "P_r", "theta8", "theta9"), [3e5, 4e5, 0.7, -0.2])
    assert s.getReal(out) == before
    s.doStep(H, H)
    assert s.getReal(out) == [3e5, 0.7, -0.2]
