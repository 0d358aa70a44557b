"""The frame map: which messages of which DBC carry the signals the controller reads and writes.

A real rig's sensor node and servo were not designed for hilrig: their own IDs (perhaps
29-bit), scaling, byte order and rates, and an E2E header, a bare alive counter or
nothing. A binding YAML names, for each role (yaw angle, yaw rate, servo command, servo
feedback), the message and signal of any DBC that carries it and the conversion to
hilrig's units (value_in_hilrig = value_in_dbc * scale + offset), and, for each bound
message, the protection to check and its period (by default the DBC's GenMsgCycleTime).
It also says what triggers a control step: a named message, or the controller's own
timer with the freshest valid values. A value older than its stated age is a fault.

hilrig's own DBC is one binding among others (configs/bindings/hilrig.yaml). Everything
is checked against the DBC when the file is loaded, and a mistake quotes the file, the
key and the name that is wrong; nothing is looked up by name again at run time.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cantools
from cantools.database.can import Database, Message, Signal
from pydantic import Field, field_validator, model_validator

from firmware_model.config import StrictModel, load_yaml, validate
from hilrig.errors import ConfigError
from hilrig.paths import CONFIG_DIR, resolve_config
from hilrig.protocol.vocabulary import MessageId

BINDING_DIR = CONFIG_DIR / "bindings"
HILRIG_DBC = Path(__file__).with_name("hilrig.dbc")
HILRIG_BINDING = BINDING_DIR / "hilrig.yaml"
#: A bound value may be this many of its message's periods old before it is a fault,
#: unless the binding says otherwise: one lost frame is held, two in a row are not.
DEFAULT_AGE_PERIODS = 2.5
#: The trigger that is no message: the controller's own timer at the scenario's sample time.
TIMER = "timer"


class Protection(enum.StrEnum):
    """What a bound message carries to show it is fresh and intact."""

    E2E_P01 = "e2e_p01"  # AUTOSAR E2E Profile 1: CRC-8 in byte 0, 4-bit counter in byte 1
    ALIVE_COUNTER = "alive_counter"  # a bare rolling counter, no CRC
    NONE = "none"  # nothing: a frame's freshness is its arrival alone


class MessageRule(StrictModel):
    """One bound message: its protection, its period, and what hilrig fills in when it sends it."""

    protection: Protection
    counter: str = Field(default="Counter", description="the counter signal (e2e_p01, alive_counter)")
    crc: str = Field(default="CRC", description="the CRC signal (e2e_p01)")
    data_id: int | None = Field(
        default=None, ge=0, le=0xFFFF, description="e2e_p01's 16-bit data ID; default the frame ID (11-bit only)"
    )
    period_s: float | None = Field(default=None, gt=0.0, description="default: the DBC's GenMsgCycleTime")
    fixed: dict[str, float | str] = Field(
        default_factory=dict, description="values of its other signals when hilrig sends it: a number or a VAL_ name"
    )
    step: str | None = Field(
        default=None, description="the signal carrying the platform's step number: lockstep needs it on both ends"
    )


class SignalRule(StrictModel):
    message: str
    signal: str
    scale: float = Field(default=1.0, description="value_in_hilrig = value_in_dbc * scale + offset")
    offset: float = 0.0
    max_age_s: float | None = Field(default=None, gt=0.0, description="default: 2.5 periods of its message")

    @field_validator("scale")
    @classmethod
    def _nonzero(cls, v: float) -> float:
        if v == 0.0 or not math.isfinite(v):
            raise ValueError("scale must be a finite number other than 0 (the command is divided by it)")
        return v


class Roles(StrictModel):
    """The signals hilrig reads and writes, in hilrig's units: deg, deg/s, servo deg."""

    yaw_angle: SignalRule
    yaw_rate: SignalRule
    servo_command: SignalRule
    servo_feedback: SignalRule | None = None
    reference: SignalRule | None = Field(
        default=None, description="the reference angle the conductor sends, deg; default: hilrig's own Reference"
    )
    reference_rate: SignalRule | None = Field(
        default=None, description="its rate, deg/s, in the same message; without one the law is given 0"
    )


