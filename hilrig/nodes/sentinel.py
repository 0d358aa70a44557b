"""The stall sentinel: a process of its own that only sleeps to 1 kHz ticks and notes when it wakes late.

Pinned beside a real-time loop at SCHED_FIFO (`--cpu N`, sentinel-cpuN.json), it preempts
that loop whenever it wakes, so the loop's own work never delays it: a late wake is the
host's (a vCPU taken away, a higher-priority task), and is evidence the verdict may take
for that loop's CPU (docs/verdict.md). A process, not a thread: a thread would share the
GIL with the loop. One that takes over MAX_FIFO_DUTY of its CPU (under emulation) drops
to SCHED_OTHER, and its report says when: from then on it evidences nothing. It also
samples how busy the machine's CPUs were, every half second (/proc/stat).

It writes sentinel.json at SIGTERM or SIGINT, and every stall to its evidence file.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from hilrig.nodes.bounded import keep
from hilrig.nodes.process import announce_ready
from hilrig.verdict.evidence import EventFile
from hilrig.verdict.sentinel_report import STALLS, SentinelReport, node_name

#: A wake-up this late is a stall of the host (the idle loop's p99 here is about 0.3 ms).
STALL_S = 0.001
MAX_STALLS = 100_000  # a bound on memory: 100 000 stalls is an hour of a very bad host
MAX_CPU_SAMPLES = 100_000  # the machine's CPU time every PARENT_CHECK_S: 14 hours
#: How often it looks whether its parent still lives.
PARENT_CHECK_S = 0.5


@dataclass(frozen=True)
class CpuTicks:
    """The kernel's count of every CPU's time since boot, in clock ticks (/proc/stat's first line)."""

    busy: int  # user, nice, system, irq, softirq and steal
    total: int  # busy, idle and iowait
    steal: int  # the hypervisor's (0 under TCG emulation)


def cpu_ticks() -> CpuTicks | None:
    """The machine's CPU time so far; None off Linux or where /proc/stat cannot be read."""
    try:
        user, nice, system, idle, iowait, irq, softirq, steal = (
            int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9]
        )
    except (OSError, ValueError):
        return None
    busy = user + nice + system + irq + softirq + steal
    return CpuTicks(busy=busy, total=busy + idle + iowait, steal=steal)


#: Its priority at SCHED_FIFO: above any SCHED_OTHER loop; it runs a few microseconds a tick.
FIFO_PRIORITY = 50
#: At SCHED_FIFO it takes its CPU from the loop beside it whenever it wakes. Here a tick
#: costs it 1.3% of its CPU; under emulation (TCG) a wake costs far more, and CI's VM
#: starved its controller with two of them at FIFO. Past this share, over a check period,
#: it drops to SCHED_OTHER and its report says so.
MAX_FIFO_DUTY = 0.05


class DutyWatch:
    """Whether a process's own CPU time, over the wall time since the last look, has passed a share."""

    def __init__(self, limit: float, cpu: float, wall: float) -> None:
        self.limit = limit
        self._cpu, self._wall = cpu, wall
        self.duty = 0.0  # the share over the last period looked at

    def over(self, cpu: float, wall: float) -> bool:
        span = wall - self._wall
        if span <= 0.0:
            return False
        self.duty = (cpu - self._cpu) / span
        self._cpu, self._wall = cpu, wall
        return self.duty > self.limit


def _demote() -> str:
    """Back to SCHED_OTHER: what it now runs at."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (OSError, AttributeError) as exc:
        return f"still SCHED_FIFO (could not drop it: {exc})"
    return "SCHED_OTHER"


def _pin(cpu: int) -> str:
    """Pin this process to *cpu*, at SCHED_FIFO where it may; what it got."""
    os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
    except (OSError, AttributeError) as exc:
        return f"pinned to CPU {cpu}, SCHED_OTHER (SCHED_FIFO refused: {exc})"
    return f"pinned to CPU {cpu}, SCHED_FIFO {FIFO_PRIORITY}"


def run_sentinel(out: Path, period: float = 0.001, cpu: int | None = None) -> int:
    stalls: list[tuple[float, float]] = []
    stall_file = EventFile(STALLS.path(out, node_name(cpu)), STALLS, tuple)  # (tick, late) tuples already
    scheduling = "unpinned, SCHED_OTHER" if cpu is None else _pin(cpu)
    fifo = was_fifo = scheduling.endswith(f"SCHED_FIFO {FIFO_PRIORITY}")
    fifo_until: float | None = None
    start = t0 = time.perf_counter()
    ticks0 = cpu_ticks()
    # The machine's CPU time, at its start and every parent check: how busy its CPUs were
    # over a run's window (hilrig.verdict.attribution.cpu_busy), which no stall of one process
    # shows. The first sample brackets the START of a run shorter than a check period.
    busy: list[tuple[float, int, int]] = [] if ticks0 is None else [(start, ticks0.busy, ticks0.total)]
    k = 0
    parent = os.getppid()
    checked = t0
    duty = DutyWatch(MAX_FIFO_DUTY, time.process_time(), t0)
    try:
        announce_ready(node_name(cpu))  # within the try: a stop that comes right after it still gets a report
        while True:
            k += 1
            tick = t0 + k * period
            if tick - checked > PARENT_CHECK_S:
                checked = tick
                if (c := cpu_ticks()) is not None:
                    keep(busy, (time.perf_counter(), c.busy, c.total), MAX_CPU_SAMPLES)
                if os.getppid() != parent:
                    break  # `hilrig run` was killed: the sentinel, on no bus, would never hear a STOP
                if duty.over(time.process_time(), time.perf_counter()) and fifo:
                    fifo, fifo_until = False, tick - PARENT_CHECK_S  # its share passed over the period before
                    scheduling += (
                        f"; took {duty.duty:.0%} of its CPU at FIFO (over {MAX_FIFO_DUTY:.0%}: emulated?)"
                        f" and dropped to {_demote()} after {tick - start:.1f} s"
                    )
            while (left := tick - time.perf_counter()) > 0:
                time.sleep(left)
            now = time.perf_counter()
            late = now - tick
            if late > STALL_S:
                keep(stalls, (tick, late), MAX_STALLS, stall_file)
            if late > period:  # after a stall, restart the grid rather than burst through the ticks it missed
                t0, k = now, 0
    except KeyboardInterrupt:
        pass
    finally:
        stall_file.close()
        ticks1 = cpu_ticks()
        if ticks1 is not None:
            busy.append((time.perf_counter(), ticks1.busy, ticks1.total))
        report = SentinelReport(
            period_s=period,
            cpu=cpu,
            scheduling=scheduling,
            stall_threshold_s=STALL_S,
            seconds=time.perf_counter() - start,
            duty=duty.duty,
            stalls=stalls,
            stall_count=stall_file.count,
            steal_ticks=None if ticks0 is None or ticks1 is None else ticks1.steal - ticks0.steal,
            cpu_ticks=busy,
            fifo=was_fifo,
            fifo_until=fifo_until,
        )
        path = out / f"{node_name(cpu)}.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(report.to_json())
        tmp.replace(path)
    return 0
