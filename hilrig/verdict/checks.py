"""Pass/fail checks of a rig run, from its metrics and the scenario's thresholds.

Two hands judge a run. The conductor, the test sequencer, judges what it saw on the bus
(`conductor_checks`): whether the run ran to its end, the deadline as the bus showed it
(real time), and tracking on the platform's own angle sensor. That is all a sequencer on
the real rig can know, and `hilrig conductor` on its own gives that verdict. `hilrig run`
keeps the conductor's checks and adds what only the host knows once every node has
exited (`run_checks`): the nodes' own ends and frame counts, the frame log's audit, the
host's stalls (which turn a deadline miss the host caused into an inconclusive verdict),
and, where an emulator played the platform, tracking on the true angle.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

from hilrig.faults.spec import FRAME_EVIDENCE_KINDS, Reaction
from hilrig.safety import WatchdogLatch
from hilrig.scenario import Scenario
from hilrig.verdict.attribution import Attribution, Cause
from hilrig.verdict.reports import CheckResult, ConductorReport, ControllerReport, GuardChange, Outcome, PlantReport
from hilrig.verdict.results import FrameTotals, TimingSummary


class Verdict(enum.StrEnum):
    PASS = "pass"
    FAIL = "fail"
    NOT_APPLICABLE = "not_applicable"  # the figure does not exist for this run (a 5 s run has no "after 10 s")
    INCONCLUSIVE = "inconclusive"  # within its limit, but the host stalled where it was to be judged


@dataclass(frozen=True)
class Check:
    name: str
    verdict: Verdict
    detail: str

    @classmethod
    def of(cls, name: str, ok: bool, detail: str) -> Check:
        return cls(name, Verdict.PASS if ok else Verdict.FAIL, detail)

    @property
    def passed(self) -> bool:
        """Whether the check stands in the way of the run passing: a check that does not apply does not."""
        return self.verdict is not Verdict.FAIL

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "verdict": self.verdict.value, "passed": self.passed, "detail": self.detail}

    def result(self) -> CheckResult:
        return CheckResult(**self.as_dict())

    @classmethod
    def of_result(cls, r: CheckResult) -> Check:
        return cls(r.name, Verdict(r.verdict), r.detail)


@dataclass(frozen=True)
class LatchWindow:
    """The tracking figure of the run before a latch the host's stalls explain (what follows is the failsafe's)."""

    at_s: float  # run time of the latch
    rmse_deg: float  # RMS error after 10 s and before the latch (NaN: no sample there)
    seconds: float  # how long that window is
    reason: str  # host_latch_reason or platform_latch_reason


@dataclass(frozen=True)
class RunFacts:
    """What the checks judge: the nodes' typed reports, the frame totals and the tracking figures."""

    conductor: ConductorReport
    plant: PlantReport
    controller: ControllerReport
    frames: FrameTotals
    timing: TimingSummary
    tracking: dict[str, Any]
    attribution: Attribution | None = None  # real time only
    dry_run: bool = False  # no command reached the platform
    #: Real time: the controller's failsafe latched on a sensor silence the host's stalls explain.
    host_latch: GuardChange | None = None
    #: Real time: the platform's failsafe latched on a command silence the host's stalls explain.
    platform_latch: WatchdogLatch | None = None
    #: Real time: why the run's evidence could not be read (hilrig.verdict.attribution.RunEvidence): no miss is excused.
    evidence_error: str | None = None
    #: Real time: tracking on the window before the first of those latches, where one came.
    before_latch: LatchWindow | None = None


#: A window before a latch shorter than this is too short to judge tracking on.
MIN_WINDOW_S = 1.0


def platform_latch_reason(w: WatchdogLatch, dt: float) -> str:
    """Why what a run shows after the platform's latch *w* is not judged (attribution.host_watchdog_latch)."""
    return (
        f"the platform's failsafe latched at {w.step * dt:.2f} s on a command silence of {w.silence_s * 1000:.0f} ms"
        " that the host's stalls explain: from there on the run shows the failsafe, not the controller"
    )


def host_latch_reason(g: GuardChange, dt: float) -> str:
    """Why what a run shows after *g* is not judged (hilrig.verdict.attribution.host_latch)."""
    return (
        f"the controller's failsafe latched at {g.step * dt:.2f} s on a sensor silence of {g.silence_ms:.0f} ms"
        " that the host's stalls explain: from there on the run shows the failsafe, not the controller"
    )