class EstopRule(StrictModel):
    """The emergency stop on this rig's bus: hilrig's EmergencyStop at another ID, or the rig's own message.

    `id` (and `extended`) moves hilrig's frame, its layout unchanged. `message`, `signal`
    and `active` name the rig's own E-stop: a frame of that message whose signal is at
    `active` is an emergency stop, heard and sent by every hilrig node in the rig's layout.
    """

    id: int | None = Field(default=None, ge=0, le=0x1FFFFFFF, description="its ID: a low one wins arbitration")
    extended: bool = Field(default=False, description="a 29-bit ID")
    message: str | None = Field(default=None, description="the rig's own E-stop message, in place of hilrig's")
    signal: str | None = Field(default=None, description="its signal that says stop")
    active: float | str = Field(default=1, description="that signal's value for stop: a number or a VAL_ name")


class ArmRule(StrictModel):
    """The rig's own arm switch, where it has one: a signal of one of its messages."""

    message: str
    signal: str
    armed: float | str = Field(default=1, description="its value when the switch is at ARM: a number or a VAL_ name")
    max_age_s: float | None = Field(
        default=None, gt=0.0, description="silent for longer, the switch no longer permits; default: 2.5 periods"
    )


class StatusRule(StrictModel):
    """The platform's own failsafe status, where it reports one: a signal of one of its messages.

    Give `normal` (any other value is a failsafe: fails closed) or `failsafe` (default 1).
    """

    message: str
    signal: str
    normal: float | str | None = Field(default=None, description="its value when all is well; any other: failsafe")
    failsafe: float | str | None = Field(default=None, description="or: its value while in failsafe")

    @model_validator(mode="after")
    def _one_of(self) -> StatusRule:
        if self.normal is not None and self.failsafe is not None:
            raise ValueError("give one of normal: (its value when all is well) or failsafe: (its value in failsafe)")
        return self


class BindingFile(StrictModel):
    dbc: str = Field(description="the DBC, relative to this file")
    trigger: str = Field(description=f"the message whose arrival runs a control step, or {TIMER!r}")
    messages: dict[str, MessageRule]
    signals: Roles
    estop: EstopRule | None = Field(
        default=None, description=f"default: hilrig's own, 0x{int(MessageId.EmergencyStop):03X} (11-bit)"
    )
    arm: ArmRule | None = Field(
        default=None, description="the rig's arm switch: with one, the controller is armed only while it is at ARM"
    )
    servo_status: StatusRule | None = Field(
        default=None, description="the platform's failsafe status: with one, a run judges whether it went to failsafe"
    )


@dataclass(frozen=True, slots=True)
class BoundMessage:
    """A bound message, compiled against its DBC."""

    name: str
    frame_id: int
    extended: bool
    protection: Protection
    counter: str | None  # its counter signal, if it has one
    crc: str | None  # its CRC signal, if it has one
    data_id: int | None  # e2e_p01's data ID, when not the frame ID
    period_s: float
    step: str | None  # the signal carrying the platform's step, if it has one
    fixed: dict[str, float]  # value names already resolved to their (scaled) values

    def fill(self, values: dict[str, float], step: int = 0) -> dict[str, float]:
        """All the signals hilrig sends in this message: *values*, its fixed ones, and its step."""
        out = {**self.fixed, **values}
        if self.step is not None:
            out[self.step] = step
        return out


@dataclass(frozen=True, slots=True)
class BoundSignal:
    role: str
    message: BoundMessage
    signal: str
    scale: float
    offset: float
    max_age_s: float

    def to_hilrig(self, value: float) -> float:
        return value * self.scale + self.offset

    def read(self, signals: Mapping[str, Any]) -> float:
        """This role's value in a decoded frame's *signals*, in hilrig's units."""
        return self.to_hilrig(float(signals[self.signal]))

    def from_hilrig(self, value: float) -> float:
        return (value - self.offset) / self.scale


