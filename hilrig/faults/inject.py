"""Carrying faults out: a node's book of scheduled faults, and the injectors that act on them.

A `FaultBook` holds the faults one node owns, each scheduled for a span of steps (by
the conductor's FaultSchedule frames, or straight from the scenario offline), and logs
what it injected. Three injectors read it, each at the place where the fault acts:

- `SensorFaults` on what the sensors report (the plant emulator, before encoding);
- `ServoFaults` on the servo's mechanics (the plant emulator's servo model);
- `FrameFaults` on the frames a node sends: dropped, corrupted, counters tampered with,
  replayed, duplicated, truncated. It says whether the step's genuine frame went out
  intact: in lockstep a node that broke it says so with a LockstepSkip frame, and the
  lockstep clock steps past the missed cycle instead of waiting for an answer.

Everything random is drawn from a generator seeded by the fault's seed and index, in
step order, so a lockstep run and an offline run inject the same faults.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import can
import numpy as np
from pydantic import BaseModel

from hilrig.faults.spec import (
    Babble,
    Bias,
    BusLoad,
    Corrupt,
    CounterFreeze,
    CounterRandom,
    CounterSkip,
    CounterValue,
    Delay,
    Drop,
    Duplicate,
    ErrorFrames,
    FaultSpec,
    Frozen,
    Garbage,
    MessageFault,
    Noise,
    OutOfRange,
    Overrun,
    Owner,
    Reorder,
    Replay,
    ServoReversed,
    ServoSaturated,
    ServoSlowed,
    ServoStuck,
    Slow,
    Stuck,
    WrongDlc,
)
from hilrig.model.emulator import SensorSample
from hilrig.model.servo import Servo, ServoOverride
from hilrig.protocol.busload import frame_bits
from hilrig.protocol.codec import Codec
from hilrig.protocol.e2e import COUNTER_MODULO


@dataclass(frozen=True, slots=True)
class Scheduled:
    """A fault and the steps it spans: [first, first + steps), or to the end when steps is None."""

    index: int
    spec: FaultSpec
    first: int
    steps: int | None

    def active(self, k: int) -> bool:
        return k >= self.first and (self.steps is None or k < self.first + self.steps)


def faulted_steps(specs: Sequence[FaultSpec], dt: float, target: str) -> Callable[[int], bool]:
    """Whether run step j has one of the rig's own frame faults on side *target* (Sensor or ServoCommand).

    The nodes that judge the exchange (the emulator's deadline, the conductor's count of
    unanswered frames) do not blame a peer for a cycle the rig itself broke: the fault's
    record says what happened there. A fault on a rig's gyro message is on the sensor side.
    """
    spans = [span_of(f, dt) for f in specs if isinstance(f, MessageFault) and f.side == target]

    def faulted(j: int) -> bool:
        return any(first <= j and (steps is None or j < first + steps) for first, steps in spans)

    return faulted


def span_of(spec: FaultSpec, dt: float) -> tuple[int, int | None]:
    """The first step and the number of steps of *spec* at period *dt*."""
    first = round(spec.start / dt)
    steps = None if spec.duration is None else max(1, round(spec.duration / dt))
    return first, steps


class Injected(BaseModel):
    """What a node injected for one scenario fault: at which run steps, and how many times."""

    index: int
    first_step: int | None = None
    last_step: int | None = None
    count: int = 0

    def hit(self, k: int) -> None:
        if self.first_step is None:
            self.first_step = k
        self.last_step = k
        self.count += 1


class FaultBook:
    """The faults one node owns, as scheduled; the others in the scenario are left to their owners."""

    def __init__(self, owner: Owner, specs: Sequence[FaultSpec]) -> None:
        self.owner = owner
        self.specs = list(specs)
        self.scheduled: list[Scheduled] = []
        self.injected: dict[int, Injected] = {}
        self._rng: dict[int, np.random.Generator] = {}

    def owns(self, index: int) -> bool:
        return 0 <= index < len(self.specs) and self.specs[index].owner is self.owner

    def schedule(self, index: int, first: int, steps: int | None) -> bool:
        """Take fault *index* for its span; False when this node does not own it."""
        if not self.owns(index):
            return False
        spec = self.specs[index]
        self.scheduled = [s for s in self.scheduled if s.index != index]
        self.scheduled.append(Scheduled(index, spec, first, steps))
        self.injected.setdefault(index, Injected(index=index))
        self._rng[index] = np.random.default_rng([spec.seed, index])
        return True

    def schedule_all(self, dt: float) -> None:
        """Offline: every owned fault as the scenario times it, with no conductor to say so."""
        for i, spec in enumerate(self.specs):
            self.schedule(i, *span_of(spec, dt))

    def __bool__(self) -> bool:
        return bool(self.scheduled)

    def active(self, k: int, kinds: tuple[type, ...]) -> list[Scheduled]:
        return [s for s in self.scheduled if isinstance(s.spec, kinds) and s.active(k)]

    def rng(self, index: int) -> np.random.Generator:
        return self._rng[index]

    def hit(self, index: int, k: int) -> None:
        self.injected[index].hit(k)


#: The Sensor frame's signal for each sensor target.
SIGNALS = {"yaw_angle": "YawAngle", "yaw_rate": "YawRate"}
SENSOR_KINDS = (Stuck, Frozen, OutOfRange, Garbage, Bias, Noise)
SERVO_KINDS = (ServoStuck, ServoSaturated, ServoSlowed, ServoReversed)
FRAME_KINDS = (
    Drop,
    Slow,
    Corrupt,
    CounterFreeze,
    CounterSkip,
    CounterValue,
    CounterRandom,
    Replay,
    Duplicate,
    Reorder,
    WrongDlc,
)


class SensorFaults:
    """Value faults on what the yaw sensors report; the frame carrying them is valid."""

    def __init__(self, book: FaultBook, codec: Codec) -> None:
        self.book = book
        #: Garbage is drawn over the whole range of the signal that carries the value.
        self._range = {target: codec.signal_range("Sensor", sig) for target, sig in SIGNALS.items()}
        self._stuck: dict[int, float] = {}
        self._frozen: dict[int, tuple[float, float]] = {}

    def apply(self, k: int, s: SensorSample) -> SensorSample:
        values = {"yaw_angle": s.angle, "yaw_rate": s.rate}
        for f in self.book.active(k, SENSOR_KINDS):
            spec = f.spec
            if isinstance(spec, Frozen):
                first = self._frozen.setdefault(f.index, (values["yaw_angle"], values["yaw_rate"]))
                values["yaw_angle"], values["yaw_rate"] = first
                self.book.hit(f.index, k)
                continue
            v = values[spec.target]
            if isinstance(spec, Stuck):
                v = self._stuck.setdefault(f.index, v)
            elif isinstance(spec, OutOfRange):
                v = spec.value
            elif isinstance(spec, Garbage):
                v = float(self.book.rng(f.index).uniform(*self._range[spec.target]))
            elif isinstance(spec, Bias):
                v += spec.value
            elif isinstance(spec, Noise):
                v += float(self.book.rng(f.index).normal(0.0, spec.std))
            values[spec.target] = v
            self.book.hit(f.index, k)
        if values["yaw_angle"] == s.angle and values["yaw_rate"] == s.rate:
            return s
        return replace(s, angle=values["yaw_angle"], rate=values["yaw_rate"])


class ServoFaults:
    """Mechanical faults of the servo, set on the servo model for each step they span."""

    def __init__(self, book: FaultBook, servo: Servo) -> None:
        self.book = book
        self.servo = servo

    def apply(self, k: int) -> None:
        o = ServoOverride()
        for f in self.book.active(k, SERVO_KINDS):
            spec = f.spec
            if isinstance(spec, ServoStuck):
                o = replace(o, stuck=True)
            elif isinstance(spec, ServoSaturated):
                o = replace(o, limits=spec.limits)
            elif isinstance(spec, ServoSlowed):
                o = replace(o, rate_limit=spec.rate_limit)
            elif isinstance(spec, ServoReversed):
                o = replace(o, reversed_about=spec.about)
            self.book.hit(f.index, k)
        self.servo.override = None if o == ServoOverride() else o


class PlatformFaults:
    """What the platform's own parts do wrong: its sensors' values and its servo's mechanics."""

    def __init__(self, book: FaultBook, servo: Servo, codec: Codec) -> None:
        self.book = book
        self._sensors = SensorFaults(book, codec)
        self._servo = ServoFaults(book, servo)

    def sample(self, j: int, s: SensorSample) -> SensorSample:
        # On the loop's path every step: nothing to do, at no cost, when nothing is scheduled.
        return self._sensors.apply(j, s) if self.book else s

    def servo(self, j: int) -> None:
        if self.book:
            self._servo.apply(j)


