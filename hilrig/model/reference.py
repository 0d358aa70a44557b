"""The reference of section 4: steps in phi_c, passed through 0.8 / (s + 0.8).

The filter is discretised exactly (zero-order hold on phi_c): for a first-order lag the
zero-order hold has a closed form, phi_d[k+1] = e^(-a Ts) phi_d[k] + (1 - e^(-a Ts)) phi_c[k],
what scipy's cont2discrete gives (tests/test_reference_and_disturbance.py). Written out, it
spares the conductor importing scipy.signal as it starts: 1.8 to 2.5 s on this VM today.
The filter's state is phi_d and its derivative is -a phi_d + a phi_c, so the reference
rate comes from the same state, with no numerical differencing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field, model_validator

from firmware_model.config import StrictModel


class ReferenceConfig(StrictModel):
    initial: float = Field(default=10.0, description="phi_c before the first switch, deg")
    steps: list[tuple[float, float]] = Field(
        default=[(20.0, 15.0), (40.0, 25.0)], description="[time s, new phi_c deg] pairs, phi_c holds after t"
    )
    filter_pole: float = Field(default=0.8, gt=0.0, description="a of a / (s + a), rad/s")
    start: float | None = Field(default=None, description="phi_d(0); default: phi_c(0)")

    @model_validator(mode="after")
    def _steps_sorted(self) -> ReferenceConfig:
        times = [t for t, _ in self.steps]
        if times != sorted(times):
            raise ValueError("steps must be in increasing time order")
        return self


@dataclass(frozen=True)
class Reference:
    """Sampled reference: phi_d[k] and its rate at t = k Ts."""

    t: np.ndarray
    command: np.ndarray
    angle: np.ndarray
    rate: np.ndarray


def command_at(cfg: ReferenceConfig, t: np.ndarray) -> np.ndarray:
    """phi_c(t): the paper switches when t exceeds a step time (t <= 20 is still 10)."""
    c = np.full_like(t, cfg.initial, dtype=float)
    for t_step, value in cfg.steps:
        c[t > t_step + 1e-12] = value
    return c


def sample_reference(cfg: ReferenceConfig, sample_time: float, n: int) -> Reference:
    """phi_d and its rate at the n sample instants k Ts, k = 0 .. n-1."""
    a = cfg.filter_pole
    ad_f = math.exp(-a * sample_time)  # the zero-order hold of a / (s + a), exactly
    bd_f = -math.expm1(-a * sample_time)  # 1 - e^(-a Ts), without the cancellation at small a Ts
    t = np.arange(n) * sample_time
    cmd = command_at(cfg, t)
    x = np.empty(n)
    x[0] = cfg.initial if cfg.start is None else cfg.start
    for k in range(n - 1):
        x[k + 1] = ad_f * x[k] + bd_f * cmd[k]
    # The command that drives the filter over [kTs, (k+1)Ts) is cmd[k]; the rate at kTs
    # is the filter's right derivative there.
    rate = -a * x + a * cmd
    return Reference(t=t, command=cmd, angle=x, rate=rate)