@dataclass(frozen=True, slots=True)
class BoundFlag:
    """A signal of a bound message that says one thing at one value: the arm switch at ARM, a stop, a failsafe."""

    message: BoundMessage
    signal: str
    value: float

    def says(self, signals: Mapping[str, Any]) -> bool:
        """Whether a frame's *signals* hold the flag's value."""
        return float(signals[self.signal]) == self.value


@dataclass(frozen=True, slots=True)
class BoundArm(BoundFlag):
    """The rig's arm switch, compiled: its value at ARM, and how long it may be silent."""

    max_age_s: float


@dataclass(frozen=True, slots=True)
class BoundStatus(BoundFlag):
    """The platform's failsafe status: *value* is its normal value (any other is a failsafe), or its failsafe one."""

    value_is_normal: bool

    def in_failsafe(self, signals: Mapping[str, Any]) -> bool:
        return self.says(signals) != self.value_is_normal


@dataclass(frozen=True, slots=True)
class BoundEstop(BoundFlag):
    """The rig's own emergency-stop message, compiled: a frame of it with *signal* at *value* is a stop."""

    @property
    def stop_signals(self) -> dict[str, float]:
        """What hilrig sends for a stop: *signal* at *value*, its other signals as `fixed:` gives them."""
        return self.message.fill({self.signal: self.value})


@dataclass(frozen=True)
class Binding:
    """A binding file compiled against its DBC: what the codec and the nodes use."""

    source: Path
    dbc_path: Path
    db: Database
    messages: dict[str, BoundMessage]
    yaw_angle: BoundSignal
    yaw_rate: BoundSignal
    servo_command: BoundSignal
    servo_feedback: BoundSignal | None
    #: The reference angle and its rate (None: 0), as the conductor sends them: by default
    #: hilrig's own Reference, keyed by run step and sent ahead.
    reference: BoundSignal
    reference_rate: BoundSignal | None
    trigger: BoundMessage | None  # None: the controller's timer
    #: (ID, 29-bit) of the EmergencyStop frame on this bus: every node sends and hears it there.
    estop_key: tuple[int, bool] = (int(MessageId.EmergencyStop), False)
    #: The rig's arm switch, if the binding names one (hilrig.safety.ArmSwitch).
    arm: BoundArm | None = None
    #: The rig's own E-stop message, if the binding names one (else hilrig's, at estop_key).
    estop: BoundEstop | None = None
    #: The platform's failsafe status, if the binding names one.
    servo_status: BoundStatus | None = None

    @property
    def foreign(self) -> bool:
        """Whether it binds a DBC other than hilrig's own (whose messages join hilrig's on the bus)."""
        return self.dbc_path.resolve() != HILRIG_DBC.resolve()

    @property
    def timer(self) -> bool:
        """Whether the controller runs its steps on its own timer (`trigger: timer`), not on a message."""
        return self.trigger is None

    @property
    def stream(self) -> BoundMessage:
        """The message whose frames are the platform's steps: the trigger, or under a timer the angle's.

        The nodes that count the platform's steps (the emulator, the conductor, the monitor,
        the frame log) count its frames; under a timer, the controller's steps take the
        number of the freshest one.
        """
        return self.trigger if self.trigger is not None else self.yaw_angle.message

    @property
    def sensor_messages(self) -> tuple[BoundMessage, ...]:
        """The messages that carry the sensor values, the trigger first."""
        out = [self.trigger] if self.trigger is not None else []
        for s in self.sensors:
            if s.message not in out:
                out.append(s.message)
        return tuple(out)

    @property
    def sensors(self) -> tuple[BoundSignal, BoundSignal]:
        return (self.yaw_angle, self.yaw_rate)

    @property
    def lockstep_capable(self) -> bool:
        """Lockstep pairs each command with its sensor frame, and each step with its reference, by step.

        The trigger, the command and the reference must each carry one.
        """
        return self.trigger is not None and all(
            m.step is not None for m in (self.trigger, self.servo_command.message, self.reference.message)
        )

    @property
    def roles(self) -> tuple[BoundSignal, ...]:
        """Every bound role: the sensors, the command, the feedback and the reference."""
        out = (
            self.yaw_angle,
            self.yaw_rate,
            self.servo_command,
            self.servo_feedback,
            self.reference,
            self.reference_rate,
        )
        return tuple(s for s in out if s is not None)

    def command_signals(self, u: float, step: int = 0) -> dict[str, float]:
        """The signals of the command message for servo command *u* (servo deg) answering *step*."""
        cmd = self.servo_command
        return cmd.message.fill({cmd.signal: cmd.from_hilrig(u)}, step)

    def reference_signals(self, angle: float, rate: float, run_step: int = 0) -> dict[str, float]:
        """The signals of the reference message for *angle* (deg) and *rate* (deg/s) of *run_step*.

        Its step, where it carries one, is the run step (mod 256), which every node knows
        from START: the reference is the scenario's, not the platform's.
        """
        ref, rr = self.reference, self.reference_rate
        values = {ref.signal: ref.from_hilrig(angle)}
        if rr is not None:
            values[rr.signal] = rr.from_hilrig(rate)
        return ref.message.fill(values, run_step & 0xFF)

    def read_reference(self, signals: Mapping[str, Any]) -> tuple[float, float]:
        """The reference angle and rate a decoded frame of the reference message carries (rate 0 if unbound)."""
        rr = self.reference_rate
        return (self.reference.read(signals), rr.read(signals) if rr is not None else 0.0)


