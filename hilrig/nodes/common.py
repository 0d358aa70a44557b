"""What every node process shares: signal handling, readiness, heartbeats, frame counters."""

from __future__ import annotations

import contextlib
import gc
import json
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, Protocol

import can

from hilrig.protocol import Codec, E2EStatus, Frame

#: RigControl commands (see the DBC's VAL_ table).
ARM, DISARM, ESTOP, START, STOP = 1, 2, 3, 4, 5
LOCKSTEP, REALTIME = 1, 2
MODES = {"lockstep": LOCKSTEP, "realtime": REALTIME}

#: Heartbeat states, as CANopen's NMT states.
HB_PREOPERATIONAL, HB_OPERATIONAL, HB_STOPPED = 127, 5, 4

#: Exit codes of node processes.
EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_PEER_LOST, EXIT_ESTOP, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: stop, flush and exit (the nodes' `finally` blocks do)."""


def install_signal_handlers() -> None:
    def handler(signum: int, frame: FrameType | None) -> None:
        raise Interrupted(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def announce_ready(name: str) -> None:
    """Tell a parent `hilrig run` that this node's bus is open."""
    print(f"READY {name}", flush=True)


@dataclass
class FrameCounters:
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
    by_name: dict[str, int] = field(default_factory=dict)
    #: "Message:STATUS" -> count, for every frame whose E2E status was not OK.
    anomalies: dict[str, int] = field(default_factory=dict)

    def count(self, f: Frame) -> None:
        self.received += 1
        self.by_name[f.name] = self.by_name.get(f.name, 0) + 1
        self.lost += f.lost
        if f.status not in (E2EStatus.OK, E2EStatus.INITIAL):
            key = f"{f.name}:{f.status.value}"
            self.anomalies[key] = self.anomalies.get(key, 0) + 1
        if f.status is E2EStatus.REPEATED:
            self.repeated += 1
        elif f.status is E2EStatus.WRONGSEQUENCE:
            self.wrong_sequence += 1
        elif f.status is E2EStatus.WRONGCRC:
            self.crc_errors += 1

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


class Node(Protocol):
    outcome: str

    def run(self) -> int: ...

    def close(self) -> None: ...


def run_node(node: Node, name: str) -> int:
    """Announce *name* ready, run the node, and close it (flushing its reports) whatever happens."""
    announce_ready(name)
    try:
        return node.run()
    except KeyboardInterrupt:
        node.outcome = "interrupted"
        raise
    finally:
        node.close()


class Heartbeat:
    """Sends this node's heartbeat every period, from inside the node's own loop."""

    def __init__(self, bus: can.BusABC, codec: Codec, name: str, period: float) -> None:
        self.bus, self.codec, self.name, self.period = bus, codec, name, period
        self.state = HB_PREOPERATIONAL
        self._next = 0.0

    def poll(self, now: float) -> None:
        if now >= self._next:
            self.bus.send(self.codec.encode(self.name, {"State": self.state}))
            # On a fixed grid, so a loop that polls at a coarser period does not stretch it
            # (from `now`, a 50 ms loop made a 100 ms heartbeat every 150 ms half the time).
            self._next += self.period
            if self._next <= now:  # fell behind by more than a period: restart the grid
                self._next = now + self.period

    def stop(self) -> None:
        """Send the last heartbeat, state STOPPED; a bus that has already failed is not an error here."""
        self.state = HB_STOPPED
        with contextlib.suppress(can.CanError):
            self.poll(float("inf"))


def write_json(path: Path, data: dict[str, Any]) -> None:
    path.write_text(json.dumps(data, indent=2) + "\n")


def fail(node: str, message: str) -> None:
    print(f"hilrig {node}: error: {message}", file=sys.stderr, flush=True)


def now() -> float:
    return time.perf_counter()


def realtime_setup(cpu: int | None = None) -> str:
    """Prepare a real-time loop: no garbage-collector pauses, and its own CPU if there are two.

    SCHED_FIFO was tried and made things worse here: on loopback UDP, frames are
    delivered in softirq context, which spinning real-time processes starve (a 23 ms
    stall was seen). So the loop stays SCHED_OTHER; pinning the plant and the controller
    to different CPUs keeps them from preempting each other.
    Returns a description of what was obtained, which the run reports.
    """
    gc.collect()
    gc.freeze()
    gc.disable()
    got = "SCHED_OTHER, gc off"
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        cpus = sorted(os.sched_getaffinity(0))
        if len(cpus) >= 2:
            os.sched_setaffinity(0, {cpus[cpu % len(cpus)]})
            got += f", pinned to CPU {cpus[cpu % len(cpus)]}"
    return got


def background_setup() -> None:
    """For listen-only nodes in a real-time run: lower priority, so the loop's processes come first.

    Threads created afterwards (Rerun's) inherit it. Their large receive buffers absorb
    the bursts they then fall behind by.
    """
    with contextlib.suppress(OSError):
        os.nice(10)