#: The machine's CPUs this busy in a run with misses: the rig itself leaves its loops no CPU
#: to spare, and the check says what lightens it. 10 s runs on this 2-vCPU VM, on a slow
#: day: 100 Hz 38% busy (17 misses); 500 Hz 99% (1469 misses); 500 Hz with no monitor and
#: the telemetry every 5th step 83% (487 misses).
SATURATED = 0.9
SATURATION_FIX = (
    "a rig this heavy stalls its own loops: --no-monitor, timing.telemetry_every or a lower rate lighten it"
)


def deadline_check(
    att: Attribution | None,
    misses: int,
    limit: int,
    cpu_busy: float | None = None,
    evidence_error: str | None = None,
) -> Check:
    """Only the controller's and the transport's misses count against the limit (docs/verdict.md).

    When they are within it but all the misses are not, the host's stalls decided the
    outcome: the check is inconclusive. Evidence that could not be read excuses nothing:
    every miss then counts. *cpu_busy*: how busy the machine's CPUs were (0 to 1).
    """
    busy = "" if cpu_busy is None else f"; the CPUs were {cpu_busy:.0%} busy in the run"
    if cpu_busy is not None and cpu_busy >= SATURATED and misses > limit:
        busy += f" ({SATURATION_FIX})"
    if evidence_error is not None:
        detail = f"{misses} misses (limit {limit}), none excused: {evidence_error}"
        return Check.of("deadline_misses", misses <= limit, detail + busy)
    if att is None or not att.causes:
        return Check.of("deadline_misses", misses <= limit, f"{misses} misses (limit {limit}){busy}")
    counts = ", ".join(f"{att.count(c)} {c.value.replace('_', ' ')}" for c in Cause)
    detail = f"{att.judged} misses of the controller or the transport (limit {limit}); all {misses}: {counts}"
    if att.judged > limit:
        return Check("deadline_misses", Verdict.FAIL, detail + busy)
    if misses <= limit:
        return Check("deadline_misses", Verdict.PASS, detail + busy)  # within the limit even with the host's
    evidence = ", ".join(f"{n} by {k.replace('_', ' ')}" for k, n in att.excused_by.items() if n)
    detail += f": the host stalled ({evidence}), so those cycles were not judged"
    return Check("deadline_misses", Verdict.INCONCLUSIVE, detail + busy)


def run_verdict(checks: list[Check]) -> Verdict:
    """The run's verdict, as CANoe and TestStand give it: pass, fail, or inconclusive."""
    if any(c.verdict is Verdict.FAIL for c in checks):
        return Verdict.FAIL
    if any(c.verdict is Verdict.INCONCLUSIVE for c in checks):
        return Verdict.INCONCLUSIVE
    return Verdict.PASS


def _finished(rep: PlantReport | ControllerReport) -> bool:
    return rep.outcome in (Outcome.COMPLETED, Outcome.EXTERNAL)


def completion_check(cond: ConductorReport) -> Check:
    return Check.of(
        "run_completed",
        cond.outcome is Outcome.COMPLETED and cond.steps == cond.steps_planned,
        f"conductor {cond.outcome.value} after {cond.steps} of {cond.steps_planned} steps"
        + "".join(f"; {e}" for e in cond.events if "lost" in e),
    )


def tracking_check(limit: float | None, rmse_after_10s: float | None, of: str, dry_run: bool = False) -> Check | None:
    """The scenario's acceptance bound on the RMS error after 10 s, *of* the angle named (None: no bound)."""
    if limit is None:
        return None
    if dry_run:
        # The platform's servo stayed in failsafe: its error says nothing of the controller.
        return Check("tracking", Verdict.NOT_APPLICABLE, "not applicable: a dry run commands nothing")
    if rmse_after_10s is None or not math.isfinite(rmse_after_10s):
        # No samples after 10 s: the figure does not exist, so it neither passes nor fails.
        return Check("tracking", Verdict.NOT_APPLICABLE, f"not applicable: the run ends before 10 s (limit {limit:g})")
    return Check.of(
        "tracking", rmse_after_10s <= limit, f"RMS after 10 s {rmse_after_10s:.4f} deg, {of} (limit {limit:g})"
    )


def _asked(sc: Scenario, end: float) -> list[tuple[float, float]]:
    """When a failsafe may begin because a fault asked for it: from the start of each fault that
    expects the platform's failsafe to its end and the watchdog's time and two periods more."""
    margin = sc.timing.watchdog_s + 2 * sc.sample_time
    return [
        (f.start, (end if f.duration is None else f.start + f.duration) + margin)
        for f in sc.faults
        if f.expect.reaction is Reaction.PLATFORM_FAILSAFE
    ]