def load_binding(spec: str | Path) -> Binding:
    """A binding YAML, by path or by name in configs/bindings/, checked against its DBC."""
    path = resolve_config("bindings", spec)
    if not path.is_file():
        raise ConfigError(f"binding {str(spec)!r}: no such file")
    data = validate(BindingFile, load_yaml(path), path)
    return compile_binding(data, path)


def hilrig_binding() -> Binding:
    """hilrig's own DBC as a binding: what every node speaks unless told otherwise."""
    return load_binding(HILRIG_BINDING)


def compile_binding(data: BindingFile, source: Path) -> Binding:
    where = str(source)
    dbc_path = (source.parent / data.dbc).resolve()
    if not dbc_path.exists():
        raise ConfigError(f"{where}: dbc: {data.dbc!r} not found (looked for {dbc_path})")
    try:
        db: Database = cantools.database.load_file(str(dbc_path), strict=True)  # type: ignore[assignment]
    except Exception as exc:  # cantools raises several kinds for a bad file
        raise ConfigError(f"{where}: dbc: {dbc_path.name} does not load: {exc}") from None
    by_name = {m.name: m for m in db.messages}

    def message(key: str, name: str) -> Message:
        if name not in by_name:
            raise ConfigError(f"{where}: {key}: no message {name!r} in {dbc_path.name}; known: {', '.join(by_name)}")
        return by_name[name]

    messages = {
        name: _compile_message(where, name, rule, message(f"messages.{name}", name))
        for name, rule in data.messages.items()
    }

    def signal(role: str, rule: SignalRule | None) -> BoundSignal | None:
        if rule is None:
            return None
        key = f"signals.{role}"
        msg = message(f"{key}.message", rule.message)
        if rule.message not in messages:
            raise ConfigError(f"{where}: {key}.message: {rule.message!r} has no entry under messages: (its protection)")
        if rule.signal not in {s.name for s in msg.signals}:
            known = ", ".join(s.name for s in msg.signals)
            raise ConfigError(f"{where}: {key}.signal: no signal {rule.signal!r} in {rule.message}; known: {known}")
        bound = messages[rule.message]
        age = rule.max_age_s if rule.max_age_s is not None else DEFAULT_AGE_PERIODS * bound.period_s
        return BoundSignal(role, bound, rule.signal, rule.scale, rule.offset, age)

    roles = data.signals
    angle, rate = signal("yaw_angle", roles.yaw_angle), signal("yaw_rate", roles.yaw_rate)
    command, feedback = signal("servo_command", roles.servo_command), signal("servo_feedback", roles.servo_feedback)
    assert angle is not None and rate is not None and command is not None
    _check_sent(where, (command,), by_name[command.message.name])
    reference, reference_rate = signal("reference", roles.reference), signal("reference_rate", roles.reference_rate)
    if reference_rate is not None and (reference is None or reference_rate.message is not reference.message):
        where_ref = reference.message.name if reference is not None else "none: give signals.reference"
        raise ConfigError(
            f"{where}: signals.reference_rate: {reference_rate.message.name!r} is not the reference's message"
            f" ({where_ref}): the conductor sends the angle and its rate in one frame"
        )
    if reference is None:
        if source.resolve() == HILRIG_BINDING.resolve():
            raise ConfigError(f"{where}: signals.reference: hilrig's own binding must bind its Reference message")
        own = hilrig_binding()  # no reference of the rig's own: hilrig's Reference joins its bus, as it is
        reference, reference_rate = own.reference, own.reference_rate
    else:
        _check_sent(
            where, tuple(r for r in (reference, reference_rate) if r is not None), by_name[reference.message.name]
        )
    if data.trigger == TIMER:
        trigger = None
    elif data.trigger in messages and data.trigger in (angle.message.name, rate.message.name):
        trigger = messages[data.trigger]
    else:
        options = [*sorted({angle.message.name, rate.message.name}), TIMER]
        raise ConfigError(
            f"{where}: trigger: {data.trigger!r} is not a sensor message; give one of: {', '.join(options)}"
        )

    def switch(key: str, name: str, sig: str | None) -> tuple[BoundMessage, Signal]:
        """A bound message of the rig's and one of its signals: the arm switch's, the E-stop's."""
        msg = message(f"{key}.message", name)
        if name not in messages:
            raise ConfigError(f"{where}: {key}.message: {name!r} has no entry under messages: (its protection)")
        sigs = {s.name: s for s in msg.signals}
        if sig not in sigs:
            raise ConfigError(f"{where}: {key}.signal: no signal {sig!r} in {name}; known: {', '.join(sigs)}")
        return messages[name], sigs[sig]

    rig_estop = _rig_estop(where, data.estop, switch) if data.estop is not None else None
    if rig_estop is not None:
        name, sent = rig_estop.message.name, rig_estop.stop_signals
        missing = [s.name for s in by_name[name].signals if s.name not in sent]
        if missing:
            raise ConfigError(
                f"{where}: messages.{name}.fixed: hilrig sends {name} for a stop and must fill"
                f" {', '.join(missing)}: give each a value there"
            )
    estop = frame_key(rig_estop.message) if rig_estop is not None else _estop_key(where, data.estop, db, dbc_path)
    arm = None
    if data.arm is not None:
        rule = data.arm
        bound, sig = switch("arm", rule.message, rule.signal)
        armed = _value(f"{where}: arm.armed", sig, rule.armed)
        age = rule.max_age_s if rule.max_age_s is not None else DEFAULT_AGE_PERIODS * bound.period_s
        arm = BoundArm(bound, rule.signal, armed, age)
    status = _status(where, data.servo_status, switch) if data.servo_status is not None else None
    return Binding(
        source,
        dbc_path,
        db,
        messages,
        angle,
        rate,
        command,
        feedback,
        reference,
        reference_rate,
        trigger,
        estop,
        arm,
        rig_estop,
        status,
    )


