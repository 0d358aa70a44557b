"""A listen-only logger: writes every frame on the bus to a log python-can and can-utils read."""

from __future__ import annotations

from pathlib import Path

import can

from hilrig.bus import BusConfig, enlarge_receive_buffer, open_bus
from hilrig.nodes.common import announce_ready
from hilrig.protocol.decoding import live_messages


def run_logger(bus_cfg: BusConfig, path: Path, stop_on_rig_stop: bool = True, batch_s: float = 0.0) -> int:
    """Log until the conductor's RunControl STOP (the end of the run) or a signal; always flush."""
    bus = open_bus(bus_cfg)
    enlarge_receive_buffer(bus)
    writer = can.Logger(str(path))
    count = 0
    announce_ready("logger")
    try:
        for msg in live_messages(bus, stop_at_end=stop_on_rig_stop, batch_s=batch_s):
            writer.on_message_received(msg)
            count += 1
        return 0
    finally:
        writer.stop()
        bus.shutdown()