@dataclass(frozen=True, slots=True)
class Outgoing:
    """The frames that go on the bus for one message of one step, and whether the genuine one is among them."""

    frames: list[can.Message]
    intact: bool


@dataclass
class _History:
    frames: deque[can.Message] = field(default_factory=lambda: deque(maxlen=256))
    counter: int | None = None  # the counter a freeze holds
    held: can.Message | None = None  # the frame a reorder holds back, to go out after the next


class DelayFaults:
    """How late a message's frames are at run step j, from the Delay faults on it (drawn in step order)."""

    def __init__(self, book: FaultBook, target: str) -> None:
        self.book = book
        self.target = target

    def delay(self, j: int) -> float:
        total = 0.0
        for f in self.book.active(j, (Delay,)):
            spec = f.spec
            assert isinstance(spec, Delay)
            if spec.target != self.target:
                continue
            jitter = float(self.book.rng(f.index).uniform(0.0, spec.jitter_s)) if spec.jitter_s else 0.0
            total += spec.delay_s + jitter
            self.book.hit(f.index, j)
        return total


class OverrunFaults:
    """How much longer the controller's law takes at run step j, and how (Overrun faults)."""

    def __init__(self, book: FaultBook) -> None:
        self.book = book

    def extra(self, j: int) -> tuple[float, float]:
        """(seconds to burn, seconds to block) added to step *j*'s law."""
        burn = block = 0.0
        for f in self.book.active(j, (Overrun,)):
            spec = f.spec
            assert isinstance(spec, Overrun)
            if not spec.slow(j - f.first):
                continue
            if spec.how == "burn":
                burn += spec.extra_ms / 1000
            else:
                block += spec.extra_ms / 1000
            self.book.hit(f.index, j)
        return burn, block


