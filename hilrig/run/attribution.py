"""Whose fault a deadline miss was: the controller's, the transport's, or a stall of the host.

A verdict on a controller must not fail it for the host's stalls: these machines wake an
idle process more than 2 ms late dozens of times a minute. Each miss is put to three
signals, in this order. The misses judged are the conductor's, timed on the bus
(hilrig.nodes.responses); a platform's own misses (the emulator's) carry how late its loop
woke, which counts as a stall too.

1. **controller**, when its own compute for that step (measured from reading the Sensor
   frame to sending the command, less the CPU the send took, and with its frame's wait
   behind the controller's own work on the frames before it: hilrig.nodes.controller.
   OwnBacklog, for after a stall the frames queued meanwhile are taken back to back, and
   that wait is the stall's) exceeds what the host took while
   it computed (preempted, a write held up, a stall a sentinel saw in the window) by half
   the deadline or more: a slow controller cannot hide behind a stall, nor behind the time
   its frame sat queued before it began (a 6 ms step at a 4 ms deadline, read 4.9 ms late,
   was once put to the host);
2. **host stall**, when the platform's own loop woke late for that step, or the sentinel
   (a process that only sleeps to 1 kHz ticks) woke late during the step's window, or
   the Sensor frame sat in the controller's socket (its kernel receive timestamp to the
   controller's read) because the host did not run the controller's process, or the
   host preempted it between that read and the step's start, or mid-compute (its wall
   time over its own CPU time), or its law's CPU time was more than the law took run
   again on a copy of its state with the same input, and the run's median step with it
   (hilrig.nodes.controller.LawRetimer: this kernel charges its interrupt work to the
   thread that ran), or writing its command held the CPU past what a write costs
   (hilrig.nodes.port.WRITE_CPU_S: a vCPU taken away is charged to the thread that ran).
   These parts of one step are disjoint, and are summed: over 1 ms, or enough that
   without them the response would have met the deadline, they are the host's. The
   sentinel, on the other vCPU, cannot see a stall of one process;
3. **controller** again when it was slow at all, else **transport**: the frames were
   late on the bus itself, or in the platform's or the conductor's queue, or the send
   itself took the time (on a udp bus the sender's kernel delivers the frame to every
   socket).

Only controller and transport misses count against the limits. A run whose only trouble
was host stalls is *inconclusive*: it could not judge those cycles.

The evidence is read whole from the run's evidence files (hilrig.nodes.evidence: every
miss, slow step, late wake and stall, as the nodes streamed them), and the misses are
judged in batches of their time (attribute_evidence); the reports' lists, their first
MAX_EVENTS of each, serve only a run that has no files.
"""

from __future__ import annotations

import bisect
import enum
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import numpy as np
from pydantic import BaseModel, TypeAdapter, ValidationError

from hilrig.errors import EvidenceError
from hilrig.nodes.bounded import whole_until
from hilrig.nodes.evidence import EVIDENCE_DIR, INT, Layout
from hilrig.nodes.reports import LATE_WAKES, MISSES, SLOW_STEPS, DeadlineMiss, GuardChange, LateWake, SlowStep
from hilrig.nodes.sentinel import MAX_STALLS, STALLS, SentinelReport
from hilrig.safety import WatchdogLatch

#: The emulator's loop waking this late for a step is a stall of the host.
WAKE_LATE_S = 0.001
#: A slow step is a miss's when its frame arrived (read, less the time it sat queued) within
#: the deadline and this of the miss's send: its 8-bit step number repeats every 256 steps.
SLOW_MATCH_S = 0.05


class Cause(enum.StrEnum):
    CONTROLLER = "controller"
    TRANSPORT = "transport"
    HOST_STALL = "host_stall"


@dataclass(frozen=True)
class Stall:
    t: float  # when the sentinel's tick was due, host monotonic clock
    late: float  # how late it woke


#: A stall this long or longer is looked at for every window (StallIndex): there are few.
LONG_STALL_S = 0.1