def _status(
    where: str, rule: StatusRule, switch: Callable[[str, str, str | None], tuple[BoundMessage, Signal]]
) -> BoundStatus:
    """The platform's failsafe status, where `servo_status:` names one: by its normal value, or its failsafe one."""
    bound, sig = switch("servo_status", rule.message, rule.signal)
    key, given = ("normal", rule.normal) if rule.normal is not None else ("failsafe", rule.failsafe)
    given = 1 if given is None else given
    return BoundStatus(bound, rule.signal, _value(f"{where}: servo_status.{key}", sig, given), key == "normal")


def _rig_estop(
    where: str, rule: EstopRule, switch: Callable[[str, str, str | None], tuple[BoundMessage, Signal]]
) -> BoundEstop | None:
    """The rig's own E-stop message, where `estop:` names one (None: hilrig's, perhaps moved by `id:`)."""
    if rule.message is None:
        if rule.id is None:
            raise ConfigError(f"{where}: estop: give id: (hilrig's EmergencyStop moved) or message: (the rig's own)")
        return None
    if rule.id is not None:
        raise ConfigError(
            f"{where}: estop: give id: (hilrig's frame, moved) or message: (the rig's own, at its DBC's ID), not both"
        )
    bound, sig = switch("estop", rule.message, rule.signal)
    if bound.protection is not Protection.NONE:
        raise ConfigError(
            f"{where}: messages.{rule.message}.protection: an emergency stop must be heard on the first frame of"
            " a sender that has never sent, which a shared counter would flag: give protection: none"
        )
    return BoundEstop(bound, sig.name, _value(f"{where}: estop.active", sig, rule.active))


