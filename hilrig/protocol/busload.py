"""Classic-CAN bus load for a set of periodic frames, with worst-case bit stuffing.

Frame length follows the Linux kernel's can/length.h field sizes: the 34 + 8n bits from
SOF to the CRC (54 + 8n with a 29-bit ID: SRR, IDE and 18 more ID bits) are stuffed (at
worst one bit per four after the first), and the 13 bits of CRC delimiter, ACK, EOF and
intermission are not. An 8-byte frame is 111 bits unstuffed and 135 at worst.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, NamedTuple

if TYPE_CHECKING:
    from cantools.database.can import Message

    from hilrig.protocol.binding import Binding

#: hilrig's DBC cycles its control-path messages at this GenMsgCycleTime (ms): once a control
#: step at 100 Hz, so at a scenario's sample time they go once a step, whatever it is.
CONTROL_CYCLE_MS = 10


class Periodic(NamedTuple):
    """A periodic frame: its data bytes, how often it goes (per second), and whether its ID is 29-bit.

    *per_step*: it goes once a control step, so its rate is the loop's (the rest keep their own).
    *telemetry*: only the monitor reads it (is_telemetry), so it may go less often.
    """

    data_bytes: int
    rate_hz: float
    extended: bool = False
    per_step: bool = False
    telemetry: bool = False


def is_telemetry(m: Message) -> bool:
    """Whether *m* is telemetry: it cycles once a control step and only the monitor reads it (the DBC's receivers).

    A scenario's `timing.telemetry_every` sends these every so many steps; nothing on the
    control path depends on them.
    """
    return m.cycle_time == CONTROL_CYCLE_MS and all(set(s.receivers) <= {"MONITOR"} for s in m.signals)


def frame_bits(data_bytes: int, worst_case_stuffing: bool = True, extended: bool = False) -> int:
    stuffed = (54 if extended else 34) + 8 * data_bytes
    extra = (stuffed - 1) // 4 if worst_case_stuffing else 0
    return stuffed + extra + 13


def bus_load(frames: Iterable[Periodic], bitrate: int) -> float:
    """Fraction of *bitrate* used by periodic *frames*."""
    bits = sum(frame_bits(f.data_bytes, extended=f.extended) * f.rate_hz for f in frames)
    return bits / bitrate


def run_frames(
    sample_time: float, heartbeat_s: float, binding: Binding | None = None, telemetry_every: int = 1
) -> list[Periodic]:
    """The periodic frames of a rig run, from the DBCs: what its bus must carry.

    hilrig's own cyclic messages go once a control step (those at CONTROL_CYCLE_MS in its
    DBC), its telemetry once every *telemetry_every* steps, and the heartbeats once a
    heartbeat period. With a rig's own DBC bound, its
    sensor and command messages take the place of hilrig's Sensor and ServoCommand: the
    trigger and the command once a step, the others at their own periods.
    """
    from hilrig.protocol.binding import hilrig_binding

    own = hilrig_binding()
    b = binding if binding is not None else own
    replaced = {"Sensor", "ServoCommand"} if b.foreign else set()
    if b.foreign and b.reference.message.name in b.messages:
        replaced.add("Reference")  # the rig binds a reference message of its own
    frames = [
        Periodic(m.length, 1.0 / (sample_time * telemetry_every), per_step=telemetry_every == 1, telemetry=True)
        if is_telemetry(m)
        else Periodic(m.length, 1.0 / sample_time, per_step=True)
        if m.cycle_time == CONTROL_CYCLE_MS
        else Periodic(m.length, 1.0 / heartbeat_s)
        for m in own.db.messages
        if m.cycle_time and m.name not in replaced
    ]
    if b.foreign:
        per_step = {b.stream.name, b.servo_command.message.name, b.reference.message.name}
        for bound in b.messages.values():
            length = b.db.get_message_by_name(bound.name).length
            if bound.name in per_step:
                frames.append(Periodic(length, 1.0 / sample_time, bound.extended, per_step=True))
            else:
                frames.append(Periodic(length, 1.0 / bound.period_s, bound.extended))
    return frames