class StallIndex:
    """The stalls, sorted by when they began, for finding those that overlap a window quickly.

    Every miss looks for the stalls in its window. Scanning them all cost 1.5 s for 1000
    misses against 10 000 stalls here, and grows as their product: an hour at 1 kHz has
    hundreds of thousands of misses and up to 100 000 stalls a sentinel. A stall that
    overlaps [start, end) began before *end*, and at most its length before *start*:
    bisected on its start, bounded by the longest of the short ones; the long ones
    (LONG_STALL_S or more) are each checked. Kept as two lists of floats, not as Stall
    objects: an evidence file's stalls come as arrays (Evidence.read).
    """

    def __init__(self, stalls: Iterable[Stall] = ()) -> None:
        stalls = list(stalls)
        self._build([s.t for s in stalls], [s.late for s in stalls])

    @classmethod
    def of_arrays(cls, t: np.ndarray, late: np.ndarray) -> StallIndex:
        index = cls.__new__(cls)
        index._build(t.tolist(), late.tolist())
        return index

    def _build(self, t: list[float], late: list[float]) -> None:
        short = sorted((a, b) for a, b in zip(t, late, strict=True) if b < LONG_STALL_S)
        self._starts = [a for a, _ in short]
        self._lates = [b for _, b in short]
        self._reach = max(self._lates, default=0.0)
        self._long = [Stall(a, b) for a, b in zip(t, late, strict=True) if b >= LONG_STALL_S]

    def __len__(self) -> int:
        return len(self._starts) + len(self._long)

    def overlapping(self, start: float, end: float) -> list[Stall]:
        """The stalls that began before *end* and ended after *start*."""
        lo = bisect.bisect_left(self._starts, start - self._reach)
        hi = bisect.bisect_left(self._starts, end)
        starts, lates = self._starts, self._lates
        found = [Stall(starts[i], lates[i]) for i in range(lo, hi) if starts[i] + lates[i] > start]
        return found + [s for s in self._long if s.t < end and s.t + s.late > start]


def _index(stalls: Sequence[Stall] | StallIndex | None) -> StallIndex:
    return stalls if isinstance(stalls, StallIndex) else StallIndex(stalls or ())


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


#: Reads a sentinel's file, checking each field's type (its writer imports no pydantic).
SENTINEL_REPORT = TypeAdapter(SentinelReport)


def read_sentinels(run_dir: Path) -> list[SentinelReport]:
    """The reports of every sentinel of a run (one, or one per pinned CPU).

    Empty where none wrote one: not started, or killed.
    """
    reports = []
    for path in sorted(run_dir.glob("sentinel*.json")):
        try:
            reports.append(SENTINEL_REPORT.validate_json(path.read_text()))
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


def evidence_until(slow: list[SlowStep], late_wakes: list[LateWake], sentinels: list[SentinelReport]) -> float:
    """Until when every list a miss is judged on holds all its events (hilrig.nodes.reports.whole_until).

    A long run at 1 kHz can fill its slow steps or late wakes long before its misses (the
    hour at 1 kHz attributed 4 804 of its misses so): a miss past the last one kept would
    lose its evidence, and read as the transport's.
    """
    return min(
        whole_until([s.t_rx for s in slow]),
        whole_until([w.t for w in late_wakes]),
        *(whole_until([t for t, _ in r.stalls], MAX_STALLS) for r in sentinels),
    )


