"""A servo that does not follow its command, told from its position feedback: pure, fixed-step.

A servo that follows, with up to `response_periods` of delay and no overshoot, sits within
the range of the commands of its last `response_periods + 1` periods. Outside that range by
more than `tolerance_deg` for `persist_periods` periods running, it is not following: stuck
while the command moved on, reversed, cut short of its travel, or slewing slower than the
command asks. It is detected `persist_periods` periods after its position leaves the range:
for a stuck servo, once the command has moved `tolerance_deg` away for `response_periods`.

A servo that follows only slowly, or a fault that happens to keep it within range (stuck
where the command stays), is not told; neither is a feedback that lies.
"""

from __future__ import annotations

from collections import deque

from pydantic import Field

from firmware_model.config import StrictModel


class ServoCheckConfig(StrictModel):
    """The servo-feedback check of the controller's input guard (where the binding has feedback)."""

    enabled: bool = True
    response_periods: int = Field(default=5, ge=0, le=1000, description="the servo's delay and lag, periods")
    tolerance_deg: float = Field(default=0.5, gt=0.0, description="how far outside its recent commands it may be")
    persist_periods: int = Field(default=3, ge=1, le=1000, description="periods running outside that are a fault")


class ServoFollowCheck:
    """Once a period, `update` with the command sent last and the feedback now: True while not following."""

    def __init__(self, config: ServoCheckConfig) -> None:
        self.cfg = config
        self.reset()

    def reset(self) -> None:
        self._commands: deque[float] = deque(maxlen=self.cfg.response_periods + 1)
        self._outside = 0
        #: How far outside its recent commands the feedback was, deg (0 inside): a term for telemetry.
        self.excess_deg = 0.0

    def update(self, command: float, feedback: float | None) -> bool:
        c = self.cfg
        self._commands.append(command)
        if not c.enabled or feedback is None or len(self._commands) <= c.response_periods:
            self._outside, self.excess_deg = 0, 0.0
            return False
        lo, hi = min(self._commands), max(self._commands)
        self.excess_deg = max(lo - feedback, feedback - hi, 0.0)
        self._outside = self._outside + 1 if self.excess_deg > c.tolerance_deg else 0
        return self._outside >= c.persist_periods
