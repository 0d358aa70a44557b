"""Whose fault a deadline miss was: the rule of docs/verdict.md, in one place.

A miss is the host's only on evidence that does not depend on the controller's own
timing, clipped to the step's window (its frame's arrival to its command's send): the
kernel's count of its thread's run-queue wait, or a late wake of the SCHED_FIFO stall
sentinel pinned to its CPU. It is the host's only when the response, less that evidence,
would have met the deadline. Otherwise it is the controller's when its step took over
SLOW_SHARE of the deadline (it recorded the step), and the transport's when it did not.
An outside controller is never excused by this host. The evidence is read whole from the
run's evidence files; a file that cannot be read, or holds fewer events than its node
counted, is an EvidenceError: the deadline check fails with it, and nothing is excused.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import BaseModel, TypeAdapter, ValidationError

from hilrig.errors import EvidenceError
from hilrig.safety import WatchdogLatch
from hilrig.verdict.evidence import INT, Layout
from hilrig.verdict.reports import LATE_WAKES, MISSES, STEPS, ControllerReport, GuardChange, Outcome
from hilrig.verdict.sentinel_report import STALLS, SentinelReport, node_name


class Cause(enum.StrEnum):
    CONTROLLER = "controller"
    TRANSPORT = "transport"
    HOST_STALL = "host_stall"


class Evidence(enum.StrEnum):
    """What showed a miss to be the host's."""

    RUN_QUEUE = "run_queue"  # the controller's thread waited, ready, for its CPU
    SENTINEL = "sentinel"  # the FIFO sentinel on its CPU woke late


class Spans:
    """Stretches of host time taken from a CPU (stall sentinels' late wakes), merged, to measure overlaps quickly."""

    def __init__(self, starts: Iterable[float] = (), lengths: Iterable[float] = ()) -> None:
        lo: list[float] = []
        hi: list[float] = []
        for t, n in sorted(zip(starts, lengths, strict=True)):
            if hi and t <= hi[-1]:
                hi[-1] = max(hi[-1], t + n)
            else:
                lo.append(float(t))
                hi.append(float(t + n))
        self._lo, self._hi = np.array(lo), np.array(hi)
        self._before = np.concatenate([[0.0], np.cumsum(self._hi - self._lo)])  # total length before each span

    def __len__(self) -> int:
        return len(self._lo)

    def covered(self, lo: np.ndarray | float, hi: np.ndarray | float) -> np.ndarray:
        """How much of each window [lo, hi] the spans cover."""
        return np.maximum(self._upto(np.asarray(hi, float)) - self._upto(np.asarray(lo, float)), 0.0)

    def _upto(self, t: np.ndarray) -> np.ndarray:
        if not len(self._lo):
            return np.zeros_like(t)
        i = np.searchsorted(self._lo, t, side="right")  # spans that began by t
        j = np.maximum(i - 1, 0)
        part = np.minimum(t, self._hi[j]) - self._lo[j]
        return np.where(i > 0, self._before[j] + part, 0.0)

    @classmethod
    def union(cls, *parts: tuple[np.ndarray, np.ndarray]) -> Spans:
        none = np.zeros(0)
        return cls(np.concatenate([none] + [p[0] for p in parts]), np.concatenate([none] + [p[1] for p in parts]))


@dataclass
class Attribution:
    causes: list[Cause] = field(default_factory=list)
    #: Of the host's, how many each kind of evidence excused (the larger of the two, where both).
    excused_by: dict[str, int] = field(default_factory=lambda: {e.value: 0 for e in Evidence})

    def count(self, cause: Cause) -> int:
        return sum(c is cause for c in self.causes)

    @property
    def judged(self) -> int:
        """Misses that count against the limits: the controller's and the transport's."""
        return self.count(Cause.CONTROLLER) + self.count(Cause.TRANSPORT)

    def as_dict(self) -> dict[str, int]:
        return {c.value: self.count(c) for c in Cause}