def unasked_failsafe(sc: Scenario, cond: ConductorReport) -> list[tuple[float, float]]:
    """The spans, in run seconds, the platform said failsafe and nothing asked it to.

    Asked: before its first command can have reached it (the run's first `timing.watchdog_s`),
    and a span that begins while a fault expects the platform's failsafe (the whole of it:
    a latch lasts). Spans still open at the end are taken to the run's last step. (An E-stop
    ends the run: nothing after it is heard.)
    """
    end = cond.steps * sc.sample_time
    asked = _asked(sc, end)
    grace = max(sc.timing.watchdog_s, 3 * sc.sample_time)
    out = []
    for a, b in cond.platform_status.failsafe_spans:
        if any(lo <= a <= hi for lo, hi in asked):
            continue
        a, b = max(a, grace), min(end if b is None else b, end)
        if b > a:
            out.append((a, b))
    return out


def platform_failsafe_check(
    sc: Scenario, cond: ConductorReport, dry_run: bool = False, excused_from_s: float | None = None
) -> Check:
    """A platform that went to failsafe unasked is no pass (*excused_from_s*: a latch the host's stalls explain).

    A status bound but never heard, or silent past the platform's silence bound, cannot tell:
    inconclusive, never a pass.
    """
    st = cond.platform_status
    name = "platform_failsafe"
    if not st.message:
        return Check(name, Verdict.NOT_APPLICABLE, "not judged: the binding names no servo_status")
    if dry_run:
        return Check(name, Verdict.NOT_APPLICABLE, "not applicable: a dry run commands nothing")
    if st.frames == 0:
        return Check(name, Verdict.INCONCLUSIVE, f"no {st.message} frame was heard: its failsafe cannot be told")
    spans = unasked_failsafe(sc, cond)
    if spans:
        total = sum(b - a for a, b in spans)
        detail = (
            f"the platform went to failsafe unasked at {spans[0][0]:.2f} s ({len(spans)} spans, {total:.2f} s in all):"
            " no fault expects it and no E-stop came"
        )
        if excused_from_s is not None and spans[0][0] >= excused_from_s:
            return Check(name, Verdict.INCONCLUSIVE, detail + "; from a latch the host's stalls explain")
        return Check(name, Verdict.FAIL, detail)
    if st.silent_spans:
        a, b = st.silent_spans[0]
        return Check(
            name,
            Verdict.INCONCLUSIVE,
            f"{st.message} went silent at {a:.2f} s for {b - a:.2f} s ({len(st.silent_spans)} silences):"
            " its failsafe there cannot be told",
        )
    return Check(name, Verdict.PASS, f"no failsafe unasked in {st.frames} {st.message} frames")


#: What the conductor's tracking check judges.
BUS_SENSOR = "the platform's angle sensor on the bus"


def conductor_checks(sc: Scenario, cond: ConductorReport, dry_run: bool = False) -> list[Check]:
    """The conductor's verdict, from the bus alone (the module's doc)."""
    checks = [completion_check(cond)]
    if cond.mode == "realtime" and cond.controller_timer:
        checks.append(
            Check(
                "deadline_misses",
                Verdict.NOT_APPLICABLE,
                "not applicable on the bus: the controller runs on its own timer, and its ticks judge the deadline",
            )
        )
    elif cond.mode == "realtime":
        checks.append(deadline_check(None, cond.responses.deadline_misses, sc.timing.max_deadline_misses))
    limit = sc.acceptance.max_rmse_after_10s_deg
    if cond.tracking.samples == 0 and limit is not None and not dry_run:
        checks.append(Check.of("tracking", False, "no tracking figure: no sensor frame of the run was heard"))
    elif (c := tracking_check(limit, cond.tracking.rmse_after_10s_deg, BUS_SENSOR, dry_run)) is not None:
        checks.append(c)
    checks.append(platform_failsafe_check(sc, cond, dry_run))
    return checks


def tracking_before_latch(whole: Check, w: LatchWindow, limit: float | None) -> Check:
    """Tracking that failed over a run whose failsafe the host latched, judged on the window before the latch.

    That window failing is a failure; passing, or too short to judge, the run is inconclusive.
    """
    if w.seconds < MIN_WINDOW_S or not math.isfinite(w.rmse_deg) or limit is None:
        detail = f"{whole.detail}; {w.reason}, and the {w.seconds:.1f} s after 10 s before it are too short to judge"
        return Check("tracking", Verdict.INCONCLUSIVE, detail)
    before = f"RMS {w.rmse_deg:.4f} deg from 10 s to the latch at {w.at_s:.2f} s"
    if w.rmse_deg > limit:
        return Check("tracking", Verdict.FAIL, f"{whole.detail}; {before} (limit {limit:g}): failed before it")
    return Check("tracking", Verdict.INCONCLUSIVE, f"{whole.detail}; {before} passes, and {w.reason}")


