"""Decoding a stream of frames, live or from a log, into records and a per-message tally."""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Mapping
from typing import Any, cast

import can

from hilrig.errors import ProtocolError
from hilrig.protocol import Codec, Frame
from hilrig.protocol.binding import Binding
from hilrig.protocol.health import FrameHealth
from hilrig.protocol.vocabulary import MessageId, RunControlCommand

_RUN_CONTROL = Codec().db.get_message_by_name("RunControl")


def is_end_of_run(msg: can.Message) -> bool:
    """The conductor's RunControl STOP, which ends a run.

    Decoded with the DBC but without the E2E check, so that any listener, at any point in
    the stream, sees the end the same way.
    """
    if msg.arbitration_id != MessageId.RunControl or msg.is_extended_id or len(msg.data) != _RUN_CONTROL.length:
        return False
    signals = cast(Mapping[str, Any], _RUN_CONTROL.decode(bytes(msg.data), decode_choices=False))
    return bool(signals["Command"] == RunControlCommand.STOP)


class FrameDecoder:
    """DBC decoding with E2E checks; one instance per stream, since it keeps counter state."""

    def __init__(self, binding: Binding | None = None) -> None:
        """*binding*: a rig's own DBC beside hilrig's (hilrig.protocol.binding)."""
        self.codec = Codec(binding=binding)
        self.tally = FrameHealth()

    def decode(self, msg: can.Message) -> Frame | ProtocolError:
        """The decoded frame, tallied; or the error for a frame the DBC does not describe."""
        if msg.is_error_frame:
            self.tally.error_frames += 1
            return ProtocolError("an error frame: the bus reported a fault, it carries no message")
        try:
            f = self.codec.decode(msg)
        except ProtocolError as exc:
            self.tally.undecodable += 1
            return exc
        self.tally.count(f.name, f.status, f.lost)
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
    bus: can.BusABC, stop_at_end: bool = True, idle_timeout: float | None = None, batch_s: float = 0.0
) -> Iterator[can.Message]:
    """Frames from *bus* until the end-of-run frame (or *idle_timeout* seconds of silence).

    With *batch_s*, the reader sleeps that long whenever the queue is empty instead of
    blocking on it, so it is woken once a batch rather than at every frame.
    """
    quiet_since = time.monotonic()
    while True:
        msg = bus.recv(0.0 if batch_s else (idle_timeout if idle_timeout is not None else 0.5))
        if msg is None:
            if idle_timeout is not None and time.monotonic() - quiet_since >= idle_timeout:
                return
            if batch_s:
                time.sleep(batch_s)
            continue
        quiet_since = time.monotonic()
        yield msg
        if stop_at_end and is_end_of_run(msg):
            return