def attribute(
    misses: np.ndarray,
    steps: np.ndarray,
    host: Spans,
    deadline_s: float,
    period_s: float,
    external: bool = False,
    timer: bool = False,
) -> Attribution:
    """Every miss's cause, from the records of the evidence files (dtype_of MISSES and STEPS).

    *host*: the FIFO sentinel's stalls on the controller's CPU, evidence only for a step its
    thread ran below it (SCHED_OTHER). *external*: an outside controller, whose every miss is
    its own. *timer*: the controller's own ticks, which no bus carries: a miss with no record
    is its own too.
    """
    n = len(misses)
    if external:
        return Attribution([Cause.CONTROLLER] * n)
    mine = match(misses, steps, 64 * period_s)
    has = mine >= 0
    s = steps[np.where(has, mine, 0)] if len(steps) else np.zeros(n, dtype=steps.dtype)
    end = np.where(np.isnan(s["sent"]), s["law_end"], s["sent"])  # not sent: the answer it would have sent
    latency = misses["latency_s"]
    response = np.where(np.isnan(latency), end - misses["t_sent"], latency)
    runq = np.nan_to_num(s["runq_s"], nan=0.0)
    seen = np.where(s["sched_other"] != 0, host.covered(s["arrived"], end), 0.0)
    taken = np.maximum(runq, seen)
    excused = has & (taken > 0.0) & (response - taken <= deadline_s)  # not safety.missed, once taken off
    # No record: its step took under SLOW_SHARE of the deadline, and the bus the rest.
    causes = np.where(excused, 2, np.where(has | timer, 0, 1))
    by = {Evidence.RUN_QUEUE.value: int((excused & (runq >= seen)).sum())}
    by[Evidence.SENTINEL.value] = int(excused.sum()) - by[Evidence.RUN_QUEUE.value]
    order = (Cause.CONTROLLER, Cause.TRANSPORT, Cause.HOST_STALL)
    return Attribution([order[c] for c in causes.tolist()], by)


def match(misses: np.ndarray, steps: np.ndarray, near: float) -> np.ndarray:
    """Each miss's step record: the one with its 8-bit step number nearest in time within *near*; -1 where none.

    The number repeats every 256 periods, so *near* stays well under 128 of them.
    """
    out = np.full(len(misses), -1, dtype=np.int64)
    if not len(steps) or not len(misses):
        return out
    step_key, miss_key = steps["step"] & 0xFF, misses["step"] & 0xFF
    for key in np.intersect1d(step_key, miss_key):
        idx = np.flatnonzero(step_key == key)
        idx = idx[np.argsort(steps["arrived"][idx], kind="stable")]
        t = steps["arrived"][idx]
        which = np.flatnonzero(miss_key == key)
        at = misses["t_sent"][which]
        right = np.clip(np.searchsorted(t, at), 0, len(t) - 1)
        left = np.clip(right - 1, 0, len(t) - 1)
        best = np.where(np.abs(t[left] - at) <= np.abs(t[right] - at), left, right)
        close = np.abs(t[best] - at) <= near
        out[which[close]] = idx[best[close]]
    return out


#: Reads a sentinel's file, checking each field's type (its writer imports no pydantic).
SENTINEL_REPORT = TypeAdapter(SentinelReport)


def read_sentinels(run_dir: Path) -> list[SentinelReport]:
    """The reports of every sentinel of a run (one, or one per pinned CPU); empty where none wrote one."""
    reports = []
    for path in sorted(run_dir.glob("sentinel*.json")):
        try:
            reports.append(SENTINEL_REPORT.validate_json(path.read_text()))
        except (OSError, ValidationError):
            continue
    return reports


def cpu_busy(reports: list[SentinelReport], start: float, end: float) -> float | None:
    """How busy the machine's CPUs were from *start* to *end* (host monotonic clock), 0 to 1, from /proc/stat.

    From a sentinel's samples that bracket the window most tightly; None when none span time.
    """
    for r in reports:
        samples = r.cpu_ticks
        before = [s for s in samples if s[0] <= start] or samples[:1]
        after = [s for s in samples if s[0] >= end] or samples[-1:]
        if before and after and after[0][2] > before[-1][2]:
            (_, b0, n0), (_, b1, n1) = before[-1], after[0]
            return (b1 - b0) / (n1 - n0)
    return None


