"""What a stall sentinel writes (hilrig.nodes.sentinel): its report, its evidence record, its name.

A dataclass, not a pydantic model, and nothing heavy imported: the sentinel starts on it.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

from hilrig.verdict.evidence import FLOAT, Layout

#: Its evidence file's record (hilrig.verdict.evidence): every stall, past MAX_STALLS too.
STALLS = Layout("stalls", (("t", FLOAT), ("late", FLOAT)))


@dataclass(kw_only=True)
class SentinelReport:
    """What a stall sentinel saw: its late wake-ups, and the machine's CPU time.

    A dataclass, not a pydantic model as the nodes' reports are: pydantic's import alone
    took 0.3-0.4 s here, more than the rest of the sentinel's start. The supervisor
    validates the file as it reads it (hilrig.verdict.attribution.read_sentinels).
    """

    period_s: float
    cpu: int | None = None
    scheduling: str = ""
    stall_threshold_s: float
    seconds: float = 0.0
    duty: float = 0.0  # its own CPU share over its last check period
    #: (when its tick was due on the host monotonic clock, how late it woke), for each wake past the threshold.
    stalls: list[tuple[float, float]] = field(default_factory=list)
    stall_count: int = 0  # every one, in its evidence file: the list keeps the first MAX_STALLS
    steal_ticks: int | None = None
    #: Whether it ran at SCHED_FIFO, and until when (host monotonic clock; None: to its end).
    #: Only a FIFO sentinel's stalls are the host's evidence (docs/verdict.md), and only before its drop.
    fifo: bool = False
    fifo_until: float | None = None
    #: (when, busy ticks, total ticks): the machine's CPU time since boot, at its start,
    #: every half second and at its end.
    cpu_ticks: list[tuple[float, int, int]] = field(default_factory=list)

    def to_json(self) -> str:
        return json.dumps(asdict(self))


def node_name(cpu: int | None) -> str:
    """The sentinel's name as a node, and of its report (NAME.json): one per CPU where pinned."""
    return "sentinel" if cpu is None else f"sentinel-cpu{cpu}"