def attribute(
    misses: Sequence[DeadlineMiss],
    slow: Sequence[SlowStep],
    stalls: Sequence[Stall] | StallIndex | None,
    deadline_s: float,
    until: float = math.inf,
) -> Attribution:
    """Each miss's cause, for the misses sent up to *until* (evidence_until); the rest are not attributed."""
    by_step: dict[int, list[SlowStep]] = {}
    for s in slow:
        by_step.setdefault(s.step & 0xFF, []).append(s)
    index = _index(stalls)
    near = deadline_s + SLOW_MATCH_S
    out = Attribution()
    for m in misses:
        if m.t_sent > until:
            continue  # judged in about, not exactly, the order they were sent
        start, end = m.t_sent - WAKE_LATE_S, m.t_sent + deadline_s
        # The controller's slow step with this 8-bit step number, whose frame arrived close to
        # this one's send (its read, less the time it sat queued: a long stall reads late).
        mine = [s for s in by_step.get(m.step & 0xFF, ()) if abs(s.t_rx - s.queued_s - m.t_sent) < near]
        # Its own cost: the step's compute less the send's CPU (the transport's), and its wait
        # behind the controller's own work on the frames before it (OwnBacklog).
        compute = max([s.compute_s - (s.write_cpu_s or 0.0) + _own_backlog(s) for s in mine], default=0.0)
        seen = [s.late for s in index.overlapping(start, end)]  # the sentinels' and the emulator's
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
        # A step the controller computed and did not answer, being late (superseded), is judged
        # on the answer it would have sent: its read and compute. At 1 kHz here, 41 of a run's
        # 44 transport misses were such steps, read 0.9-1.4 ms after the frame came, of which
        # it had sat 0.7-1.0 ms in the controller's socket, and computed in 20-70 us.
        latency = m.latency_s
        if latency is None and (unsent := [s for s in mine if not s.sent]):
            latency = max(s.t_rx + s.compute_s for s in unsent) - m.t_sent
        explains = latency is not None and host_late > 0.0 and latency - host_late <= deadline_s
        if compute and compute - inside >= 0.5 * deadline_s:
            cause = Cause.CONTROLLER  # more compute than a stall of the host explains
        elif host_late > WAKE_LATE_S or explains:
            cause = Cause.HOST_STALL
        else:
            # Slow at all: its compute alone took half the deadline (a record may be its queue wait only).
            cause = Cause.CONTROLLER if compute > 0.5 * deadline_s else Cause.TRANSPORT
        out.causes.append(cause)
    return out


#: Misses attributed at a time from the evidence files (attribute_evidence): each batch
#: takes the slow steps of its span of time only, so memory holds one batch's models.
BATCH = 1000


def dtype_of(layout: Layout) -> np.dtype:
    """The numpy record of an evidence file's layout: its struct's fields, little-endian, unpadded."""
    return np.dtype([(name, "<i8" if code == INT else "<f8") for name, code in layout.fields])


def read_events(path: Path, layout: Layout) -> np.ndarray | None:
    """An evidence file's records (hilrig.nodes.evidence), up to its last whole one; None when there is none."""
    dtype, header = dtype_of(layout), layout.header
    try:
        with path.open("rb") as f:
            head = f.read(len(header))
        size = path.stat().st_size
    except FileNotFoundError:
        return None
    if head != header[: len(head)]:
        raise EvidenceError(
            f"{path}: not a file of {layout.kind} as this hilrig writes them (its first line: {head[:120]!r});"
            " a run of another version: judge it with that version"
        )
    n = max(size - len(header), 0) // dtype.itemsize
    # Mapped, not read: an hour's slow steps are 137 MB of pages the kernel can drop again.
    return np.memmap(path, dtype=dtype, mode="r", offset=len(header), shape=(n,)) if n else np.zeros(0, dtype=dtype)


_M = TypeVar("_M", bound=BaseModel)


def _models(records: np.ndarray, model: type[_M]) -> list[_M]:
    """Records as models, each NaN of an optional field as None (the files write None as NaN)."""
    names = records.dtype.names or ()
    nullable = {i for i, n in enumerate(names) if model.model_fields[n].annotation == (float | None)}
    out = []
    for row in records.tolist():
        values = {n: (None if i in nullable and v != v else v) for i, (n, v) in enumerate(zip(names, row, strict=True))}
        out.append(model.model_construct(**values))
    return out


