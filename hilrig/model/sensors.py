"""Sensor models: a yaw-angle encoder and a yaw-rate gyro.

Each samples the true value at its own rate and holds it (zero-order hold), then adds
bias and Gaussian noise from a seeded generator and quantises to its resolution.
Readings are deterministic for a given seed.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from firmware_model.config import StrictModel


class SensorConfig(StrictModel):
    rate_hz: float | None = Field(default=None, gt=0.0, description="sample rate; default: every read is fresh")
    resolution: float = Field(default=0.0, ge=0.0, description="quantisation step; 0 = none")
    noise_std: float = Field(default=0.0, ge=0.0)
    bias: float = 0.0
    seed: int = 0


class Sensor:
    """One channel: read(t, true_value) gives what the sensor reports at time t."""

    def __init__(self, cfg: SensorConfig) -> None:
        self.cfg = cfg
        self._period = 1.0 / cfg.rate_hz if cfg.rate_hz else 0.0
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.cfg.seed)
        self._next_sample_t = -math.inf
        self._held = 0.0

    def _measure(self, value: float) -> float:
        c = self.cfg
        v = value + c.bias
        if c.noise_std > 0.0:
            v += float(self._rng.normal(0.0, c.noise_std))
        if c.resolution > 0.0:
            v = round(v / c.resolution) * c.resolution
        return v

    def read(self, t: float, true_value: float) -> float:
        if self._period == 0.0:
            return self._measure(true_value)
        if t + 1e-12 >= self._next_sample_t:
            self._held = self._measure(true_value)
            base = max(self._next_sample_t, t) if math.isfinite(self._next_sample_t) else t
            self._next_sample_t = base + self._period
        return self._held


class SensorsConfig(StrictModel):
    encoder: SensorConfig = SensorConfig()
    gyro: SensorConfig = SensorConfig()