def _estop_key(where: str, rule: EstopRule | None, db: Database, dbc_path: Path) -> tuple[int, bool]:
    """The E-stop's (ID, 29-bit), clear of every message of the bound DBC and of hilrig's own."""
    own = (int(MessageId.EmergencyStop), False)
    if rule is None:
        key = own
    else:
        assert rule.id is not None
        key = (rule.id, rule.extended)
        if not rule.extended and rule.id > 0x7FF:
            raise ConfigError(
                f"{where}: estop.id: 0x{rule.id:X} does not fit 11 bits: give extended: true, or an ID up to 0x7FF"
            )
        if key == (0, False):
            raise ConfigError(
                f"{where}: estop.id: 0x000 is CANopen's NMT on many rigs (it may stop or reset every node), and a"
                " DBC seldom lists it: give another high-priority ID"
            )
    # Every ID on this bus but the EmergencyStop's own: hilrig's messages, then the bound DBC's.
    hilrig = f"EmergencyStop of {HILRIG_DBC.name}"
    taken = {(int(i), False): f"{i.name} of {HILRIG_DBC.name}" for i in MessageId}
    taken.update({(m.frame_id, bool(m.is_extended_frame)): f"{m.name} of {dbc_path.name}" for m in db.messages})
    if taken.get(own) == hilrig:
        del taken[own]
    if key in taken:
        width = "29-bit" if key[1] else "11-bit"
        raise ConfigError(
            f"{where}: estop: the emergency stop's {width} ID 0x{key[0]:X} is taken by {taken[key]}:"
            " give a free one under estop: {id: ...}"
        )
    return key


def _compile_message(where: str, name: str, rule: MessageRule, m: Message) -> BoundMessage:
    key = f"{where}: messages.{name}"
    signals = {s.name: s for s in m.signals}
    counter = crc = None
    if rule.protection in (Protection.E2E_P01, Protection.ALIVE_COUNTER):
        counter = rule.counter
        if counter not in signals:
            raise ConfigError(f"{key}.counter: no signal {counter!r} in {name}; known: {', '.join(signals)}")
    if rule.protection is Protection.E2E_P01:
        crc = rule.crc
        if crc not in signals:
            raise ConfigError(f"{key}.crc: no signal {crc!r} in {name}; known: {', '.join(signals)}")
        # Profile 1's layout, which the CRC routine assumes: CRC in byte 0, counter in byte 1's low nibble.
        c, s = signals[crc], signals[counter or ""]
        if (c.start, c.length, s.start, s.length) != (0, 8, 8, 4) or c.byte_order != "little_endian":
            raise ConfigError(
                f"{key}: e2e_p01 needs {crc} at bits 0-7 and {counter} at bits 8-11 (Profile 1's layout);"
                f" give protection alive_counter if {name} has only a counter"
            )
        if rule.data_id is None and m.is_extended_frame:
            raise ConfigError(f"{key}.data_id: {name} has a 29-bit ID: give its 16-bit E2E data ID")
    period = rule.period_s
    if period is None:
        if not m.cycle_time:
            raise ConfigError(f"{key}.period_s: {name} has no GenMsgCycleTime in the DBC: give its period here")
        period = m.cycle_time / 1000.0
    if rule.step is not None and rule.step not in signals:
        raise ConfigError(f"{key}.step: no signal {rule.step!r} in {name}; known: {', '.join(signals)}")
    fixed: dict[str, float] = {}
    for sig, value in rule.fixed.items():
        if sig not in signals:
            raise ConfigError(f"{key}.fixed: no signal {sig!r} in {name}; known: {', '.join(signals)}")
        fixed[sig] = _value(f"{key}.fixed.{sig}", signals[sig], value)
    return BoundMessage(
        name,
        m.frame_id,
        bool(m.is_extended_frame),
        rule.protection,
        counter,
        crc,
        rule.data_id,
        period,
        rule.step,
        fixed,
    )


