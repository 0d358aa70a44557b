"""Faults as a scenario writes them: timed events with a kind, a target and parameters.

    faults:
      - {kind: drop, target: Sensor, start: 3.0, duration: 0.02}
      - {kind: bias, target: yaw_angle, start: 4.0, duration: 1.0, value: 2.0}

Each kind is carried out by the node that owns what it faults (`owner`): the platform's
frames, sensors and servo by the plant emulator, the controller's frames by the
controller. The conductor schedules them (the FaultSchedule frame), so a node injects
nothing it was not told to. Each fault says what the run must show (`expect`): whether
the controller detects it, within how many periods, and how it reacts.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import Field, model_validator

from firmware_model.config import StrictModel
from hilrig.errors import ConfigError

if TYPE_CHECKING:
    from hilrig.protocol.binding import Binding

#: hilrig's Sensor frame (with a rig's binding: its trigger's, the frame of each step) or
#: ServoCommand (the binding's command), or by its DBC name another sensor message of a
#: rig's binding: a gyro in a message of its own (checked against the binding, check_targets).
MessageTarget = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]
#: The two sides of the exchange: what a message fault breaks.
SENSOR_SIDE, COMMAND_SIDE = "Sensor", "ServoCommand"
SensorTarget = Literal["yaw_angle", "yaw_rate"]


class Owner(enum.StrEnum):
    PLANT = "plant"
    CONTROLLER = "controller"
    CONDUCTOR = "conductor"  # the bus's faults: a rig-side node injects them


class Reaction(enum.StrEnum):
    NONE = "none"  # nothing to detect, or nothing to do: the run goes on
    HOLD = "hold"  # the controller held its last good command, then recovered
    FAILSAFE = "failsafe"  # the controller latched its failsafe (ramp to trim) until re-armed
    PLATFORM_FAILSAFE = "platform_failsafe"  # the platform's watchdog latched the servo's failsafe


class Expect(StrictModel):
    """What the run must show for this fault; `hilrig run` checks it from the reports."""

    detected: bool = Field(default=True, description="the controller sees the fault")
    within_periods: float = Field(default=3.0, ge=0.0, description="detection bound, sample periods")
    reaction: Reaction = Reaction.HOLD
    max_release_step_deg: float | None = Field(
        default=None, gt=0.0, description="bound on the command step when a held loss ends"
    )
    max_error_after_deg: float | None = Field(
        default=None, gt=0.0, description="bound on the tracking error 1 s after the fault ends, to the run's end"
    )


class _Fault(StrictModel):
    start: float = Field(ge=0.0, description="s after the run's start")
    duration: float | None = Field(default=None, gt=0.0, description="s; none: to the end of the run")
    seed: int = Field(default=0, ge=0, description="for the kinds that draw random numbers")
    expect: Expect = Expect()

    @property
    def owner(self) -> Owner:
        return Owner.PLANT

    @property
    def guard_causes(self) -> frozenset[str]:
        """The causes (firmware_model.failsafe.Cause) of an input-guard change this fault can make.

        A guard change of another cause in the fault's window is not its doing (a sample the
        host delayed, during a servo fault, say): the fault's record does not credit it.
        The controller's guard sees the sensors and the servo's feedback: a fault elsewhere makes none.
        """
        return frozenset()


class MessageFault(_Fault):
    target: MessageTarget

    @property
    def side(self) -> str:
        """The side of the exchange it breaks: the platform's sensor frames, or the controller's command."""
        return COMMAND_SIDE if self.target == COMMAND_SIDE else SENSOR_SIDE

    @property
    def owner(self) -> Owner:
        return Owner.CONTROLLER if self.side == COMMAND_SIDE else Owner.PLANT

    @property
    def guard_causes(self) -> frozenset[str]:
        # A sensor frame lost, late, broken or stale leaves its period with no usable sample; a
        # command lost long enough puts the platform's servo to failsafe, away from the commands.
        return frozenset({"missing"}) if self.side == SENSOR_SIDE else frozenset({"servo"})


class Drop(MessageFault):
    """Frames are not sent, each with a probability (1: a burst)."""

    kind: Literal["drop"]
    probability: float = Field(default=1.0, gt=0.0, le=1.0)


class Slow(MessageFault):
    """A slow update rate: only every n-th frame is sent."""

    kind: Literal["slow"]
    every: int = Field(default=3, ge=2, le=1000)


class Corrupt(MessageFault):
    """Bits flipped after the CRC was computed: the receiver's CRC check must catch them."""

    kind: Literal["corrupt"]
    bits: int = Field(default=1, ge=1, le=8)


class CounterFreeze(MessageFault):
    """The alive counter stops: every frame repeats the last counter (E2E: REPEATED)."""

    kind: Literal["counter_freeze"]


class CounterSkip(MessageFault):
    """The alive counter jumps by *by* at every frame (E2E: WRONGSEQUENCE past the receiver's max delta)."""

    kind: Literal["counter_skip"]
    by: int = Field(default=5, ge=2, le=14)


