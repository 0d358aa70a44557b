"""A servo that does not follow its command, told from its position feedback: pure, fixed-step.

A model of the servo as the platform declares it (delay, first-order lag, slew limit,
travel) is run on the commands; the feedback must stay within `tolerance_deg` of where the
model was over the last `slack_periods` (feedback and command are timed a period or two
apart, by the bus and the mode). Off by more for `persist_periods` running, the servo is
not following: stuck while the command moved on, reversed, cut short of its travel, or
slewing slower than declared. A stuck servo is seen once the model has moved
`tolerance_deg` away, and `persist_periods` later.

A fault that keeps the servo where the model is (stuck where the command stays) is not
told, nor is a feedback that lies; a servo slower than its declaration is a false alarm:
declare it (hilrig.scenario fills the model from the scenario's `servo:`).
"""

from __future__ import annotations

import math
from collections import deque

from pydantic import Field

from firmware_model.config import StrictModel


class ServoCheckConfig(StrictModel):
    """The servo-feedback check of the controller's input guard (where the binding has feedback)."""

    enabled: bool = True
    delay_periods: int = Field(default=0, ge=0, le=1000, description="the command's delay to the servo, periods")
    time_constant_s: float = Field(default=0.0, ge=0.0, description="the servo's first-order lag, s")
    rate_limit_deg_s: float | None = Field(default=None, gt=0.0, description="its slew limit, deg/s")
    limits: tuple[float, float] | None = Field(default=None, description="its travel, deg")
    slack_periods: int = Field(
        default=3, ge=0, le=1000, description="feedback and model may be this far apart: the rig's command latency"
    )
    tolerance_deg: float = Field(default=0.5, gt=0.0, description="how far from the model it may be")
    persist_periods: int = Field(default=3, ge=1, le=1000, description="periods running off the model that are a fault")


class ServoFollowCheck:
    """Once a period, `update` with the command sent last and the feedback now: True while not following."""

    def __init__(self, config: ServoCheckConfig, dt: float) -> None:
        self.cfg = config
        self.dt = dt
        self._alpha = 1.0 - math.exp(-dt / config.time_constant_s) if config.time_constant_s > 0.0 else 1.0
        self.reset()

    def reset(self) -> None:
        self._model: float | None = None
        self._queue: deque[float] = deque()
        self._recent: deque[float] = deque(maxlen=self.cfg.slack_periods + 1)
        self._outside = 0
        #: How far the feedback was from the model, deg: a term for telemetry.
        self.excess_deg = 0.0

    def _advance(self, command: float) -> float:
        """The model one period on, with *command* sent now: where the servo should be."""
        c = self.cfg
        assert self._model is not None
        self._queue.append(command)
        target = self._queue.popleft() if len(self._queue) > c.delay_periods else self._model
        if c.limits is not None:
            target = min(max(target, c.limits[0]), c.limits[1])
        move = (target - self._model) * self._alpha
        if c.rate_limit_deg_s is not None:
            step = c.rate_limit_deg_s * self.dt
            move = min(max(move, -step), step)
        self._model += move
        return self._model

    def update(self, command: float, feedback: float | None) -> bool:
        c = self.cfg
        if not c.enabled:
            return False
        if self._model is not None:
            self._recent.append(self._advance(command))  # every period, feedback or not
        if feedback is None or not math.isfinite(feedback):
            self._outside, self.excess_deg = 0, 0.0
            return False
        if self._model is None:
            self._model = feedback  # the model starts where the servo is
            self._recent.append(self._advance(command))
        self.excess_deg = min(abs(feedback - p) for p in self._recent)
        self._outside = self._outside + 1 if self.excess_deg > c.tolerance_deg else 0
        return self._outside >= c.persist_periods