def dtype_of(layout: Layout) -> np.dtype:
    """The numpy record of an evidence file's layout: its struct's fields, little-endian, unpadded."""
    return np.dtype([(name, "<i8" if code == INT else "<f8") for name, code in layout.fields])


def records(events: Iterable[BaseModel], layout: Layout) -> np.ndarray:
    """Events as the records their evidence file holds (None as NaN): what attribute() takes."""
    rows = [tuple(np.nan if (v := getattr(e, n)) is None else v for n in layout.names) for e in events]
    return np.array(rows, dtype=dtype_of(layout))


def read_events(path: Path, layout: Layout) -> np.ndarray | None:
    """An evidence file's records (hilrig.verdict.evidence), up to its last whole one; None when there is none."""
    dtype, header = dtype_of(layout), layout.header
    try:
        with path.open("rb") as f:
            head = f.read(len(header))
        size = path.stat().st_size
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise EvidenceError(f"{path}: cannot be read ({exc.strerror}); run it again") from None
    if head != header[: len(head)]:
        raise EvidenceError(
            f"{path}: not a file of {layout.kind} as this hilrig writes them (its first line: {head[:120]!r});"
            " a run of another version: judge it with that version"
        )
    n = max(size - len(header), 0) // dtype.itemsize
    # Mapped, not read: an hour's records are pages the kernel can drop again.
    return np.memmap(path, dtype=dtype, mode="r", offset=len(header), shape=(n,)) if n else np.zeros(0, dtype=dtype)


def _whole(path: Path, layout: Layout, counted: int, who: str) -> np.ndarray:
    """The records of *path*, which must hold every one of the *counted* events its node said it had."""
    records = read_events(path, layout)
    n = 0 if records is None else len(records)
    if n != counted:
        raise EvidenceError(
            f"{path}: {n} {layout.kind} records where the {who} counted {counted}: the evidence is incomplete"
            " (a node killed before its files closed?), so no miss is excused; run it again"
        )
    return records if records is not None else np.zeros(0, dtype=dtype_of(layout))


Parts = list[tuple[np.ndarray, np.ndarray]]


def _sentinel_stalls(run_dir: Path, sentinels: list[SentinelReport], cpu: int | None) -> Parts:
    """The stalls of the FIFO sentinels on CPU *cpu* (None: every CPU), each only up to its drop from FIFO."""
    parts: Parts = []
    for r in sentinels:
        if not r.fifo or r.cpu is None or (cpu is not None and r.cpu != cpu):
            continue
        try:
            stalls = read_events(STALLS.path(run_dir, node_name(r.cpu)), STALLS)
        except EvidenceError:
            continue  # evidence that cannot be read excuses nothing
        t = np.zeros(0) if stalls is None else np.asarray(stalls["t"])
        late = np.zeros(0) if stalls is None else np.asarray(stalls["late"])
        if len(t) != r.stall_count or not np.all((late > 0.0) & (late <= r.seconds) & np.isfinite(t)):
            continue  # not the stalls its report counts: a file of another run, or broken
        if r.fifo_until is not None:
            keep = t < r.fifo_until
            t, late = t[keep], np.minimum(late[keep], r.fifo_until - t[keep])
        parts.append((t, late))
    return parts


