"""hilrig's exceptions, and the exit codes a process ends with. Each exception also inherits the
matching builtin, as python-can's do.

Light on purpose: the command line imports it in every process, the stall sentinel's too.
"""

from __future__ import annotations

from firmware_model.errors import ConfigError

#: Exit codes of node processes.
EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_PEER_LOST, EXIT_ESTOP, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130
#: `hilrig run`: the checks could not judge the run, because the host stalled where they were to.
EXIT_INCONCLUSIVE = 5
EXIT_BUS_LOST = 6  # the bus failed under the node (BusLostError)
#: What a failed bus asks of the person at the rig.
BUS_FIX = (
    "was the adapter unplugged, its interface taken down, or the bus driven off (bus-off)?"
    " Check its cable, power, termination and bitrate, then `hilrig doctor --bus FILE`"
)


class HilrigError(Exception):
    """Base for errors that end a command with a message, not a traceback."""


class BusError(HilrigError, OSError):
    """The CAN bus cannot be opened or used; the message says how to fix it."""


class BusLostError(BusError, ConnectionError):
    """The bus failed under a running node: an adapter unplugged, its interface taken down, bus-off."""


class PeerLostError(HilrigError, TimeoutError):
    """A peer node stopped answering (no heartbeat or frame within its timeout)."""


class FrameLogError(HilrigError, ValueError):
    """A frame log that cannot be read; the message names the file and the formats that can."""


class EvidenceError(HilrigError, ValueError):
    """A run's evidence file is not of the layout this version writes (hilrig.verdict.evidence)."""


class ProtocolError(HilrigError, ValueError):
    """A frame could not be decoded or failed its E2E check."""


__all__ = [
    "BusError",
    "BusLostError",
    "ConfigError",
    "EvidenceError",
    "FrameLogError",
    "HilrigError",
    "PeerLostError",
    "ProtocolError",
]
