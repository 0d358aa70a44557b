"""Whose fault a deadline miss was: the controller's, the transport's, or a stall of the host.

A verdict on a controller must not fail it for the host's stalls: these machines wake an
idle process more than 2 ms late dozens of times a minute. Each miss is put to three
signals, in this order. The misses judged are the conductor's, timed on the bus
(hilrig.nodes.responses); a platform's own misses (the emulator's) carry how late its loop
woke, which counts as a stall too.

1. **controller**, when its own compute for that step (measured from reading the Sensor
   frame to sending the command, less the CPU the send took, and with the wait behind its
   previous step less what the host took from that one) exceeds what the host took while
   it computed (preempted, a write held up, a stall a sentinel saw in the window) by half
   the deadline or more: a slow controller cannot hide behind a stall, nor behind the time
   its frame sat queued before it began (a 6 ms step at a 4 ms deadline, read 4.9 ms late,
   was once put to the host);
2. **host stall**, when the platform's own loop woke late for that step, or the sentinel
   (a process that only sleeps to 1 kHz ticks) woke late during the step's window, or
   the Sensor frame sat in the controller's socket (its kernel receive timestamp to the
   controller's read) because the host did not run the controller's process, or the
   host preempted the step mid-compute (its wall time over its own CPU time), or writing
   its command held the CPU past what a write costs (hilrig.nodes.port.WRITE_CPU_S: a
   vCPU taken away is charged to the thread that ran). These parts of one step are disjoint, and
   are summed: over 1 ms, or enough that without them the response would have met the
   deadline, they are the host's. The sentinel, on the other vCPU, cannot see a stall of one process;
3. **controller** again when it was slow at all, else **transport**: the frames were
   late on the bus itself, or in the platform's or the conductor's queue, or the send
   itself took the time (on a udp bus the sender's kernel delivers the frame to every
   socket).

Only controller and transport misses count against the limits. A run whose only trouble
was host stalls is *inconclusive*: it could not judge those cycles.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import ValidationError

from hilrig.nodes.reports import DeadlineMiss, GuardChange, SentinelReport, SlowStep

#: The emulator's loop waking this late for a step is a stall of the host.
WAKE_LATE_S = 0.001


class Cause(enum.StrEnum):
    CONTROLLER = "controller"
    TRANSPORT = "transport"
    HOST_STALL = "host_stall"


@dataclass(frozen=True)
class Stall:
    t: float  # when the sentinel's tick was due, host monotonic clock
    late: float  # how late it woke


@dataclass
class Attribution:
    causes: list[Cause] = field(default_factory=list)

    def count(self, cause: Cause) -> int:
        return sum(c is cause for c in self.causes)

    @property
    def judged(self) -> int:
        """Misses that count against the limits: the controller's and the transport's."""
        return self.count(Cause.CONTROLLER) + self.count(Cause.TRANSPORT)

    def as_dict(self) -> dict[str, int]:
        return {c.value: self.count(c) for c in Cause}


def read_sentinels(run_dir: Path) -> list[SentinelReport]:
    """The reports of every sentinel of a run (one, or one per pinned CPU).

    Empty where none wrote one: not started, or killed.
    """
    reports = []
    for path in sorted(run_dir.glob("sentinel*.json")):
        try:
            reports.append(SentinelReport.model_validate_json(path.read_text()))
        except (OSError, ValidationError):
            continue
    return reports


def stalls_seen(reports: list[SentinelReport]) -> list[Stall] | None:
    """The stalls the sentinels saw, in time order; None when there was no sentinel to see any."""
    if not reports:
        return None
    return sorted((Stall(t, late) for r in reports for t, late in r.stalls), key=lambda s: s.t)


def cpu_busy(reports: list[SentinelReport], start: float, end: float) -> float | None:
    """How busy the machine's CPUs were from *start* to *end* (host monotonic clock), 0 to 1, from /proc/stat.

    From a sentinel's samples (at its start, one every half second, at its end) that
    bracket the window most tightly; None when no sentinel has samples that span time.
    """
    for r in reports:
        samples = r.cpu_ticks
        before = [s for s in samples if s[0] <= start] or samples[:1]
        after = [s for s in samples if s[0] >= end] or samples[-1:]
        if before and after and after[0][2] > before[-1][2]:
            (_, b0, n0), (_, b1, n1) = before[-1], after[0]
            return (b1 - b0) / (n1 - n0)
    return None


def attribute(
    misses: list[DeadlineMiss], slow: list[SlowStep], stalls: list[Stall] | None, deadline_s: float
) -> Attribution:
    by_step: dict[int, list[SlowStep]] = {}
    for s in slow:
        by_step.setdefault(s.step & 0xFF, []).append(s)
    stalls = sorted(stalls or [], key=lambda s: s.t)
    out = Attribution()
    for m in misses:
        start, end = m.t_sent - WAKE_LATE_S, m.t_sent + deadline_s
        # The controller's slow step with this 8-bit step number, whose frame arrived close to
        # this one's send (its read, less the time it sat queued: a long stall reads late).
        mine = [s for s in by_step.get(m.step & 0xFF, ()) if abs(s.t_rx - s.queued_s - m.t_sent) < deadline_s + 0.05]
        # Its own cost: the step's compute less the send's CPU (the transport's), and the
        # backlog of the step before still running less what the host took from that step.
        compute = max(
            [s.compute_s - (s.write_cpu_s or 0.0) + s.backlog_s - s.backlog_host_s for s in mine], default=0.0
        )
        seen = [s.late for s in stalls if s.t < end and s.t + s.late > start]  # the sentinels' and the emulator's
        # Of that cost, what the host took while the step ran: what it took from the thread,
        # or a stall seen in the window (a vCPU taken away reads as the thread's own CPU).
        # Not the wait before the step began: time the frame sat queued excuses no compute.
        inside = max([_host_inside(s) for s in mine] + seen, default=0.0)
        # The host stalled for this step: a node's own loop woke late, the sentinel slept
        # through the window, or the controller's process let the frame sit in its queue.
        host_late = max([m.wake_late_s] + seen + [_host_part(s) for s in mine])
        # Or less than that, but without it the response would have met the deadline: under
        # a 1 ms deadline (500 Hz), a frame read 0.85 ms after it came, then computed in
        # 0.21 ms, was put to the transport (362 of one run's 363 transport misses were so).
        explains = m.latency_s is not None and host_late > 0.0 and m.latency_s - host_late <= deadline_s
        if compute and compute - inside >= 0.5 * deadline_s:
            cause = Cause.CONTROLLER  # more compute than a stall of the host explains
        elif host_late > WAKE_LATE_S or explains:
            cause = Cause.HOST_STALL
        else:
            # Slow at all: its compute alone took half the deadline (a record may be its queue wait only).
            cause = Cause.CONTROLLER if compute > 0.5 * deadline_s else Cause.TRANSPORT
        out.causes.append(cause)
    return out


def _host_inside(s: SlowStep) -> float:
    """What the host took of one step while it computed: preempted, and holding the CPU in its write."""
    return (s.compute_s - s.cpu_s if s.cpu_s is not None else 0.0) + s.write_host_s


def _host_part(s: SlowStep) -> float:
    """What the host took of one step, as the controller measured it: disjoint parts, summed."""
    return (
        s.queued_s  # the frame sat in its socket, the process not running
        + _host_inside(s)  # preempted mid-step, and writing its command held the CPU past what a write costs
        + s.backlog_host_s  # the step before, the host's part of it, held this frame up
    )


def host_latch(
    guard: list[GuardChange],
    stalls: list[Stall] | None,
    hold_s: float,
    rig_broke: Callable[[int], bool],
    dt: float,
) -> GuardChange | None:
    """The first latch of the controller's failsafe that a stall of the host explains, if any.

    A sensor silence past the hold time (the watchdog's) latches the failsafe until the rig
    is re-armed, as it must on a real rig. Here it is the host's doing when, less the time
    the host stalled within it, the silence would have been short enough to be held: then
    what the run shows from there on is the failsafe's, and cannot be judged.

    One that the rig's own fault caused is the fault's: the run steps in the silence that
    *rig_broke* says the rig broke, with the one period a sample is waited for, pass the
    hold by themselves (a two-frame drop, held by the rule at 100 Hz, reaches the 30 ms
    hold and does not pass it). Not a fault that merely touches it: in the VM's guest a silence of
    1.05 s at 20 Hz (hold 1 s) began at a two-frame corruption and latched on the first
    step of a counter skip a second later; the fault at the latch's step did not make it.
    """
    for g in guard:
        if g.state != "latched" or g.cause != "missing" or g.t is None:
            continue
        silent_steps = max(1, round(g.silence_ms / 1000 / dt))
        broken = sum(rig_broke(j) for j in range(g.step - silent_steps + 1, g.step + 1))
        if (broken + 1) * dt > hold_s + 1e-9:
            continue
        start = g.t - g.silence_ms / 1000
        stalled = sum(max(min(s.t + s.late, g.t) - max(s.t, start), 0.0) for s in stalls or ())
        if stalled > 0.0 and g.silence_ms / 1000 - stalled <= hold_s:
            return g
    return None
