"""The frames' 8-bit Step, as full step numbers: the one place that unwraps it."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

STEP_MODULO = 256


def wrap(step: int) -> int:
    """The 8-bit Step a frame carries for step number *step*."""
    return step % STEP_MODULO


def after(raw: int, n: int = 1) -> int:
    """The 8-bit Step *n* steps after *raw* (before it, for n < 0)."""
    return (raw + n) % STEP_MODULO


def ahead(raw: int, last: int) -> int:
    """How many steps 8-bit *raw* is past 8-bit *last*, 0 to 255."""
    return (raw - last) % STEP_MODULO


def newer(raw: int, last: int | None) -> bool:
    """Whether 8-bit *raw* is after *last* (None: nothing yet), within half the Step's range."""
    return last is None or 0 < ahead(raw, last) <= STEP_MODULO // 2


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


class Answers:
    """Each step's trigger frame and the first frame answering it, paired by receive stamp.

    Either may be read first. On these 2-vCPU hosts a socket is now and then handed a frame
    before one stamped a few microseconds earlier by another sender: each CPU delivers the
    datagrams its own senders queued. In 3 lockstep runs of 12 s (about 9600 frames each)
    the logger read 9, 4 and 1 frames before one stamped up to 6 us earlier, and in a clean
    CI run the monitor paired 1198 of its 1200 commands with their sensor frame, the log's
    replay all 1200. An answer stamped *before* its trigger really came first: a controller
    on its own timer commanded before the platform's late frame (a negative response).
    """

    def __init__(self) -> None:
        #: Step -> its trigger's stamp, for the triggers not answered yet.
        self._waiting: dict[int, float] = {}
        self._early: dict[int, float] = {}  # step -> its answer's stamp, for answers read before their trigger
        self.last = -1  # the latest trigger's step

    def trigger(self, k: int, t: float) -> float | None:
        """Step *k*'s trigger, stamped *t*: the response if its answer was read first, else None.

        A trigger repeated for a step already read is not a new one.
        """
        if k <= self.last:
            return None
        self.last = k
        answered = self._early.pop(k, None)
        if answered is not None:
            return answered - t
        self._waiting[k] = t
        return None

    def answer(self, k: int, t: float) -> float | None:
        """An answer to step *k*, stamped *t*: the response if it is the first to a trigger read, else None.

        An answer to a step beyond the latest trigger waits for it; any other is a repeat.
        """
        sent = self._waiting.pop(k, None)
        if sent is not None:
            return t - sent
        if k > self.last:
            self._early.setdefault(k, t)
        return None

    def forget(self, k: int) -> None:
        """Step *k*'s trigger is not to be paired: an answer to it that comes later is a repeat."""
        self._waiting.pop(k, None)

    def expire(self, before: int) -> dict[int, float]:
        """Forget the steps before *before*: returns the triggers among them never answered (step -> stamp)."""
        self._early = {k: t for k, t in self._early.items() if k >= before}
        gone = {k: t for k, t in self._waiting.items() if k < before}
        for k in gone:
            del self._waiting[k]
        return gone
