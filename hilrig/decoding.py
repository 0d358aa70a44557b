"""Decoding a stream of frames, live or from a log, into records and a per-message tally."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import can

from hilrig.errors import ProtocolError
from hilrig.protocol import Codec, Frame

RIG_CONTROL_ID = 0x080
STOP_COMMAND = 5


def is_end_of_run(msg: can.Message) -> bool:
    """The plant's RigControl STOP, which ends a run (checked on raw bytes: Command is byte 1's high nibble)."""
    return msg.arbitration_id == RIG_CONTROL_ID and len(msg.data) > 1 and msg.data[1] >> 4 == STOP_COMMAND


@dataclass
class Tally:
    by_name: Counter[str] = field(default_factory=Counter)
    by_status: Counter[str] = field(default_factory=Counter)
    undecodable: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {"by_name": dict(self.by_name), "by_status": dict(self.by_status), "undecodable": self.undecodable}


class FrameDecoder:
    """DBC decoding with E2E checks; one instance per stream, since it keeps counter state."""

    def __init__(self) -> None:
        self.codec = Codec()
        self.tally = Tally()

    def decode(self, msg: can.Message) -> Frame | ProtocolError:
        """The decoded frame, tallied; or the error for a frame the DBC does not describe."""
        try:
            f = self.codec.decode(msg)
        except ProtocolError as exc:
            self.tally.undecodable += 1
            return exc
        self.tally.by_name[f.name] += 1
        self.tally.by_status[f.status.value] += 1
        return f

    def record(self, msg: can.Message) -> dict[str, Any]:
        f = self.decode(msg)
        if isinstance(f, ProtocolError):
            return {"t": msg.timestamp, "id": msg.arbitration_id, "error": str(f)}
        return {
            "t": msg.timestamp,
            "id": msg.arbitration_id,
            "name": f.name,
            "e2e": f.status.value,
            "lost": f.lost,
            "signals": dict(f.signals),
        }

    def records(self, messages: Iterable[can.Message]) -> Iterator[dict[str, Any]]:
        for msg in messages:
            yield self.record(msg)


def live_messages(
    bus: can.BusABC, stop_at_end: bool = True, idle_timeout: float | None = None
) -> Iterator[can.Message]:
    """Frames from *bus* until the end-of-run frame (or *idle_timeout* seconds of silence)."""
    while True:
        msg = bus.recv(idle_timeout if idle_timeout is not None else 0.5)
        if msg is None:
            if idle_timeout is not None:
                return
            continue
        yield msg
        if stop_at_end and is_end_of_run(msg):
            return
