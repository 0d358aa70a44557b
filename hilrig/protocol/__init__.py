"""The rig's CAN protocol: the DBC file, its codec with E2E protection, and bus-load figures."""

from hilrig.protocol.codec import DBC_PATH, Codec, Frame
from hilrig.protocol.e2e import CounterCheck, E2EStatus

__all__ = ["DBC_PATH", "Codec", "CounterCheck", "E2EStatus", "Frame"]
