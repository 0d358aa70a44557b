"""What every bus node shares: heartbeats, the clock, real-time set-up, its report's outcome.

Its exit codes are hilrig.errors'; its signal handling and readiness, hilrig.nodes.process'.
"""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import time
from collections.abc import Mapping
from typing import Generic, Protocol, TypeVar

import can

from hilrig.errors import BUS_FIX, BusLostError
from hilrig.nodes.process import announce_ready
from hilrig.protocol.vocabulary import ControllerHeartbeatState, RunControlMode
from hilrig.verdict.reports import NodeReport, Outcome

#: Both heartbeats use one value table (CANopen's NMT states), so one enum serves.
HeartbeatState = ControllerHeartbeatState

#: The DBC's Mode value for each `--mode`.
MODES: dict[str, RunControlMode] = {"lockstep": RunControlMode.LOCKSTEP, "realtime": RunControlMode.REALTIME}


def bus_lost(node: str, exc: Exception) -> BusLostError:
    """The error a node ends with when the bus fails under it, saying what to check."""
    return BusLostError(f"{node}: the bus failed ({exc}): {BUS_FIX}")


def peer_died_signals() -> dict[str, signal.Signals]:
    """Signals with which `hilrig run` tells the conductor that a node's process died.

    It sees the exit at once, where the conductor would need its silence timeout to be
    sure. Windows has no SIGUSR1/2: there the silence timeout alone tells.
    """
    names = {"plant": "SIGUSR1", "controller": "SIGUSR2"}
    return {node: getattr(signal, sig) for node, sig in names.items() if hasattr(signal, sig)}


PEER_DIED_SIGNALS = peer_died_signals()
#: Said in a node's report where this OS has none of Linux's scheduling controls.
NOT_LINUX = "CPU pinning and nice are Linux's: skipped on this OS"


R = TypeVar("R", bound=NodeReport)


class ReportingNode(Generic[R]):
    """A node whose outcome is the one in its report: one place to read and set it."""

    report: R

    @property
    def outcome(self) -> Outcome:
        return self.report.outcome

    @outcome.setter
    def outcome(self, value: Outcome) -> None:
        self.report.outcome = value


class Sender(Protocol):
    def send(self, name: str, signals: Mapping[str, float]) -> None: ...


class Node(Protocol):
    outcome: Outcome

    def run(self) -> int: ...

    def close(self) -> None: ...


def run_node(node: Node, name: str) -> int:
    """Announce *name* ready, run the node, and close it (flushing its reports) whatever happens."""
    announce_ready(name)
    try:
        return node.run()
    except KeyboardInterrupt:
        node.outcome = Outcome.INTERRUPTED
        raise
    finally:
        # A second signal (a Ctrl-C reaches the whole group, then the supervisor's SIGTERM
        # follows) must not cut the report and the flush short: closing takes milliseconds.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        node.close()


class Heartbeat:
    """Sends this node's heartbeat every period, from inside the node's own loop."""

    def __init__(self, port: Sender, name: str, period: float) -> None:
        self.port, self.name, self.period = port, name, period
        self._state = HeartbeatState.PREOPERATIONAL
        self._next = 0.0

    @property
    def state(self) -> HeartbeatState:
        return self._state

    @state.setter
    def state(self, state: HeartbeatState) -> None:
        # A change goes out at the next poll, not up to a period later: the conductor holds
        # a silent controller only while its last heartbeat said OPERATIONAL, and a run
        # starts 0.1 s after ARM, which the 0.1 s heartbeat could miss.
        if state != self._state:
            self._next = 0.0
        self._state = state

    def poll(self, now: float) -> None:
        if now >= self._next:
            self.port.send(self.name, {"State": self.state})
            # On a fixed grid, so a loop that polls at a coarser period does not stretch it
            # (from `now`, a 50 ms loop made a 100 ms heartbeat every 150 ms half the time).
            self._next += self.period
            if self._next <= now:  # fell behind by more than a period: restart the grid
                self._next = now + self.period

    def stop(self) -> None:
        """Send the last heartbeat, state STOPPED; a bus that has already failed is not an error here."""
        self.state = HeartbeatState.STOPPED
        with contextlib.suppress(can.CanError):
            self.poll(float("inf"))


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
    got = f"{_policy()}, gc off"
    if cpu is not None and not hasattr(os, "sched_setaffinity"):
        return f"{got}; {NOT_LINUX}"  # macOS and Windows: the loop runs where the OS puts it
    where = pinned_cpu(cpu) if cpu is not None else None
    if where is not None:
        os.sched_setaffinity(0, {where})
        got += f", pinned to CPU {where}"
    return got


def _policy() -> str:
    """This process's scheduling policy, as the kernel has it (inherited: `chrt` may have set another)."""
    if not hasattr(os, "sched_getscheduler"):
        return "SCHED_OTHER"
    policy = os.sched_getscheduler(0)
    names = {getattr(os, n): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR", "SCHED_BATCH", "SCHED_IDLE")}
    realtime = policy in (os.SCHED_FIFO, os.SCHED_RR)
    return names.get(policy, f"policy {policy}") + (f" {os.sched_getparam(0).sched_priority}" if realtime else "")


def pinned_cpu(index: int) -> int | None:
    """The CPU a real-time loop pinned by *index* runs on (the platform 0, the controller 1).

    None where nothing is pinned: one CPU, or no affinity to set (macOS, Windows).
    """
    if not hasattr(os, "sched_getaffinity"):
        return None
    cpus = sorted(os.sched_getaffinity(0))
    return cpus[index % len(cpus)] if len(cpus) >= 2 else None


def background_setup() -> None:
    """For listen-only nodes in a real-time run: lower priority, so the loop's processes come first.

    Threads created afterwards (Rerun's) inherit it. Their large receive buffers absorb
    the bursts they then fall behind by.
    """
    if hasattr(os, "nice"):  # not on Windows, where the listeners simply run at normal priority
        with contextlib.suppress(OSError):
            os.nice(10)