class FrameFaults:
    """Faults on the frames a node sends, message by message."""

    def __init__(self, book: FaultBook, codec: Codec) -> None:
        self.book = book
        self.codec = codec
        self._history: dict[str, _History] = {}

    def outgoing(self, k: int, name: str, msg: can.Message) -> Outgoing:
        faults = [f for f in self.book.active(k, FRAME_KINDS) if f.spec.target == name]
        hist = self._history.setdefault(name, _History())
        if not faults:
            hist.counter = None
            hist.frames.append(msg)
            return Outgoing(self._release(hist, [msg]), True)
        frames = [msg]
        intact = True
        for f in faults:
            spec = f.spec
            hit = True
            if isinstance(spec, Drop):
                hit = spec.probability >= 1.0 or float(self.book.rng(f.index).random()) < spec.probability
                frames = [] if hit else frames
            elif isinstance(spec, Slow):
                hit = (k - f.first) % spec.every != 0
                frames = [] if hit else frames
            elif isinstance(spec, Corrupt):
                frames = [self._flip(m, spec.bits, f.index) for m in frames]
            elif isinstance(spec, CounterFreeze):
                if hist.counter is None:
                    hist.counter = self.codec.counter_of(hist.frames[-1]) if hist.frames else 0
                frames = [self.codec.with_counter(m, hist.counter) for m in frames]
            elif isinstance(spec, CounterSkip):
                self.codec.skip_counter(name, spec.by - 1)
                frames = [self.codec.with_counter(m, self.codec.counter_of(m) + spec.by - 1) for m in frames]
            elif isinstance(spec, CounterValue):
                frames = [self.codec.with_counter(m, spec.value) for m in frames]
            elif isinstance(spec, CounterRandom):
                rng = self.book.rng(f.index)
                frames = [self.codec.with_counter(m, int(rng.integers(0, COUNTER_MODULO))) for m in frames]
            elif isinstance(spec, Replay):
                old = list(hist.frames)
                hit = len(old) >= spec.age
                frames = [old[-spec.age]] if hit else frames
            elif isinstance(spec, Duplicate):
                frames = frames + frames[-1:]
            elif isinstance(spec, Reorder):
                if hist.held is None:
                    hist.held, frames = (frames[-1], frames[:-1]) if frames else (None, frames)
                else:
                    frames = self._release(hist, frames)
            elif isinstance(spec, WrongDlc):
                frames = [
                    can.Message(
                        arbitration_id=m.arbitration_id, data=bytes(m.data[: spec.dlc]), is_extended_id=m.is_extended_id
                    )
                    for m in frames
                ]
            if hit:
                self.book.hit(f.index, k)
                intact = intact and isinstance(spec, Duplicate | Reorder)  # the genuine frame, if sent, is whole
        hist.frames.append(msg)
        return Outgoing(frames, intact and any(m is msg for m in frames))

    @staticmethod
    def _release(hist: _History, frames: list[can.Message]) -> list[can.Message]:
        """*frames*, then the frame a reorder held back, if any: the older one goes out last."""
        if hist.held is None:
            return frames
        held, hist.held = hist.held, None
        return [*frames, held]

    def _flip(self, m: can.Message, bits: int, index: int) -> can.Message:
        data = bytearray(m.data)
        rng = self.book.rng(index)
        # Flip bits in the payload after the CRC byte: what the CRC must catch.
        for pos in rng.choice(np.arange(8, 8 * len(data)), size=bits, replace=False):
            data[int(pos) // 8] ^= 1 << (int(pos) % 8)
        return can.Message(arbitration_id=m.arbitration_id, data=data, is_extended_id=m.is_extended_id)


class FrameFaultPair:
    """Offline: both ends' frame faults, each step's frames encoded as the nodes would send them."""

    def __init__(self, plant: FaultBook, controller: FaultBook, codec: Codec | None = None) -> None:
        self.codec = codec or Codec()
        self._plant = FrameFaults(plant, self.codec)
        self._controller = FrameFaults(controller, self.codec)
        self._delays = DelayFaults(controller, "ServoCommand")

    def command_delay(self, k: int) -> float:
        return self._delays.delay(k)

    def sensor_intact(self, k: int, s: SensorSample) -> bool:
        msg = self.codec.encode("Sensor", {"Status": 0, "Step": k & 0xFF, "YawAngle": s.angle, "YawRate": s.rate})
        return self._plant.outgoing(k, "Sensor", msg).intact

    def command_intact(self, k: int, u: float) -> bool:
        msg = self.codec.encode("ServoCommand", {"Mode": 1, "Step": k & 0xFF, "Command": u})
        return self._controller.outgoing(k, "ServoCommand", msg).intact


class BusFaults:
    """Faults on the bus itself, sent by a rig-side node: error frames, a babbling ID, a load step."""

    def __init__(self, book: FaultBook, send: Callable[[can.Message], None], dt: float, bitrate: int) -> None:
        self.book = book
        self.send = send
        self.dt = dt
        self.bitrate = bitrate
        self._owed: dict[int, float] = {}

    def rate_hz(self, spec: ErrorFrames | Babble | BusLoad) -> float:
        """Frames a second the fault puts on the bus."""
        if isinstance(spec, BusLoad):
            return spec.load * self.bitrate / frame_bits(8)
        return spec.rate_hz

    def apply(self, j: int) -> None:
        """Run step *j*: the frames each active bus fault owes for one period."""
        for f in self.book.active(j, (ErrorFrames, Babble, BusLoad)):
            spec = f.spec
            assert isinstance(spec, ErrorFrames | Babble | BusLoad)
            owed = self._owed.get(f.index, 0.0) + self.rate_hz(spec) * self.dt
            n = int(owed)
            self._owed[f.index] = owed - n
            for _ in range(n):
                if isinstance(spec, ErrorFrames):
                    self.send(can.Message(arbitration_id=0, is_error_frame=True, data=bytes(8), is_extended_id=False))
                else:
                    self.send(can.Message(arbitration_id=spec.frame_id, data=bytes(8), is_extended_id=False))
            if n:
                self.book.hit(f.index, j)