@dataclass(frozen=True)
class RunEvidence:
    """What a run's misses are judged on, read whole from its evidence files."""

    misses: np.ndarray
    steps: np.ndarray  # the controller's slow steps (none for an outside controller)
    host: Spans  # the FIFO sentinel on the controller's CPU: its stalls, up to its drop

    @classmethod
    def read(
        cls,
        run_dir: Path,
        judge: str,
        counted: int,
        controller: ControllerReport | None,
        sentinels: list[SentinelReport],
    ) -> RunEvidence:
        """*judge* (conductor, or controller on its timer) counted *counted* misses; *controller* None: outside."""
        misses = _whole(MISSES.path(run_dir, judge), MISSES, counted, judge)
        if controller is None:
            return cls(misses, np.zeros(0, dtype=dtype_of(STEPS)), Spans())
        if controller.outcome is Outcome.MISSING and counted:
            raise EvidenceError(f"{run_dir}/controller.json: the controller wrote no report, so no miss is excused")
        steps = _whole(STEPS.path(run_dir, "controller"), STEPS, controller.slow_steps, "controller")
        if controller.own_processes:
            # What its own processes ran on its CPU cannot be told from the host's: no evidence.
            steps = np.array(steps)
            steps["runq_s"] = np.nan
            return cls(misses, steps, Spans())
        return cls(misses, steps, sentinel_spans(run_dir, sentinels, controller.cpu))


def sentinel_spans(run_dir: Path, sentinels: list[SentinelReport], cpu: int | None) -> Spans:
    """The host's evidence beside a loop pinned to *cpu*: its FIFO sentinel's stalls (none where it is not pinned)."""
    return Spans() if cpu is None else Spans.union(*_sentinel_stalls(run_dir, sentinels, cpu))


def platform_spans(run_dir: Path, sentinels: list[SentinelReport]) -> Spans:
    """The host's stalls that may explain a silence of the platform's frames: FIFO sentinels', its own late wakes."""
    parts = _sentinel_stalls(run_dir, sentinels, None)
    wakes = read_events(LATE_WAKES.path(run_dir, "plant"), LATE_WAKES)
    if wakes is not None:
        parts.append((np.asarray(wakes["t"]), np.asarray(wakes["late_s"])))
    return Spans.union(*parts)


def _stalls_explain(t: float, silence_s: float, hold_s: float, stalls: Spans) -> bool:
    """Whether, less the time the host stalled within it, a silence ending at *t* would have been held."""
    stalled = float(stalls.covered(t - silence_s, t))
    return stalled > 0.0 and silence_s - stalled <= hold_s


def _rig_made(step: int, silence_s: float, hold_s: float, rig_broke: Callable[[int], bool], dt: float) -> bool:
    """Whether the run steps in a silence ending at run step *step* that the rig broke pass the hold by themselves.

    With the one period a sample (or a command) is waited for; a fault that merely touches
    a silence does not make it.
    """
    silent_steps = max(1, round(silence_s / dt))
    broken = sum(rig_broke(j) for j in range(step - silent_steps + 1, step + 1))
    return (broken + 1) * dt > hold_s + 1e-9


def host_latch(
    guard: list[GuardChange], stalls: Spans, hold_s: float, rig_broke: Callable[[int], bool], dt: float
) -> GuardChange | None:
    """The first latch of the controller's failsafe on a sensor silence that the host's stalls explain, if any.

    *stalls*: platform_spans. Less the time the host stalled within it, the silence would
    have been held; one that the rig's own fault made (*rig_broke*) is the fault's.
    """
    for g in guard:
        if g.state != "latched" or g.cause != "missing" or g.t is None:
            continue
        silence = g.silence_ms / 1000
        if not _rig_made(g.step, silence, hold_s, rig_broke, dt) and _stalls_explain(g.t, silence, hold_s, stalls):
            return g
    return None


def host_watchdog_latch(
    latch: WatchdogLatch | None, stalls: Spans, timeout_s: float, rig_broke: Callable[[int], bool], dt: float
) -> WatchdogLatch | None:
    """The platform's first latch on a command silence, when the host's stalls explain it (host_latch's rule).

    *stalls*: the controller's side only (RunEvidence.host): its commands are what fell silent.
    """
    if latch is None or _rig_made(latch.step, latch.silence_s, timeout_s, rig_broke, dt):
        return None
    return latch if _stalls_explain(latch.t, latch.silence_s, timeout_s, stalls) else None
