"""hilrig's exceptions. Each also inherits the matching builtin, as python-can's do."""

from __future__ import annotations

from firmware_model.errors import ConfigError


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


class ProtocolError(HilrigError, ValueError):
    """A frame could not be decoded or failed its E2E check."""


__all__ = ["BusError", "BusLostError", "ConfigError", "FrameLogError", "HilrigError", "PeerLostError", "ProtocolError"]
