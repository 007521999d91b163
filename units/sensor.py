"""Sensor: a measured pressure (reservoir P_r or channel P_2) and wrist joint angles.

Each measured quantity u (a channel) goes through the same chain, in this order:

1. **Lag** (the transducer's dynamics), first order with time constant T [s]:

       T x' + x = u,   over a step h with u held:  x(t + h) = u + (x(t) - u) exp(-h / T)

   (exact for the held input; T = 0 is no lag, x = u). At the start x = u (at rest).
2. **Sampling** with period T_s [s] (T_s = 0: every communication step): the output is
   updated at the first communication point at or after each sample instant t_0 + n T_s
   and held in between (sample and hold; the instants are exact when T_s is a multiple of
   the communication step). The first sample is taken at t_0.
3. **Noise**, added at each sample: y = x + sigma w, w ~ N(0, 1) independent per sample,
   sigma [unit of u] the standard deviation. Each channel draws from its own generator
   (numpy PCG64, child k of ``SeedSequence(seed)``), so a seed reproduces a run and the
   noise of one channel does not depend on whether another is read.
4. **Quantisation** with step q [unit of u] (q = 0: none): y <- q round(y / q), so
   |y - (x + sigma w)| <= q / 2 (an ADC's rounding; a 16-bit converter over a 1 MPa range
   has q = 15.3 Pa, over 2 pi rad 9.6e-5 rad).

So for a constant input, after the lag has settled, the samples have mean u and standard
deviation sigma (plus the quantisation's q / sqrt(12) when q is small against sigma).
The generator states are plain attributes of :class:`Sensor`, so an FMU state that
copies the sensor (``UnitSlave`` saves the whole instance) repeats the same noise after
a rollback.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import List, Sequence

import numpy as np

from units.fmu_parameters import replace_from_ports

PRESSURE_SOURCES = ("P_2", "P_r")


def lag_step(x: float, u: float, h: float, time_constant: float) -> float:
    """State [unit of u] of T x' + x = u after h [s] with u held; T = time_constant [s] >= 0."""
    if time_constant <= 0.0:
        return u
    return u + (x - u) * math.exp(-h / time_constant)


def quantise(y: float, quantum: float) -> float:
    """y rounded to the nearest multiple of quantum (0: y unchanged), same unit as y."""
    if quantum <= 0.0:
        return y
    return quantum * round(y / quantum)


@dataclass(frozen=True)
class ChannelParameters:
    """One measured quantity: lag time constant [s], noise standard deviation and
    quantisation step [both in the unit of the quantity]."""

    lag: float = 0.0
    noise: float = 0.0
    quantum: float = 0.0

    def check(self, name: str, unit: str) -> None:
        for field, value, u in (("lag", self.lag, "s"), ("noise", self.noise, unit),
                                ("quantum", self.quantum, unit)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"sensor parameter {name}_{field} must be a finite number >= 0 [{u}], "
                                 f"got {value!r}")


@dataclass(frozen=True)
class SensorParameters:
    """The sensor unit (FMU parameters in brackets).

    pressure_source [pressure_source]: "P_2" (a sensor in the channel at the wrist, the
        pressure that loads the joints) or "P_r" (at the reservoir, the usual place).
    pressure [pressure_lag, pressure_noise, pressure_quantum]: lag 1 ms (a piezoresistive
        transducer's response), no noise, no quantisation by default (an ideal sensor);
        0.1 % of a 1 MPa range is 1 kPa of noise.
    angle [angle_lag, angle_noise, angle_quantum]: the joint encoders of theta8, theta9:
        1 ms, no noise, no quantisation by default.
    sample_period [s]: 0 = a sample at every communication step.
    seed [1]: seed of the noise generators.
    """

    pressure_source: str = "P_2"
    pressure: ChannelParameters = ChannelParameters(lag=1e-3)
    angle: ChannelParameters = ChannelParameters(lag=1e-3)
    sample_period: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.pressure_source not in PRESSURE_SOURCES:
            raise ValueError(f"sensor parameter pressure_source must be one of {PRESSURE_SOURCES}, "
                             f"got {self.pressure_source!r}")
        self.pressure.check("pressure", "Pa")
        self.angle.check("angle", "rad")
        if not (math.isfinite(self.sample_period) and self.sample_period >= 0.0):
            raise ValueError(f"sensor parameter sample_period must be a finite number >= 0 [s], "
                             f"got {self.sample_period!r}")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ValueError(f"sensor parameter seed must be an integer >= 0, got {self.seed!r}")


SENSOR = SensorParameters()
#: flat FMU parameter port -> (SensorParameters field, ChannelParameters field or None)
_CHANNEL_PORTS = {f"{c}_{f}": (c, f) for c in ("pressure", "angle") for f in ("lag", "noise", "quantum")}
PARAMETER_PORTS = {"pressure_source": "pressure_source", "sample_period": "sample_period", "seed": "seed"}


def parameters_from_ports(values, base: SensorParameters = SENSOR) -> SensorParameters:
    """The sensor's parameters from FMU parameter values by port name."""
    channels = {c: getattr(base, c) for c in ("pressure", "angle")}
    for port, (channel, field) in _CHANNEL_PORTS.items():
        if port in values:
            channels[channel] = replace(channels[channel], **{field: float(values[port])})
    return replace(replace_from_ports(base, values, PARAMETER_PORTS), **channels)


class Sensor:
    """Lag, sample and hold, noise and quantisation of several channels (module doc).

    channels: one :class:`ChannelParameters` per measured quantity; inputs0: their values
    at t0 [s] (the lags start at rest there); sample_period [s]; seed [1].
    """

    def __init__(self, channels: Sequence[ChannelParameters], inputs0: Sequence[float], t0: float = 0.0,
                 sample_period: float = 0.0, seed: int = 0):
        if len(channels) != len(inputs0):
            raise ValueError(f"sensor: {len(channels)} channels but {len(inputs0)} start values")
        self.channels = tuple(channels)
        self.t0, self.sample_period = float(t0), float(sample_period)
        children = np.random.SeedSequence(seed).spawn(len(self.channels))
        self.generators = [np.random.Generator(np.random.PCG64(s)) for s in children]
        self.state: List[float] = [float(u) for u in inputs0]
        self.next_sample = 0  # index n of the next sample instant t0 + n T_s
        self.outputs: List[float] = [0.0] * len(self.channels)
        self._sample()

    def _sample(self) -> None:
        for i, (ch, x, gen) in enumerate(zip(self.channels, self.state, self.generators)):
            y = x + ch.noise * float(gen.standard_normal()) if ch.noise > 0.0 else x
            self.outputs[i] = quantise(y, ch.quantum)
        self.next_sample += 1

    def step(self, t: float, h: float, inputs: Sequence[float]) -> List[float]:
        """Advance the lags from t to t + h [s] with the inputs held; sample at t + h if a
        sample instant lies in (t, t + h] (within 1e-9 h). Returns the outputs at t + h."""
        self.state = [lag_step(x, u, h, ch.lag) for x, u, ch in zip(self.state, inputs, self.channels)]
        end = t + h
        if self.sample_period <= 0.0:
            self._sample()
        elif end >= self.t0 + self.next_sample * self.sample_period - 1e-9 * h:
            self._sample()
            # skip instants passed within this step (a sample period shorter than the step)
            self.next_sample = max(self.next_sample,
                                   int(math.floor((end - self.t0) / self.sample_period + 1e-9)) + 1)
        return self.outputs
