"""A listen-only logger: writes every frame on the bus to a log python-can and can-utils read."""

from __future__ import annotations

import time
from pathlib import Path

import can

from hilrig.bus import BusConfig, enlarge_receive_buffer, open_bus
from hilrig.nodes.process import announce_ready
from hilrig.protocol.decoding import live_messages

#: How often the log is flushed to the file: a logger killed with -9 loses at most this much.
FLUSH_S = 0.1


def drop_partial_line(path: Path) -> None:
    """Cut a log back to its last whole line: a logger killed mid-write leaves a partial one."""
    if not path.exists():
        return
    with path.open("rb+") as f:
        size = f.seek(0, 2)
        f.seek(max(0, size - 4096))
        tail = f.read()
        cut = tail.rfind(b"\n")
        keep = size - len(tail) + cut + 1 if cut >= 0 else (0 if size <= 4096 else size)
        if keep < size:
            f.truncate(keep)


def run_logger(
    bus_cfg: BusConfig, path: Path, stop_on_rig_stop: bool = True, batch_s: float = 0.0, append: bool = False
) -> int:
    """Log until the conductor's RunControl STOP (the end of the run) or a signal; always flush.

    *append*: continue an existing log (a logger restarted after it died).
    """
    if append:
        drop_partial_line(path)
    bus = open_bus(bus_cfg)
    enlarge_receive_buffer(bus)
    writer = can.Logger(str(path), append=append)
    file = getattr(writer, "file", None)
    announce_ready("logger")
    flushed = time.monotonic()
    try:
        for msg in live_messages(bus, stop_at_end=stop_on_rig_stop, batch_s=batch_s):
            writer.on_message_received(msg)
            if file is not None and (t := time.monotonic()) - flushed > FLUSH_S:
                file.flush()
                flushed = t
        return 0
    finally:
        writer.stop()
        bus.shutdown()
