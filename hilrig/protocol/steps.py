"""The frames' 8-bit Step, as full step numbers: the one place that unwraps it."""

from __future__ import annotations

STEP_MODULO = 256


def nearest(raw: int, around: int) -> int:
    """The step congruent to *raw* (mod 256) nearest *around*."""
    delta = (raw - around) % STEP_MODULO
    return around + delta - STEP_MODULO if delta > STEP_MODULO // 2 else around + delta


class StepClock:
    """Unwraps a stream's 8-bit Step into a running step number, from the first one seen."""

    def __init__(self) -> None:
        self.current = -1

    def advance(self, raw: int) -> int:
        """The next step of the stream (a frame that always moves forward, such as Sensor)."""
        self.current = raw if self.current < 0 else self.current + (raw - self.current) % STEP_MODULO
        return self.current

    def near(self, raw: int) -> int:
        """The step congruent to *raw* nearest the current one (an answer to a recent frame)."""
        return nearest(raw, max(self.current, 0))