@dataclass(frozen=True)
class Evidence:
    """What a run's deadline misses are judged on, read whole from its evidence files.

    The reports keep the first MAX_EVENTS of each list; these files keep every event
    (hilrig.nodes.evidence), so a long run's misses are all attributed.
    """

    misses: np.ndarray
    slow: np.ndarray  # the controller's slow steps (none for an outside controller)
    #: The sentinels' stalls and the platform's own late steps (hilrig.run.supervisor says why both).
    stalls: StallIndex
    #: The sentinels' stalls alone; None when no sentinel wrote a file.
    sentinel_stalls: int | None

    @classmethod
    def read(cls, run_dir: Path, judge: str) -> Evidence | None:
        """The evidence of the run in *run_dir*, whose misses *judge* (conductor, or controller on its timer) wrote.

        None when *judge* wrote no misses file (a run from before the files, or one that
        never started): the reports' lists are then all there is.
        """
        misses = read_events(MISSES.path(run_dir, judge), MISSES)
        if misses is None:
            return None
        slow = read_events(SLOW_STEPS.path(run_dir, "controller"), SLOW_STEPS)
        sentinel = [
            a
            for f in sorted((run_dir / EVIDENCE_DIR).glob(f"sentinel*.{STALLS.kind}.bin"))
            if (a := read_events(f, STALLS)) is not None
        ]
        starts, lates = [np.zeros(0)] + [a["t"] for a in sentinel], [np.zeros(0)] + [a["late"] for a in sentinel]
        if (wakes := read_events(LATE_WAKES.path(run_dir, "plant"), LATE_WAKES)) is not None:
            starts.append(wakes["t"])
            lates.append(wakes["late_s"])
        return cls(
            misses=misses,
            slow=slow if slow is not None else np.zeros(0, dtype=dtype_of(SLOW_STEPS)),
            stalls=StallIndex.of_arrays(np.concatenate(starts), np.concatenate(lates)),
            sentinel_stalls=sum(len(a) for a in sentinel) if sentinel else None,
        )


def _may_match(steps: np.ndarray, arrival: np.ndarray, misses: np.ndarray, near: float) -> np.ndarray:
    """Which slow steps may be a miss's (attribute()'s match), as a mask: those of a missed step number near its send.

    Only those are made models, which was 80 % of the cost (2.2 of 2.7 s here): their time
    in buckets *near* wide, a match's arrival is within a bucket of the miss's send.
    """

    def keys(t: np.ndarray, step: np.ndarray, shift: int = 0) -> np.ndarray:
        return (np.floor(t / near).astype(np.int64) + shift) * 256 + (step & 0xFF)

    missed = np.unique(keys(misses["t_sent"], misses["step"]))
    return (
        np.isin(keys(arrival, steps), missed)
        | np.isin(keys(arrival, steps, -1), missed)
        | np.isin(keys(arrival, steps, 1), missed)
    )


def attribute_evidence(ev: Evidence, deadline_s: float, batch: int = BATCH) -> Attribution:
    """Every miss's cause (attribute()), from a run's evidence files: in batches, in the order they were sent.

    Each batch takes the slow steps whose frames arrived within its span of time (their
    read less the time they sat queued, the match attribute() makes), so it judges each
    miss on the same slow steps as attribute() on the whole lists would.
    """
    by_send = np.argsort(ev.misses["t_sent"], kind="stable")
    arrival = ev.slow["t_rx"] - ev.slow["queued_s"]
    by_arrival = np.argsort(arrival, kind="stable")  # indices, not a sorted copy of the records
    arrival = arrival[by_arrival]
    near = deadline_s + SLOW_MATCH_S
    out = Attribution()
    for i in range(0, len(by_send), batch):
        part = ev.misses[by_send[i : i + batch]]
        lo = int(np.searchsorted(arrival, part["t_sent"][0] - near, "left"))
        hi = int(np.searchsorted(arrival, part["t_sent"][-1] + near, "right"))
        span = by_arrival[lo:hi]
        candidates = span[_may_match(ev.slow["step"][span], arrival[lo:hi], part, near)]
        steps = _models(ev.slow[candidates], SlowStep)
        out.causes += attribute(_models(part, DeadlineMiss), steps, ev.stalls, deadline_s).causes
    return out


def _own_backlog(s: SlowStep) -> float:
    """How long a step's frame waited behind the controller's own work alone (older reports: less the host's part)."""
    return s.backlog_own_s if s.backlog_own_s is not None else s.backlog_s - s.backlog_host_s


