"""What an operator sends from a shell: arm or disarm the controller, or an emergency stop.

Both messages are unprotected on purpose (see the DBC): a one-shot sender has no counter
history, and its first frame must be heard as it is. A lone frame can be lost on an
unreliable bus (udp_multicast), so each is sent a few times; both are idempotent.
"""

from __future__ import annotations

from hilrig.bus import BusConfig, open_bus
from hilrig.nodes.common import MODES
from hilrig.protocol import Codec
from hilrig.protocol.binding import Binding
from hilrig.protocol.vocabulary import EmergencyStopSource, OperatorControlCommand, RunControlMode

REPEATS = 3


def send_operator_command(bus_cfg: BusConfig, command: OperatorControlCommand, mode: str | None = None) -> None:
    codec = Codec()
    signals = {"Command": command, "Mode": MODES.get(mode or "", RunControlMode.NONE), "Session": 0}
    with open_bus(bus_cfg) as bus:
        for _ in range(REPEATS):
            bus.send(codec.encode("OperatorControl", signals))


def send_emergency_stop(bus_cfg: BusConfig, reason: int = 0, binding: Binding | None = None) -> int:
    """Send the E-stop where *binding* puts it (hilrig's 0x010 by default); returns the ID it went out on."""
    codec = Codec(binding=binding)
    with open_bus(bus_cfg) as bus:
        for _ in range(REPEATS):
            bus.send(codec.encode("EmergencyStop", {"Source": EmergencyStopSource.OPERATOR, "Reason": reason}))
    return codec.frame_id("EmergencyStop")