class CounterValue(MessageFault):
    """The alive counter set to *value* in every frame (CANoe's E2E disturbance "value"); REPEATED after the first."""

    kind: Literal["counter_value"]
    value: int = Field(default=0, ge=0, le=14)


class CounterRandom(MessageFault):
    """A random alive counter in every frame (CANoe's "random").

    A draw that lands within the receiver's max delta passes E2E as a frame or two lost:
    the data is the genuine frame's, so it is used. The others are REPEATED or
    WRONGSEQUENCE, and their period has no sample.
    """

    kind: Literal["counter_random"]


class Replay(MessageFault):
    """An old frame, recorded *age* frames ago, is sent again in place of the fresh one."""

    kind: Literal["replay"]
    age: int = Field(default=8, ge=1, le=255)


class Duplicate(MessageFault):
    """Each frame is sent twice; the copy repeats the counter and must be ignored."""

    kind: Literal["duplicate"]


class Reorder(MessageFault):
    """Frames go out in swapped pairs: each is held back and sent after the next one.

    The receiver sees a counter jump (a frame lost, OKSOMELOST) and then a frame from the
    past (WRONGSEQUENCE), which it must not use: the period of the held frame has no
    sample. A frame still held when the fault ends goes out after the next one.
    """

    kind: Literal["reorder"]


class WrongDlc(MessageFault):
    """Frames with the wrong data length: the receiver must count them undecodable."""

    kind: Literal["wrong_dlc"]
    dlc: int = Field(default=4, ge=0, le=7)


class Delay(MessageFault):
    """ServoCommand frames late by *delay_s*, plus a uniform jitter of up to *jitter_s*.

    In real time the controller holds each frame that long before sending it. In lockstep
    the lockstep clock puts the delay into the physics, as timing.transport_delay_s does:
    the servo holds the previous command until the late one lands (at most a period).
    """

    kind: Literal["delay"]
    target: Literal["ServoCommand"] = "ServoCommand"
    delay_s: float = Field(gt=0.0, le=1.0)
    jitter_s: float = Field(default=0.0, ge=0.0, le=1.0)


class _SensorFault(_Fault):
    target: SensorTarget

    @property
    def guard_causes(self) -> frozenset[str]:
        # A value the frame carries intact: its range tells, or its disagreement with the other sensor.
        return frozenset({"implausible", "frozen"})


class Stuck(_SensorFault):
    """The sensor keeps reporting the value it had when the fault began."""

    kind: Literal["stuck"]


class Frozen(_Fault):
    """Both yaw sensors keep reporting the values they had when the fault began, in valid frames.

    What a sensor node whose sampling hangs while its CAN task goes on sends: the counter and
    the CRC stay good. (`stuck` freezes one signal.)
    """

    kind: Literal["frozen"]
    target: Literal["sensors"] = "sensors"

    @property
    def owner(self) -> Owner:
        return Owner.PLANT

    @property
    def guard_causes(self) -> frozenset[str]:
        return frozenset({"frozen"})


class OutOfRange(_SensorFault):
    """The sensor reports *value*, beyond anything the platform can do; the frame is valid."""

    kind: Literal["out_of_range"]
    value: float = 400.0


class Garbage(_SensorFault):
    """Uniform random values over the signal's whole range, in frames with a valid CRC."""

    kind: Literal["garbage"]


class Bias(_SensorFault):
    """A bias step of *value* on the sensor."""

    kind: Literal["bias"]
    value: float


class Noise(_SensorFault):
    """A burst of Gaussian noise with standard deviation *std*."""

    kind: Literal["noise"]
    std: float = Field(gt=0.0)


class _ServoFault(_Fault):
    target: Literal["servo"] = "servo"

    @property
    def guard_causes(self) -> frozenset[str]:
        return frozenset({"servo"})  # seen in the servo's feedback, which no longer follows the commands


class ServoStuck(_ServoFault):
    """The servo stays where it was when the fault began."""

    kind: Literal["servo_stuck"]


class ServoSaturated(_ServoFault):
    """The servo's travel is cut to *limits*."""

    kind: Literal["servo_saturated"]
    limits: tuple[float, float]

    @model_validator(mode="after")
    def _ordered(self) -> ServoSaturated:
        if not self.limits[0] < self.limits[1]:
            raise ValueError(f"limits must be [low, high] with low < high, got {list(self.limits)}")
        return self


class ServoSlowed(_ServoFault):
    """The servo slews at no more than *rate_limit* deg/s."""

    kind: Literal["servo_slowed"]
    rate_limit: float = Field(gt=0.0)


class ServoReversed(_ServoFault):
    """The servo moves the wrong way about *about* (a wiring fault)."""

    kind: Literal["servo_reversed"]
    about: float = 0.0


