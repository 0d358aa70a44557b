"""The frames' 8-bit Step, as full step numbers: the one place that unwraps it."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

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


class StreamSteps:
    """The platform step (8-bit) of each valid frame of a stream that triggers control steps.

    A stream whose frames carry a step number (hilrig's Sensor.Step, the binding's `step`)
    gives it. One that carries none is counted: each valid frame is the next step, and a
    frame whose alive counter says frames were lost before it moves on by as many more.
    Every node counting the same frames gets the same numbers, which is all a run needs
    (the START frame says which one is run step 0, see RunStart).
    """

    def __init__(self, signal: str | None) -> None:
        self.signal = signal
        self._count = -1

    @property
    def counted(self) -> bool:
        return self.signal is None

    def raw(self, signals: Mapping[str, Any], lost: int = 0) -> int:
        if self.signal is not None:
            return int(signals[self.signal])
        self._count = (self._count + 1 + lost) % STEP_MODULO
        return self._count

    def next_raw(self, signals: Mapping[str, Any], lost: int, start: RunStart) -> int:
        """As raw, and a counted stream's first frame after START takes the conductor's number from there on."""
        raw = start.renumbered(self.raw(signals, lost))
        if self.signal is None:
            self._count = raw
        return raw


class RunStart:
    """Where run step 0 is on the platform's stream, as the conductor's START says (real time).

    A stream with step numbers: START's Arg is the platform step of run step 0 (mod 256).
    A counted stream shares no numbers, so Arg also says how many frames after the START
    frame run step 0 is (bits 8 and up; the low byte is the step in the conductor's count):
    each node sees the frames in the order the bus carried them, so each finds the same
    frame, and from there numbers the stream as the conductor does.
    """

    def __init__(self, counted: bool) -> None:
        self.counted = counted
        self._arg: int | None = None
        self._renumber = False
        self.origin: int | None = None  # the unwrapped platform step of run step 0, once placed

    @staticmethod
    def arg(counted: bool, s0: int, frames_ahead: int) -> int:
        """START's Arg for run step 0 at (unwrapped) step *s0*, *frames_ahead* frames after the START."""
        return (frames_ahead << 8 | s0 & 0xFF) if counted else s0 & 0xFF

    def started(self, arg: int) -> None:
        self._arg, self.origin, self._renumber = arg, None, self.counted

    @property
    def renumbering(self) -> bool:
        """Whether the next stream frame is a counted stream's first after START (and takes a new number)."""
        return self._renumber and self._arg is not None

    def renumbered(self, raw: int) -> int:
        """The step of a stream frame: for a counted stream's first frame after START, the conductor's number."""
        if not self._renumber or self._arg is None:
            return raw
        self._renumber = False
        return ((self._arg & 0xFF) - (self._arg >> 8) + 1) % STEP_MODULO

    def place(self, k: int) -> int | None:
        """At unwrapped step *k* (in the node's own numbering), the first frame after START: run step 0's step."""
        if self._arg is not None:
            self.origin = k + (self._arg >> 8) - 1 if self.counted else nearest(self._arg & 0xFF, k)
            self._arg = None
        return self.origin