def _host_inside(s: SlowStep) -> float:
    """What the host took of one step while it computed: preempted, CPU its law did not need, its write held up."""
    return (s.compute_s - s.cpu_s if s.cpu_s is not None else 0.0) + s.law_host_s + s.write_host_s


def _host_part(s: SlowStep) -> float:
    """What the host took of one step, as the controller measured it: disjoint parts, summed."""
    return (
        s.queued_s  # the frame sat in its socket, the process not running
        + s.read_host_s  # read, then preempted before the step began
        + _host_inside(s)  # preempted mid-step, and writing its command held the CPU past what a write costs
        + s.backlog_host_s  # the step before, the host's part of it, held this frame up
    )


def _stalls_explain(t: float, silence_s: float, hold_s: float, stalls: Sequence[Stall] | StallIndex | None) -> bool:
    """Whether, less the time the host stalled within it, a silence ending at *t* would have been held.

    The stalls' union, not their sum: both sentinels see a stop of the whole host at once.
    """
    start = t - silence_s
    spans = sorted((max(s.t, start), min(s.t + s.late, t)) for s in _index(stalls).overlapping(start, t))
    stalled, reach = 0.0, start
    for lo, hi in spans:
        lo = max(lo, reach)
        if hi > lo:
            stalled += hi - lo
            reach = hi
    return stalled > 0.0 and silence_s - stalled <= hold_s


def _rig_made(step: int, silence_s: float, hold_s: float, rig_broke: Callable[[int], bool], dt: float) -> bool:
    """Whether the run steps in a silence ending at run step *step* that the rig broke pass the hold by themselves.

    With the one period a sample (or a command) is waited for. A fault that merely touches
    a silence does not make it: in the VM's guest a silence of 1.05 s at 20 Hz (hold 1 s)
    began at a two-frame corruption and latched on the first step of a counter skip a
    second later. A two-frame drop, held by the rule at 100 Hz, reaches the 30 ms hold
    and does not pass it.
    """
    silent_steps = max(1, round(silence_s / dt))
    broken = sum(rig_broke(j) for j in range(step - silent_steps + 1, step + 1))
    return (broken + 1) * dt > hold_s + 1e-9


def host_latch(
    guard: list[GuardChange],
    stalls: Sequence[Stall] | StallIndex | None,
    hold_s: float,
    rig_broke: Callable[[int], bool],
    dt: float,
) -> GuardChange | None:
    """The first latch of the controller's failsafe that a stall of the host explains, if any.

    A sensor silence past the hold time (the watchdog's) latches the failsafe until the rig
    is re-armed, as it must on a real rig. Here it is the host's doing when, less the time
    the host stalled within it, the silence would have been short enough to be held: then
    what the run shows from there on is the failsafe's, and cannot be judged. One that the
    rig's own fault made (*rig_broke*, the Sensor side) is the fault's.
    """
    for g in guard:
        if g.state != "latched" or g.cause != "missing" or g.t is None:
            continue
        silence = g.silence_ms / 1000
        if not _rig_made(g.step, silence, hold_s, rig_broke, dt) and _stalls_explain(g.t, silence, hold_s, stalls):
            return g
    return None


def host_watchdog_latch(
    latch: WatchdogLatch | None,
    stalls: Sequence[Stall] | StallIndex | None,
    timeout_s: float,
    rig_broke: Callable[[int], bool],
    dt: float,
) -> WatchdogLatch | None:
    """The platform's first latch of its failsafe, when a stall of the host explains it (host_latch's rule).

    A CI run here: both sentinels saw the host stop 23 and 29 ms at once, the emulator's
    next three steps had no command, and its 30 ms watchdog latched the servo at trim for
    the last 1.8 s, failing tracking at 1.95 deg. One the rig's own fault made on the
    command side (*rig_broke*) is the fault's.
    """
    if latch is None or _rig_made(latch.step, latch.silence_s, timeout_s, rig_broke, dt):
        return None
    return latch if _stalls_explain(latch.t, latch.silence_s, timeout_s, stalls) else None