class Overrun(_Fault):
    """The controller's law slow on some steps: *burst* steps of every *every*, *extra_ms* longer each.

    *how*: burn (CPU spun, as a slow branch computes) or block (a sleep, as a wait on a lock,
    a write or a flush). What the run must show: the misses it causes are the controller's
    (docs/verdict.md); the controller itself detects nothing.
    """

    kind: Literal["overrun"]
    target: Literal["controller"] = "controller"
    every: int = Field(default=1, ge=1, le=100_000, description="steps: one burst starts every this many")
    burst: int = Field(default=1, ge=1, le=100_000, description="consecutive slow steps in each burst")
    extra_ms: float = Field(gt=0.0, le=10_000.0, description="ms added to each slow step's law")
    how: Literal["burn", "block"] = "burn"
    expect: Expect = Expect(detected=False, reaction=Reaction.NONE)

    @property
    def owner(self) -> Owner:
        return Owner.CONTROLLER

    def slow(self, k: int) -> bool:
        """Whether the fault's step *k* (from its first) is one of a burst."""
        return k % self.every < self.burst


class _BusFault(_Fault):
    target: Literal["bus"] = "bus"

    @property
    def owner(self) -> Owner:
        return Owner.CONDUCTOR


class ErrorFrames(_BusFault):
    """Error frames on the bus (python-can's is_error_frame), *rate_hz* of them a second.

    On vcan and udp_multicast they are frames like any other: no node's error counter
    moves, and error-passive and bus-off are states only a real adapter can show.
    """

    kind: Literal["error_frames"]
    rate_hz: float = Field(default=100.0, gt=0.0, le=20_000.0)


class Babble(_BusFault):
    """A babbling node flooding the bus with a high-priority ID.

    vcan and udp_multicast have no bitrate and no arbitration: the flood delays no frame
    there, so this shows only that the nodes keep working and ignore what they do not
    listen to. Starving lower-priority frames needs a real bus.
    """

    kind: Literal["babble"]
    frame_id: int = Field(default=0x001, ge=0, le=0x7FF)
    rate_hz: float = Field(default=2000.0, gt=0.0, le=20_000.0)


class BusLoad(_BusFault):
    """A step in bus load: low-priority frames taking *load* of the bus's bitrate.

    Its frames are 8-byte frames at *frame_id*, as many a second as fill *load* of the bit
    time at the bus's configured bitrate (worst-case stuffing). On a real adapter the rig's
    own frames then wait for the bus; vcan and udp_multicast carry them at no cost.
    """

    kind: Literal["bus_load"]
    load: float = Field(gt=0.0, le=1.0, description="fraction of the bitrate")
    frame_id: int = Field(default=0x7F0, ge=0, le=0x7FF)


FaultSpec = Annotated[
    Drop
    | Slow
    | Corrupt
    | CounterFreeze
    | CounterSkip
    | CounterValue
    | CounterRandom
    | Replay
    | Duplicate
    | Reorder
    | WrongDlc
    | Delay
    | Stuck
    | Frozen
    | OutOfRange
    | Garbage
    | Bias
    | Noise
    | ServoStuck
    | ServoSaturated
    | ServoSlowed
    | ServoReversed
    | Overrun
    | ErrorFrames
    | Babble
    | BusLoad,
    Field(discriminator="kind"),
]

MESSAGE_KINDS = (
    "drop",
    "slow",
    "corrupt",
    "counter_freeze",
    "counter_skip",
    "counter_value",
    "counter_random",
    "replay",
    "duplicate",
    "reorder",
    "wrong_dlc",
    "delay",
)
#: Faults whose evidence is in the frames themselves: the frame-health checks do not judge them.
FRAME_EVIDENCE_KINDS = (*MESSAGE_KINDS, "error_frames", "babble", "bus_load")


def check_targets(faults: Sequence[FaultSpec], binding: Binding, mode: str, where: str) -> None:
    """A message fault's target is one the binding has, and the fault can be done to it; else a ConfigError.

    Beside Sensor and ServoCommand, a rig's binding may put a sensor value in a message of
    its own (a gyro): a fault names it by its DBC name. Its values' ages are judged on the
    host's clock, so it runs in real time; and a counter fault needs a counter to break.
    """
    stream = binding.stream.name
    own = {m.name: m for m in binding.sensor_messages if m.name != stream}
    for i, f in enumerate(faults):
        if f.kind not in MESSAGE_KINDS or f.target in (SENSOR_SIDE, COMMAND_SIDE):
            continue
        name = f"{where}: faults[{i}] ({f.kind}) target {f.target!r}"
        if f.target == stream:
            raise ConfigError(f"{name}: {stream} is the frame of each step: write target: Sensor")
        m = own.get(f.target)
        if m is None:
            others = ", ".join(own) or "none"
            raise ConfigError(
                f"{name}: not a message of {binding.source.name}'s sensors. A fault targets Sensor (the frame"
                f" of each step, {stream}), ServoCommand, or another sensor message by its DBC name: {others}"
            )
        if mode != "realtime":
            raise ConfigError(
                f"{name}: a fault on {m.name} runs in real time (--mode realtime): its values'"
                " ages are judged on the host's clock, which lockstep does not keep"
            )
        if f.kind.startswith("counter_") and m.counter is None:
            raise ConfigError(f"{name}: {m.name} carries no counter to break (its protection: {m.protection.value})")
