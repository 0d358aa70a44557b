"""Disturbance torques d(t) in deg/s^2: equation (25) and other test waveforms.

A scenario lists one or more components; d(t) is their sum.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from firmware_model.config import StrictModel


class Paper25(StrictModel):
    """(25): 0 up to t_on, then 5 sin(pi t) + 4 cos(2 pi t) + 3 cos(3 pi t) sin(2 pi t)."""

    type: Literal["paper_eq25"]
    t_on: float = 10.0
    scale: float = 1.0


class Step(StrictModel):
    type: Literal["step"]
    at: float = Field(ge=0.0)
    amplitude: float


class SineTerm(StrictModel):
    amplitude: float
    freq_hz: float = Field(ge=0.0)
    phase_deg: float = 0.0


class SineSum(StrictModel):
    type: Literal["sine_sum"]
    terms: list[SineTerm] = Field(min_length=1)
    t_on: float = 0.0


class Chirp(StrictModel):
    """Linear chirp from f0 to f1 over [t_on, t_on + duration]."""

    type: Literal["chirp"]
    amplitude: float
    f0_hz: float = Field(ge=0.0)
    f1_hz: float = Field(ge=0.0)
    t_on: float = 0.0
    duration: float = Field(gt=0.0)


class Noise(StrictModel):
    """Gaussian noise, held for `hold` seconds per sample, from a seeded generator."""

    type: Literal["noise"]
    std: float = Field(ge=0.0)
    hold: float = Field(default=0.01, gt=0.0)
    seed: int = 0
    t_on: float = 0.0
    t_end: float = Field(default=600.0, gt=0.0, description="noise is precomputed up to here")


DisturbanceComponent = Annotated[Paper25 | Step | SineSum | Chirp | Noise, Field(discriminator="type")]


def _component(c: DisturbanceComponent) -> Callable[[float], float]:
    if isinstance(c, Paper25):
        t_on, s = c.t_on, c.scale
        pi = math.pi

        def paper(t: float) -> float:
            if t <= t_on:
                return 0.0
            return s * (
                5.0 * math.sin(pi * t) + 4.0 * math.cos(2 * pi * t) + 3.0 * math.cos(3 * pi * t) * math.sin(2 * pi * t)
            )

        return paper
    if isinstance(c, Step):
        at, a = c.at, c.amplitude
        return lambda t: a if t >= at else 0.0
    if isinstance(c, SineSum):
        terms = [(s.amplitude, 2 * math.pi * s.freq_hz, math.radians(s.phase_deg)) for s in c.terms]
        t_on = c.t_on
        return lambda t: 0.0 if t < t_on else sum(a * math.sin(w * t + p) for a, w, p in terms)
    if isinstance(c, Chirp):
        a, f0, t_on, dur = c.amplitude, c.f0_hz, c.t_on, c.duration
        k = (c.f1_hz - c.f0_hz) / c.duration

        def chirp(t: float) -> float:
            tau = t - t_on
            if tau < 0.0 or tau > dur:
                return 0.0
            return a * math.sin(2 * math.pi * (f0 * tau + 0.5 * k * tau * tau))

        return chirp
    samples = np.random.default_rng(c.seed).normal(0.0, c.std, math.ceil(c.t_end / c.hold) + 1).tolist()
    hold, t_on_n, last = c.hold, c.t_on, len(samples) - 1
    return lambda t: 0.0 if t < t_on_n else samples[min(int(t / hold), last)]


def build_disturbance(components: Sequence[DisturbanceComponent]) -> Callable[[float], float]:
    """d(t) as the sum of *components* (zero when there are none)."""
    funcs = [_component(c) for c in components]
    if not funcs:
        return lambda t: 0.0
    if len(funcs) == 1:
        return funcs[0]
    return lambda t: sum(f(t) for f in funcs)