def _value(key: str, signal: Signal, value: float | str) -> float:
    """A signal's value as hilrig encodes and reads it (scaled): a number, or a VAL_ name, resolved here once.

    The DBC's VAL_ table names raw values, and frames are encoded and decoded scaled: a
    name is taken through the signal's scale and offset.
    """
    if isinstance(value, str):
        by_name = {str(v): int(k) for k, v in (signal.choices or {}).items()}
        if value not in by_name:
            names = ", ".join(by_name) or "none: give a number"
            raise ConfigError(f"{key}: {value!r} is not a value name of {signal.name}; known: {names}")
        return float(by_name[value] * signal.scale + signal.offset)
    return float(value)


def _check_sent(where: str, roles: tuple[BoundSignal, ...], m: Message) -> None:
    """Every signal of a message hilrig sends (the command's, the reference's) must have a value."""
    bound = roles[0].message
    filled = {*(r.signal for r in roles), *bound.fixed, *(s for s in (bound.counter, bound.crc, bound.step) if s)}
    missing = [s.name for s in m.signals if s.name not in filled]
    if missing:
        raise ConfigError(
            f"{where}: messages.{m.name}.fixed: hilrig sends {m.name} and must fill {', '.join(missing)}:"
            " give each a value there"
        )


def frame_key(m: BoundMessage) -> tuple[int, bool]:
    return (m.frame_id, m.extended)


def describe(b: Binding) -> list[str]:
    """One line per role and message: what `hilrig binding` prints."""
    lines = [f"binding {b.source.name}: {b.dbc_path.name}, trigger {b.trigger.name if b.trigger else TIMER}"]
    for m in b.messages.values():
        width = "29-bit" if m.extended else "11-bit"
        lines.append(f"  {m.name}: {width} 0x{m.frame_id:X}, every {m.period_s * 1000:g} ms, {m.protection.value}")
    i, ext = b.estop_key
    width = "29-bit" if ext else "11-bit"
    if b.estop is None:
        lines.append(f"  EmergencyStop: {width} 0x{i:03X}, hilrig's layout, sent by any node")
    else:
        e = b.estop
        lines.append(f"  emergency stop: {e.message.name}.{e.signal} = {e.value:g}, {width} 0x{i:03X}, by any node")
    for s in b.roles:
        conv = f" x {s.scale:g}" + (f" + {s.offset:g}" if s.offset else "")
        keyed = s in (b.reference, b.reference_rate) and s.message.step is not None
        age = "keyed by run step, sent ahead" if keyed else f"at most {s.max_age_s * 1000:g} ms old"
        lines.append(f"  {s.role}: {s.message.name}.{s.signal}{conv}, {age}")
    return lines


def values_of(b: Binding, signals: dict[str, Any], message: str) -> dict[str, float]:
    """The roles a decoded frame of *message* carries, in hilrig's units."""
    return {s.role: s.read(signals) for s in b.roles if s.message.name == message}
