"""A listen-only logger: writes every frame on the bus to a log python-can and can-utils read."""

from __future__ import annotations

from pathlib import Path

import can

from hilrig.bus import BusConfig, enlarge_receive_buffer, open_bus
from hilrig.nodes.common import STOP, announce_ready

RIG_CONTROL_ID = 0x080


def run_logger(bus_cfg: BusConfig, path: Path, stop_on_rig_stop: bool = True) -> int:
    """Log until a RigControl STOP frame (the plant's end of run) or a signal; always flush."""
    bus = open_bus(bus_cfg)
    enlarge_receive_buffer(bus)
    writer = can.Logger(str(path))
    count = 0
    announce_ready("logger")
    try:
        while True:
            msg = bus.recv(0.5)
            if msg is None:
                continue
            writer.on_message_received(msg)
            count += 1
            is_stop = msg.arbitration_id == RIG_CONTROL_ID and len(msg.data) > 1 and msg.data[1] >> 4 == STOP
            if stop_on_rig_stop and is_stop:
                return 0
    finally:
        writer.stop()
        bus.shutdown()
