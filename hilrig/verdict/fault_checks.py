"""The faults section of metrics.json, and the checks of each fault's expectation.

For every fault the scenario injected: its kind and target, when it started, whether and
when it was detected and by whom (the controller's input guard, or the platform's servo
watchdog), the reaction, the recovery, and the worst tracking error during the fault
and after it. Read from the owning node's injection log, the controller's guard changes,
the platform's failsafe rows and the truth in the trace: what the nodes saw, not what
the scenario asked for.
"""

from __future__ import annotations

import numpy as np

from hilrig.faults.inject import Injected, span_of
from hilrig.faults.spec import ErrorFrames, FaultSpec, Owner, Reaction
from hilrig.observe.trace import Trace
from hilrig.scenario import Scenario
from hilrig.verdict.checks import Check, Verdict, host_latch_reason
from hilrig.verdict.reports import ConductorReport, ControllerReport, GuardChange, PlantReport
from hilrig.verdict.results import FaultRecord

#: After the fault ends, the tracking error is judged from this long on: the loop needs time to settle.
SETTLE_S = 1.0


def _injection(
    spec: FaultSpec, index: int, plant: PlantReport, ctl: ControllerReport, cond: ConductorReport
) -> Injected | None:
    logs = {Owner.PLANT: plant.faults, Owner.CONTROLLER: ctl.faults, Owner.CONDUCTOR: cond.faults}
    # The owner's log first; in lockstep a late command is the emulator's clock's to apply.
    for log in (logs[spec.owner], plant.faults):
        found = next((i for i in log if i.index == index and i.count), None)
        if found is not None:
            return found
    return None


def _worst(err: np.ndarray, t: np.ndarray, lo: float, hi: float) -> float | None:
    sel = (t >= lo) & (t < hi) & np.isfinite(err)
    return float(np.max(np.abs(err[sel]))) if sel.any() else None


#: The guard's causes of a detection (firmware_model.failsafe.Cause), whose latch comes past detection_hold_s.
DETECTIONS = frozenset({"frozen", "servo"})


def _horizon(sc: Scenario, last: int | None, spec: FaultSpec) -> int | None:
    """The last run step of a fault's window: from its start until it has had time to show its end (None: the run's).

    A loss latches past hold_s; a fault a detector sees (frozen, servo), past detection_hold_s, a window in.
    """
    g = sc.guard
    reach = g.hold_s
    if spec.guard_causes & DETECTIONS:
        reach = max(reach, g.detection_hold_s + g.frozen.window_periods * sc.sample_time)
    return None if last is None else last + round(reach / sc.sample_time) + 2


def _platform_failsafe_s(sc: Scenario, trace: Trace | None, first: int, last: int | None) -> float | None:
    """When, after the fault's start, the platform's servo went to failsafe in its window (None: it did not)."""
    if trace is None or not len(trace["t"]):
        return None
    t, dt = trace["t"], sc.sample_time
    end = np.inf if last is None else last * dt
    failsafe = (trace["failsafe"] > 0) & (t >= first * dt) & (t < end + sc.timing.watchdog_s + 2 * dt)
    return float(t[failsafe][0]) - first * dt if failsafe.any() else None


def fault_records(
    sc: Scenario, cond: ConductorReport, plant: PlantReport, ctl: ControllerReport, trace: Trace | None
) -> list[FaultRecord]:
    dt = sc.sample_time
    records = []
    for i, spec in enumerate(sc.faults):
        first, steps = span_of(spec, dt)
        last = None if steps is None else first + steps  # the first step after the fault
        inj = _injection(spec, i, plant, ctl, cond)
        rec = FaultRecord(
            index=i,
            kind=spec.kind,
            target=spec.target,
            owner=spec.owner.value,
            start_s=first * dt,
            end_s=None if last is None else last * dt,
            injected=0 if inj is None else inj.count,
            detected=False,
        )
        horizon = _horizon(sc, last, spec)
        window = [g for g in ctl.guard if g.step >= first and (horizon is None or g.step <= horizon)]
        # Only the changes this kind of fault can cause are its doing; the others are counted apart.
        changes = [g for g in window if g.cause is None or g.cause in spec.guard_causes]
        rec.coincident_guard_changes = sum(g.state != "ok" and g.cause not in spec.guard_causes for g in window)
        before = [g for g in ctl.guard if g.step < first]
        if before and before[-1].state != "ok":
            b = before[-1]
            rec.guard_at_start = f"{b.state} ({b.cause}) since run step {b.step}"
        bad = next((g for g in changes if g.state != "ok"), None)
        platform_s = _platform_failsafe_s(sc, trace, first, last)
        if bad is not None and platform_s is not None and platform_s <= (bad.step - first) * dt:
            bad = None  # the platform's watchdog saw it first: the controller's detection followed from it
        if bad is not None:
            # In steps, plus, in real time, how long after it was due its step ran: a missing
            # sample is given up on half a period late, a tick may fire late; 0 in lockstep.
            # (Not the silence: a gyro 30 ms old in a step that ran on time was seen on time.)
            late = bad.late_ms / 1000
            rec.detected, rec.detected_by, rec.detection_s = True, "controller", (bad.step - first) * dt + late
            rec.detection_late_s = late
            rec.reaction = Reaction.FAILSAFE if any(g.state == "latched" for g in changes) else Reaction.HOLD
            back: GuardChange | None = next((g for g in changes if g.state == "ok" and g.step > bad.step), None)
            if back is not None and last is not None:
                rec.recovery_s = max(0.0, (back.step - last) * dt)
                rec.release_step_deg = abs(back.command - back.held)
        if isinstance(spec, ErrorFrames) and ctl.frames.error_frames > 0:
            # Counted, not acted on: an error frame carries no data to hold or to distrust.
            rec.detected, rec.detected_by = True, "controller"
        if trace is not None and len(trace["t"]):
            t = trace["t"]
            err = trace["true_angle"] - trace["ref_angle"]
            end = np.inf if last is None else last * dt
            rec.worst_error_during_deg = _worst(err, t, first * dt, end)
            if last is not None:
                rec.worst_error_after_deg = _worst(err, t, end + SETTLE_S, np.inf)
            if platform_s is not None and not rec.detected:
                rec.detected, rec.detected_by = True, "platform"
                rec.detection_s = platform_s
                rec.reaction = Reaction.PLATFORM_FAILSAFE
        records.append(rec)
    return records


