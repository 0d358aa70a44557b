"""The tail-rotor servo: command saturation, slew-rate limit, first-order lag, delay.

Each integration substep: the commanded position (saturated) is tracked by a first-
order lag, exact for a held input; the move per substep is then cut to the rate limit.
`delay_samples` holds the command back by whole control samples (transport delay).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from pydantic import Field, model_validator

from firmware_model.config import StrictModel


class ServoConfig(StrictModel):
    limits: tuple[float, float] = Field(default=(-30.0, 30.0), description="mechanical range, deg")
    rate_limit: float | None = Field(default=None, gt=0.0, description="max slew, deg/s; none = unlimited")
    time_constant: float = Field(default=0.0, ge=0.0, description="first-order lag, s; 0 = none")
    delay_samples: int = Field(default=0, ge=0, le=100, description="extra command delay, samples")
    initial: float = Field(default=9.16, description="position at power-up, deg (the upper-branch trim)")
    failsafe: float | None = Field(default=None, description="position held on watchdog; default: initial")

    @model_validator(mode="after")
    def _ordered(self) -> ServoConfig:
        if not self.limits[0] < self.limits[1]:
            raise ValueError(f"limits must be [low, high] with low < high, got {list(self.limits)}")
        return self


@dataclass(frozen=True, slots=True)
class ServoOverride:
    """A mechanical fault in force (hilrig.faults): what the servo does instead of its config."""

    stuck: bool = False
    limits: tuple[float, float] | None = None
    rate_limit: float | None = None
    reversed_about: float | None = None


class Servo:
    def __init__(self, cfg: ServoConfig, initial: float) -> None:
        self.cfg = cfg
        self._initial = initial
        self.override: ServoOverride | None = None
        self.reset()

    def reset(self) -> None:
        lo, hi = self.cfg.limits
        self.position = min(max(self._initial, lo), hi)
        self._queue: deque[float] = deque([self.position] * self.cfg.delay_samples)

    def command(self, u: float) -> float:
        """Accept the command of this sample; return the one that acts now (after delay)."""
        if not self.cfg.delay_samples:
            return u
        self._queue.append(u)
        return self._queue.popleft()

    @property
    def instant(self) -> bool:
        """Whether the servo reaches its target within any substep: no lag and no rate limit."""
        o = self.override
        return self.cfg.time_constant == 0.0 and self.cfg.rate_limit is None and (o is None or o.rate_limit is None)

    def move(self, target: float, dt: float) -> float:
        """Move toward *target* over *dt*; return the new position."""
        o = self.override
        lo, hi = self.cfg.limits
        rl = self.cfg.rate_limit
        if o is not None:
            if o.stuck:
                return self.position
            if o.reversed_about is not None:
                target = 2.0 * o.reversed_about - target
            if o.limits is not None:
                lo, hi = max(lo, o.limits[0]), min(hi, o.limits[1])
            if o.rate_limit is not None:
                rl = o.rate_limit if rl is None else min(rl, o.rate_limit)
        target = min(max(target, lo), hi)
        tc = self.cfg.time_constant
        new = target if tc == 0.0 else self.position + (1.0 - math.exp(-dt / tc)) * (target - self.position)
        if rl is not None:
            step = rl * dt
            new = min(max(new, self.position - step), self.position + step)
        self.position = new
        return new
