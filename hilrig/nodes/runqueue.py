"""How long this thread waited, ready to run, for a CPU: the kernel's own count.

`/proc/thread-self/schedstat` holds a thread's run-queue wait in nanoseconds. A thread
that sleeps or blocks is not waiting there; one the host did not run while it was ready
is. That is the host's evidence the verdict takes from the controller (docs/verdict.md):
a law that burns or blocks adds nothing to it. The CPU the process's other threads used
meanwhile is taken off, so a controller's own helper thread cannot stand in for the host.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path


@dataclass(slots=True)
class Mark:
    """The thread's counts at a look at its socket (Port), and when the wait on the socket would end, and did."""

    t: float  # host monotonic clock
    wait_s: float  # the thread's run-queue wait since it started
    others_cpu_s: float  # the CPU the process's other threads have used
    until: float = math.inf  # when the read it preceded would give up (its timeout)
    returned: float = math.inf  # when that read returned

    def waited_before(self, t: float) -> float:
        """How long, at most, the thread waited for a CPU from this mark to *t*.

        Blocked on its socket it waits for nothing: only past its timeout (the read's
        wake-up is then not the frame's) and once the read has returned.
        """
        blocked_to = min(t, self.returned)
        return max(blocked_to - self.until, 0.0) + max(t - self.returned, 0.0)


def sched_other() -> bool:
    """Whether this thread runs at SCHED_OTHER (True where the platform cannot say: no evidence depends on it then)."""
    if not hasattr(os, "sched_getscheduler"):
        return True
    return os.sched_getscheduler(0) == os.SCHED_OTHER


def own_processes() -> bool:
    """Whether this process has, or has had, a child: its CPU is the controller's, and no count here takes it off."""
    if not hasattr(os, "times"):
        return False
    t = os.times()
    if t.children_user or t.children_system:
        return True
    try:
        return any(p.read_text().strip() for p in Path("/proc/self/task").glob("*/children"))
    except OSError:
        return False


class RunQueue:
    """The calling thread's run-queue wait; made in, and read from, the thread it measures."""

    PATH = "/proc/thread-self/schedstat"

    def __init__(self) -> None:
        try:
            self._fd: int | None = os.open(self.PATH, os.O_RDONLY)
        except OSError:
            self._fd = None  # not Linux, or a kernel without schedstat: no evidence

    def mark(self) -> Mark | None:
        if self._fd is None:
            return None
        fields = os.pread(self._fd, 64, 0).split()
        return Mark(time.perf_counter(), int(fields[1]) * 1e-9, time.process_time() - time.thread_time())

    @staticmethod
    def waited(since: Mark | None, until: Mark | None, start: float = -math.inf) -> float | None:
        """The wait between two marks that came after *start*, at the least; None without both.

        The other threads' CPU meanwhile is taken off, and so is whatever may have waited
        from *since* to *start* (Mark.waited_before): it cannot be told from what waited after.
        """
        if since is None or until is None:
            return None
        wait = (until.wait_s - since.wait_s) - (until.others_cpu_s - since.others_cpu_s)
        return max(wait - since.waited_before(start), 0.0)

    def close(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)