def fault_checks(sc: Scenario, records: list[FaultRecord], host_latch: GuardChange | None = None) -> list[Check]:
    """One check per fault: injected, detected (or not) within its bound, the reaction and recovery it expects.

    A fault whose window the host's stalls latched the controller's failsafe in, or before
    it (*host_latch*), and that did not show what it expects is not judged: the failsafe
    was answering it. (In the VM's guest a drop of two frames was judged "reaction failsafe"
    when a stall of 1.5 s latched the failsafe 23 steps after it, inside its window.)
    """
    checks = []
    dt = sc.sample_time
    for rec, spec in zip(records, sc.faults, strict=True):
        ex = spec.expect
        name = f"fault_{rec.index}_{rec.kind}_{rec.target}"
        problems = []
        if rec.injected == 0:
            problems.append(f"never injected by the {rec.owner}")
        if rec.detected != ex.detected:
            problems.append("detected, though it should not be" if rec.detected else "not detected")
        bound = ex.within_periods * dt
        late_only = False  # over the bound only because the step that saw it ran late
        # A missing sample is given up on half a period after it was due, by design; later
        # than that, the host was not running the controller (the VM's guest: a drop seen
        # at its first step, which ran 0.6 s late, read "detected after 680 ms").
        ran_late = max(rec.detection_late_s - 0.5 * dt, 0.0)
        if rec.detected and ex.detected and rec.detection_s is not None and rec.detection_s > bound + 1e-9:
            problems.append(f"detected after {rec.detection_s * 1000:.0f} ms (bound {bound * 1000:.0f} ms)")
            late_only = rec.detection_s - ran_late <= bound + 1e-9
        if rec.reaction is not ex.reaction:
            problems.append(f"reaction {rec.reaction.value} (expected {ex.reaction.value})")
        if ex.max_release_step_deg is not None:
            if rec.release_step_deg is None:
                problems.append("no release seen")
            elif rec.release_step_deg > ex.max_release_step_deg:
                problems.append(f"release step {rec.release_step_deg:.4f} deg (bound {ex.max_release_step_deg:g})")
        if ex.max_error_after_deg is not None:
            w = rec.worst_error_after_deg
            if w is None or w > ex.max_error_after_deg:
                problems.append(f"worst error after {w} deg (bound {ex.max_error_after_deg:g})")
        detail = (
            f"{rec.kind} on {rec.target} at {rec.start_s:g} s: injected {rec.injected}x,"
            f" {'detected by the ' + str(rec.detected_by) if rec.detected else 'not detected'}"
            + (f" after {rec.detection_s * 1000:.0f} ms" if rec.detection_s is not None else "")
            + f", reaction {rec.reaction.value}"
            + (f", release step {rec.release_step_deg:.4f} deg" if rec.release_step_deg is not None else "")
            + (
                f"; {rec.coincident_guard_changes} guard change(s) in its window not of its making, not credited"
                if rec.coincident_guard_changes
                else ""
            )
        )
        detail += "".join(f"; {p}" for p in problems)
        until = _horizon(sc, None if rec.end_s is None else round(rec.end_s / dt), spec)
        if problems and host_latch is not None and (until is None or host_latch.step <= until):
            checks.append(Check(name, Verdict.INCONCLUSIVE, f"{detail}; {host_latch_reason(host_latch, dt)}"))
            continue
        if problems and rec.guard_at_start is not None:
            # A guard already holding or latched shows no change of its own for this fault's
            # samples (a CI run: a host stall's missing sample put it in hold the step before
            # an out-of-range gyro, and the fault read "not detected"): not judged.
            reason = f"the controller's guard was already in {rec.guard_at_start} when it came"
            checks.append(Check(name, Verdict.INCONCLUSIVE, f"{detail}; {reason}: it could not be told apart"))
            continue
        if late_only and len(problems) == 1:
            reason = f"seen at the right step, which ran {ran_late * 1000:.0f} ms late"
            reason += ": the host did not run the controller"
            checks.append(Check(name, Verdict.INCONCLUSIVE, f"{detail}; {reason}"))
            continue
        checks.append(Check.of(name, not problems, detail))
    return checks
