"""Sending RigControl commands (arm, disarm, emergency stop) from an operator's shell."""

from __future__ import annotations

from hilrig.bus import BusConfig, open_bus
from hilrig.nodes.common import MODES
from hilrig.protocol import Codec

#: A lone frame can be lost on an unreliable bus (udp_multicast): send a few.
REPEATS = 3


def send_rig_command(bus_cfg: BusConfig, command: int, mode: str | None = None, arg: int = 0) -> None:
    codec = Codec()
    with open_bus(bus_cfg) as bus:
        for _ in range(REPEATS):
            bus.send(codec.encode("RigControl", {"Command": command, "Mode": MODES.get(mode or "", 0), "Arg": arg}))