def run_checks(sc: Scenario, facts: RunFacts) -> list[Check]:
    tm = sc.timing
    cond, plant, ctl, frames = facts.conductor, facts.plant, facts.controller, facts.frames
    # The conductor's own checks, as it wrote them; made here only if it left none (it died).
    own = {r.name: Check.of_result(r) for r in cond.checks}
    checks = [
        own.get("run_completed") or completion_check(cond),
        Check.of("plant_completed", _finished(plant), f"plant {plant.outcome.value}"),
        Check.of("controller_completed", _finished(ctl), f"controller {ctl.outcome.value}"),
        # Real time: the conductor's own figure, now put to its causes (docs/verdict.md).
        Check(
            "deadline_misses",
            Verdict.NOT_APPLICABLE,
            "not judged: an outside controller on its own timer answers no frame, and its ticks are not on the bus",
        )
        if cond.mode == "realtime" and cond.controller_timer and ctl.outcome is Outcome.EXTERNAL
        else deadline_check(
            facts.attribution,
            facts.timing.deadline_misses,
            tm.max_deadline_misses,
            facts.timing.cpu_busy,
            facts.evidence_error,
        ),
        Check.of("frames_lost", frames.lost <= tm.max_lost_frames, f"{frames.lost} lost (limit {tm.max_lost_frames})"),
        Check.of(
            "crc_errors",
            frames.crc_errors <= tm.max_crc_errors,
            f"{frames.crc_errors} CRC errors (limit {tm.max_crc_errors})",
        ),
        Check.of(
            "sequence",
            frames.repeated == 0 and frames.wrong_sequence == 0,
            f"{frames.repeated} repeated, {frames.wrong_sequence} out of sequence"
            + "".join(f"; {k} x{v}" for k, v in frames.anomalies.items()),
        ),
        Check.of(
            "frame_log",
            frames.logged > 0 and frames.log_gaps == 0 and frames.log_errors == 0,
            f"{frames.logged} frames logged, {frames.log_gaps} counter gaps, {frames.log_errors} undecodable"
            + "".join(f"; {k} x{v}" for k, v in frames.anomalies.items() if k.startswith("the frame log has")),
        ),
    ]
    if any(f.kind in FRAME_EVIDENCE_KINDS for f in sc.faults):
        # The frames a fault broke on purpose are the fault's evidence, judged by its own check.
        checks[4:8] = [
            c
            if c.passed
            else Check(c.name, Verdict.NOT_APPLICABLE, c.detail + "; frames broken on purpose: see the fault checks")
            for c in checks[4:8]
        ]
    if tm.max_latency_p99_us is not None and cond.mode == "realtime" and cond.controller_timer:
        checks.append(
            Check(
                "latency_p99",
                Verdict.NOT_APPLICABLE,
                "not applicable: a controller on its own timer answers no frame; its ticks judge the deadline",
            )
        )
    elif tm.max_latency_p99_us is not None:
        # Real time: the response on the bus, which an outside platform has too.
        p99 = (facts.timing.response_us if cond.mode == "realtime" else plant.latency_us).p99
        checks.append(
            Check.of(
                "latency_p99",
                p99 is not None and p99 <= tm.max_latency_p99_us,
                f"p99 {p99 if p99 is None else round(p99)} us (limit {tm.max_latency_p99_us:g} us)",
            )
        )
    limit, tr = sc.acceptance.max_rmse_after_10s_deg, facts.tracking
    if tr.get("error_source") == "truth":
        # The emulator knows the true angle: the paper's figure, finer than any sensor.
        tracking = tracking_check(limit, tr.get("rmse_after_10s_deg"), "the true angle", facts.dry_run)
    elif "tracking" in own:
        tracking = own["tracking"]  # an outside platform: the conductor's figure, from its sensor on the bus
    elif limit is not None and not tr:
        tracking = Check.of("tracking", False, "no tracking figure: the run produced no trace")
    else:
        tracking = tracking_check(limit, tr.get("rmse_after_10s_deg"), "the angle sensor, from the log", facts.dry_run)
    if tracking is not None and tracking.verdict is Verdict.FAIL and facts.before_latch is not None:
        tracking = tracking_before_latch(tracking, facts.before_latch, limit)
    if tracking is not None:
        checks.append(tracking)
    latch = facts.platform_latch
    checks.append(
        platform_failsafe_check(sc, cond, facts.dry_run, None if latch is None else (latch.step - 1) * sc.sample_time)
    )
    return checks
