"""Frame health: the one place that classifies a received frame and counts what was wrong with it.

Every receiver uses it: the nodes, the listen-only decoder, the frame-log audit and the
monitor's bus panel. A frame is *healthy* when its E2E status is OK, INITIAL or
UNPROTECTED (E2EStatus.healthy); anything else is an anomaly, tallied by message and status.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from hilrig.protocol.e2e import E2EStatus


@dataclass
class FrameHealth:
    """Receive-side frame health, as counted from the E2E checks."""

    received: int = 0
    lost: int = 0
    repeated: int = 0
    wrong_sequence: int = 0
    crc_errors: int = 0
    undecodable: int = 0
    stale: int = 0
    #: Frames queued before the node started listening, dropped unread.
    discarded_backlog: int = 0
    #: Error frames the adapter reported (python-can's is_error_frame): a bus fault, not a message.
    error_frames: int = 0
    by_name: dict[str, int] = field(default_factory=dict)
    #: "Message:STATUS" -> count, for every frame whose E2E status was not healthy.
    anomalies: dict[str, int] = field(default_factory=dict)

    def count(self, name: str, status: E2EStatus, lost: int = 0) -> None:
        self.received += 1
        self.by_name[name] = self.by_name.get(name, 0) + 1
        self.lost += lost
        if status.healthy:
            return
        key = f"{name}:{status.value}"
        self.anomalies[key] = self.anomalies.get(key, 0) + 1
        if status is E2EStatus.REPEATED:
            self.repeated += 1
        elif status is E2EStatus.WRONGSEQUENCE:
            self.wrong_sequence += 1
        elif status is E2EStatus.WRONGCRC:
            self.crc_errors += 1

    @property
    def unhealthy(self) -> int:
        return sum(self.anomalies.values())

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
