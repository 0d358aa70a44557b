"""Each deadline miss is put to its cause by the one rule of docs/verdict.md."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hilrig.errors import ConfigError, EvidenceError
from hilrig.nodes.runqueue import Mark, RunQueue
from hilrig.nodes.sentinel import MAX_FIFO_DUTY, DutyWatch, cpu_ticks
from hilrig.observe.trace import COLUMNS, Trace
from hilrig.run.attempts import run_attempts
from hilrig.run.supervisor import _before_latch
from hilrig.safety import WatchdogLatch
from hilrig.scenario import load_scenario
from hilrig.verdict.attribution import (
    Cause,
    RunEvidence,
    Spans,
    attribute,
    cpu_busy,
    host_latch,
    host_watchdog_latch,
    read_sentinels,
    records,
)
from hilrig.verdict.checks import Check, LatchWindow, Verdict, deadline_check, tracking_before_latch
from hilrig.verdict.evidence import EventFile, event_file
from hilrig.verdict.fault_checks import fault_checks
from hilrig.verdict.reports import MISSES, STEPS, ControllerReport, DeadlineMiss, GuardChange, Outcome, StepTiming
from hilrig.verdict.results import FaultRecord
from hilrig.verdict.sentinel_report import STALLS, SentinelReport

DEADLINE = 0.002
PERIOD = 0.01


def spans(*pairs: tuple[float, float]) -> Spans:
    return Spans([t for t, _ in pairs], [n for _, n in pairs])


def miss(step: int, t: float, latency: float | None = None) -> DeadlineMiss:
    return DeadlineMiss(step=step, t_sent=t, latency_s=latency, wake_late_s=0.0)


def took(step: int, arrived: float, law_s: float, runq: float | None = 0.0, sent: bool = True) -> StepTiming:
    """A step the controller recorded: its law took *law_s* from its frame's arrival."""
    end = arrived + law_s
    sent_at = end if sent else None
    return StepTiming(step=step, arrived=arrived, law_begin=arrived, law_end=end, sent=sent_at, runq_s=runq)


def causes(misses: list[DeadlineMiss], steps: list[StepTiming], host: Spans | None = None, **kw) -> list[Cause]:
    return attribute(records(misses, MISSES), records(steps, STEPS), host or Spans(), DEADLINE, PERIOD, **kw).causes


def test_a_step_the_controller_took_long_over_is_its_own_however_it_spent_the_time():
    # Burned or blocked (a lock, a flush, a write), once or in a burst, fast when run again
    # or not: with no run-queue wait and no sentinel stall, the law's time is the law's.
    assert causes([miss(1, 10.0, 0.006)], [took(1, 10.0, 0.006)]) == [Cause.CONTROLLER]
    burst = [miss(k, 10.0 + k * PERIOD, 0.004) for k in range(5)]
    assert causes(burst, [took(k, 10.0 + k * PERIOD, 0.004) for k in range(5)]) == [Cause.CONTROLLER] * 5
    # The kernel could not say (no schedstat): no evidence, the controller's.
    assert causes([miss(1, 10.0, 0.006)], [took(1, 10.0, 0.006, runq=None)]) == [Cause.CONTROLLER]


def test_a_miss_whose_step_was_quick_is_the_transports():
    # Its step took under half the deadline (so it recorded none): the bus took the time.
    assert causes([miss(1, 10.0, 0.003)], []) == [Cause.TRANSPORT]
    assert causes([miss(1, 10.0)], []) == [Cause.TRANSPORT], "its command lost on the way"


def test_a_wait_for_its_cpu_that_explains_the_miss_is_the_hosts_and_one_that_does_not_is_the_controllers():
    assert causes([miss(1, 10.0, 0.006)], [took(1, 10.0, 0.006, runq=0.0045)]) == [Cause.HOST_STALL]
    # 6 ms less 3 ms of waiting is still past the 2 ms deadline: the rest was the controller's.
    assert causes([miss(1, 10.0, 0.006)], [took(1, 10.0, 0.006, runq=0.003)]) == [Cause.CONTROLLER]


def test_a_sentinel_stall_counts_only_where_it_overlaps_the_steps_own_window():
    step = [took(1, 10.0, 0.006)]
    assert causes([miss(1, 10.0, 0.006)], step, spans((10.001, 0.005))) == [Cause.HOST_STALL]
    # A long stall that ended just before the frame came excuses nothing of the step.
    assert causes([miss(1, 10.0, 0.006)], step, spans((9.95, 0.0499))) == [Cause.CONTROLLER]
    # One that reaches 1 ms into it: 6 ms less 1 ms is past the deadline.
    assert causes([miss(1, 10.0, 0.006)], step, spans((9.95, 0.051))) == [Cause.CONTROLLER]
    # Two sentinels seeing one stop of the host are counted once (the spans' union).
    both = spans((10.001, 0.003), (10.0012, 0.0028))  # 3 ms of host time, not 5.8
    assert causes([miss(1, 10.0, 0.006)], step, both) == [Cause.CONTROLLER]


def test_a_superseded_step_is_judged_on_the_answer_it_would_have_sent():
    # 1 kHz: no command went (the next sample was queued); its law ended 1.3 ms after its frame came.
    step = [took(1, 10.0, 0.0013, runq=0.0009, sent=False)]
    res = attribute(records([miss(1, 10.0)], MISSES), records(step, STEPS), Spans(), 0.0005, 0.001)
    assert res.causes == [Cause.HOST_STALL] and res.excused_by == {"run_queue": 1, "sentinel": 0}
    late = [took(1, 10.0, 0.0016, runq=0.0009, sent=False)]
    assert attribute(records([miss(1, 10.0)], MISSES), records(late, STEPS), Spans(), 0.0005, 0.001).causes == [
        Cause.CONTROLLER
    ]


def test_an_outside_controller_is_never_excused_by_this_host():
    host = spans((9.0, 2.0))
    assert causes([miss(1, 10.0, 0.006), miss(2, 10.01)], [], host, external=True) == [Cause.CONTROLLER] * 2


def test_a_miss_is_matched_to_the_record_of_its_own_step_nearest_in_time():
    # Step 1 comes again 256 periods later; the record of the other step 1 is not this miss's.
    other = took(1, 10.0 + 256 * PERIOD, 0.006, runq=0.006)
    assert causes([miss(1, 10.0, 0.006)], [other, took(2, 10.0, 0.006, runq=0.006)]) == [Cause.TRANSPORT]
    assert causes([miss(1, 10.0, 0.006)], [other, took(1, 10.0, 0.006)]) == [Cause.CONTROLLER]


_span = st.tuples(st.floats(0.0, 10.0), st.floats(0.0, 0.5))


@settings(max_examples=300)
@given(st.lists(_span, max_size=40), st.floats(0.0, 10.0), st.floats(0.0, 1.0))
def test_the_spans_cover_a_window_as_a_fine_grid_of_it_shows(pairs, start, width):
    grid = np.linspace(start, start + width, 2001)
    inside = np.zeros_like(grid, dtype=bool)
    for t, n in pairs:
        inside |= (grid >= t) & (grid <= t + n)
    expected = inside.mean() * width
    assert float(spans(*pairs).covered(start, start + width)) == pytest.approx(expected, abs=width / 500 + 1e-9)


def _run_dir(tmp_path, misses, steps, stalls: dict[int, list[tuple[float, float]]]):
    m, s = event_file(tmp_path, "conductor", MISSES), event_file(tmp_path, "controller", STEPS)
    assert m is not None and s is not None
    for e in misses:
        m.add(e)
    for e in steps:
        s.add(e)
    m.close()
    s.close()
    for cpu, pairs in stalls.items():
        f = EventFile(STALLS.path(tmp_path, f"sentinel-cpu{cpu}"), STALLS, tuple)
        for p in pairs:
            f.add(p)
        f.close()


def test_only_the_fifo_sentinel_on_the_controllers_cpu_up_to_its_drop_is_evidence(tmp_path):
    _run_dir(tmp_path, [miss(1, 10.0, 0.006), miss(2, 20.0, 0.006)], [took(1, 10.0, 0.006), took(2, 20.0, 0.006)],
             {0: [(10.001, 0.005), (20.001, 0.005)], 1: [(10.001, 0.005), (20.001, 0.005)]})  # fmt: skip
    ctl = ControllerReport(outcome=Outcome.COMPLETED, cpu=1, slow_steps=2)

    def judged(*sentinels: SentinelReport) -> list[Cause]:
        sentinels = tuple(dataclasses.replace(r, stall_count=2, seconds=60.0) for r in sentinels)
        ev = RunEvidence.read(tmp_path, "conductor", 2, ctl, list(sentinels))
        return attribute(ev.misses, ev.steps, ev.host, DEADLINE, PERIOD).causes

    assert judged(report(cpu=1, fifo=True)) == [Cause.HOST_STALL] * 2
    # Dropped to SCHED_OTHER at 15 s: what it saw after that is no evidence.
    assert judged(report(cpu=1, fifo=True, fifo_until=15.0)) == [Cause.HOST_STALL, Cause.CONTROLLER]
    assert judged(report(cpu=1, fifo=False)) == [Cause.CONTROLLER] * 2, "never at FIFO"
    assert judged(report(cpu=0, fifo=True)) == [Cause.CONTROLLER] * 2, "the platform's CPU, not the controller's"
    unpinned = ctl.model_copy(update={"cpu": None})
    ev = RunEvidence.read(tmp_path, "conductor", 2, unpinned, [report(cpu=1, fifo=True)])
    assert len(ev.host) == 0, "a controller not pinned has no sentinel beside it"


def test_evidence_that_is_missing_or_short_excuses_nothing(tmp_path):
    _run_dir(tmp_path, [miss(1, 10.0, 0.006)], [took(1, 10.0, 0.006, runq=0.006)], {})
    ctl = ControllerReport(outcome=Outcome.COMPLETED, cpu=1, slow_steps=1)
    with pytest.raises(EvidenceError, match=r"conductor\.misses\.bin: 1 misses records where the conductor counted 3"):
        RunEvidence.read(tmp_path, "conductor", 3, ctl, [])
    with pytest.raises(EvidenceError, match=r"controller\.steps\.bin: 1 steps records where the controller counted 2"):
        RunEvidence.read(tmp_path, "conductor", 1, ctl.model_copy(update={"slow_steps": 2}), [])
    with pytest.raises(EvidenceError, match="wrote no report"):
        RunEvidence.read(tmp_path, "conductor", 1, ControllerReport(), [])
    check = deadline_check(None, misses=3, limit=0, evidence_error="the files are short")
    assert check.verdict is Verdict.FAIL and "none excused: the files are short" in check.detail
    none = RunEvidence.read(tmp_path / "empty", "conductor", 0, ctl.model_copy(update={"slow_steps": 0}), [])
    assert none.misses.size == 0, "a run that wrote no misses file has no misses"


def _pinned(cpu: int) -> None:
    os.sched_setaffinity(0, {cpu})


@pytest.mark.serial  # it times the kernel's run queue on one CPU: another test beside it waits there too
@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 1, reason="Linux only")
def test_the_run_queue_probe_counts_a_wait_for_the_cpu_and_not_a_sleep_nor_its_own_threads():
    """Real kernels, real processes: a hog beside this thread on its CPU makes it wait; a sleep does not."""
    cpu = sorted(os.sched_getaffinity(0))[-1]
    before = os.sched_getaffinity(0)
    probe_out: dict[str, float | None] = {}

    def measure() -> None:
        _pinned(cpu)
        q = RunQueue()
        a = q.mark()
        time.sleep(0.2)
        probe_out["sleep"] = RunQueue.waited(a, q.mark())
        # Its own helper thread burning its CPU: the wait it causes is taken off.
        stop = threading.Event()

        def helper() -> None:
            _pinned(cpu)
            while not stop.is_set():
                pass

        h = threading.Thread(target=helper)
        a = q.mark()
        h.start()
        end = time.perf_counter() + 0.3
        while time.perf_counter() < end:
            pass
        stop.set()
        h.join()
        probe_out["own_thread"] = RunQueue.waited(a, q.mark())
        # Another process burning the same CPU: the host's.
        burn = f"import os; os.sched_setaffinity(0, {{{cpu}}}); print('on', flush=True)\nwhile True: pass"
        hog = subprocess.Popen([sys.executable, "-c", burn], stdout=subprocess.PIPE)
        try:
            assert hog.stdout is not None and hog.stdout.readline(), "the hog is on the CPU"
            a = q.mark()
            end = time.perf_counter() + 0.3
            while time.perf_counter() < end:
                pass
            probe_out["hog"] = RunQueue.waited(a, q.mark())
        finally:
            hog.kill()
            hog.wait()
        q.close()

    t = threading.Thread(target=measure)
    t.start()
    t.join()
    os.sched_setaffinity(0, before)
    assert probe_out["sleep"] is not None and probe_out["sleep"] < 0.01, probe_out
    assert probe_out["own_thread"] is not None and probe_out["own_thread"] < 0.05, probe_out
    assert probe_out["hog"] is not None and probe_out["hog"] > 0.05, probe_out


def _latch(silence_ms: float, t: float = 100.0, step: int = 12078) -> GuardChange:
    return GuardChange(step=step, state="latched", cause="missing", command=9.56, held=9.76, silence_ms=silence_ms, t=t)


def test_a_failsafe_latched_on_a_silence_the_hosts_stalls_explain_is_the_hosts():
    # A 10-minute soak here: two stalls of 23.5 and 27.2 ms back to back left the sensors
    # silent 52 ms at the controller, past its 30 ms hold, and latched its failsafe.
    latch = _latch(52.2)
    stalls = spans((100.0 - 0.050, 0.0235), (100.0 - 0.0265, 0.0272))
    never = lambda j: False  # noqa: E731 - no fault of the rig's own
    assert host_latch([latch], stalls, 0.03, never, 0.01) is latch
    # Without the stalls the platform really went silent: the latch stands, and is judged.
    assert host_latch([latch], Spans(), 0.03, never, 0.01) is None
    # Stalls that explain only part of it: less them, the silence is still past the hold.
    assert host_latch([_latch(90.0)], stalls, 0.03, never, 0.01) is None
    # A latch the rig's own injected loss caused is the fault's: three frames dropped up to
    # it, with the period a sample is waited for, pass the 30 ms hold by themselves.
    assert host_latch([latch], stalls, 0.03, lambda j: 12076 <= j <= 12078, 0.01) is None
    # Two dropped frames reach the hold and do not pass it: held by the rule, so a latch
    # with them is the stalls' doing.
    assert host_latch([latch], stalls, 0.03, lambda j: 12077 <= j <= 12078, 0.01) is latch
    # No stall overlaps it: nothing of the host's explains it, however short the silence
    # it names (a CI run's said 2 ms: the trigger's, while the gyro's message had stopped).
    assert host_latch([_latch(2.0)], Spans(), 0.03, never, 0.01) is None
    assert host_latch([_latch(2.0)], spans((100.5, 0.05)), 0.03, never, 0.01) is None


def test_a_fault_that_only_touches_a_silence_the_host_made_did_not_latch_it():
    # The VM's red CI run, at 20 Hz with a 1 s hold: two corrupt Sensor frames at run steps
    # 50-51, then no sample until the latch at step 70, 1.05 s after the last good one; a
    # counter skip began at step 70. The guest stalled 0.9 s in between.
    latch = _latch(1050.0, t=200.0, step=70)
    faults = lambda j: j in (50, 51, 70)  # noqa: E731
    stall = spans((199.05, 0.9))
    assert host_latch([latch], stall, 1.0, faults, 0.05) is latch
    # The run's long loss, 1.25 s of dropped frames up to the latch, is the fault's, stall or not.
    long_drop = lambda j: 50 <= j <= 75  # noqa: E731
    assert host_latch([latch], stall, 1.0, long_drop, 0.05) is None


def test_a_fault_after_a_host_latch_or_with_one_in_its_window_is_not_judged_and_one_before_it_is():
    # The latch at run step 2078. A fault's window runs from its start to its last step, the
    # hold (3 steps of the paper's 30 ms) and 2 more: 20.72 s + 20 ms reaches 2079, so the
    # latch is in its window; 20.60 s reaches 2067, before it.
    starts = (10.0, 20.6, 20.72, 30.0)
    sc = load_scenario(
        "paper_fig4",
        {"faults": [{"kind": "drop", "target": "Sensor", "start": s, "duration": 0.02} for s in starts]},
    )
    missed = {"detected": False, "detected_by": None, "detection_s": None, "reaction": "none"}
    recs = [
        FaultRecord(
            index=i, kind="drop", target="Sensor", owner="plant", start_s=s, end_s=s + 0.02, injected=2, **missed
        )
        for i, s in enumerate(starts)
    ]
    verdicts = [c.verdict for c in fault_checks(sc, recs, _latch(52.2, step=2078))]
    assert verdicts == [Verdict.FAIL, Verdict.FAIL, Verdict.INCONCLUSIVE, Verdict.INCONCLUSIVE], verdicts
    last = fault_checks(sc, recs, _latch(52.2, step=2078))[-1]
    assert "latched at 20.78 s" in last.detail, last.detail


def test_a_fault_seen_at_its_first_step_which_the_host_ran_late_is_not_judged_and_one_seen_steps_late_is():
    # The VM's guest, 20 Hz: a 2-frame drop seen at its first step, which ran 0.6 s late
    # (the guest had not run the controller), read "detected after 680 ms" (bound 150 ms).
    sc = load_scenario(
        "paper_fig4",
        {"sample_time": 0.05, "faults": [{"kind": "drop", "target": "Sensor", "start": 1.5, "duration": 0.1}]},
    )

    def seen(detection_s: float, late_s: float) -> FaultRecord:
        return FaultRecord(
            index=0, kind="drop", target="Sensor", owner="plant", start_s=1.5, end_s=1.6, injected=2,
            detected=True, detected_by="controller", detection_s=detection_s, detection_late_s=late_s,
            reaction="hold", release_step_deg=0.08,
        )  # fmt: skip

    (late,) = fault_checks(sc, [seen(0.68, 0.63)])
    assert late.verdict is Verdict.INCONCLUSIVE and "ran 605 ms late" in late.detail, late.detail
    # Seen 4 periods on (200 ms) by a step on time but for the timer's half period: the controller's.
    (slow,) = fault_checks(sc, [seen(0.225, 0.025)])
    assert slow.verdict is Verdict.FAIL, slow.detail
    # Seen 4 periods on and late as well: over the bound by its steps alone, judged.
    (both,) = fault_checks(sc, [seen(0.8, 0.6)])
    assert both.verdict is Verdict.FAIL, both.detail
    # On time: passed.
    assert fault_checks(sc, [seen(0.025, 0.025)])[0].verdict is Verdict.PASS


def test_a_sentinel_whose_own_cpu_share_passes_the_bound_is_told_so():
    # The clocks are given (a stand-in for the VM's emulation, which cannot be had here):
    # 1.3% of its CPU is what a 1 kHz sentinel takes on this host; 20% is over the bound.
    watch = DutyWatch(MAX_FIFO_DUTY, cpu=0.0, wall=0.0)
    assert not watch.over(cpu=0.0065, wall=0.5) and watch.duty == pytest.approx(0.013)
    assert watch.over(cpu=0.0065 + 0.1, wall=1.0) and watch.duty == pytest.approx(0.2)
    assert not watch.over(cpu=0.2, wall=1.0), "no time passed: nothing to judge"


def report(**fields) -> SentinelReport:
    return SentinelReport(period_s=0.001, stall_threshold_s=0.001, **fields)


def test_how_busy_the_cpus_were_is_taken_over_the_run_from_the_samples_that_bracket_it(tmp_path):
    # The machine's CPU time every half second: idle to 10.5 s, then both CPUs busy.
    ticks = [(10.0, 100, 1000), (10.5, 150, 1100), (11.0, 350, 1300), (11.5, 550, 1500), (12.0, 560, 1600)]
    (tmp_path / "sentinel-cpu0.json").write_text(report(cpu_ticks=ticks).to_json())
    sentinels = read_sentinels(tmp_path)
    assert cpu_busy(sentinels, 10.6, 11.4) == pytest.approx((550 - 150) / (1500 - 1100))
    assert cpu_busy(sentinels, 10.0, 12.0) == pytest.approx(460 / 600)
    assert cpu_busy(sentinels, 12.0, 12.0) is None, "one sample spans no time"
    assert cpu_busy([report()], 10.6, 11.4) is None, "a sentinel with no samples"
    assert cpu_busy([], 10.6, 11.4) is None, "no sentinel"


def test_a_sentinel_samples_the_cpus_at_its_start_so_a_run_shorter_than_its_check_period_has_a_figure(tmp_path):
    # A real sentinel process, stopped as the supervisor stops it, before its first half-second check.
    proc = subprocess.Popen(
        [sys.executable, "-m", "hilrig", "sentinel", "--out", str(tmp_path)], stdout=subprocess.PIPE
    )
    assert proc.stdout is not None and proc.stdout.readline(), "it says when it is ready"
    started = time.perf_counter()
    first = cpu_ticks()
    assert first is not None
    while (now := cpu_ticks()) is not None and now.total < first.total + 10:  # a run of 10 ticks (50 ms on 2 CPUs)
        pass
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 0
    sentinels = read_sentinels(tmp_path)
    assert len(sentinels) == 1 and len(sentinels[0].cpu_ticks) == 2, sentinels
    busy = cpu_busy(sentinels, started, started)
    assert busy is not None and 0.0 <= busy <= 1.0


def test_a_fault_that_came_while_the_guard_was_already_holding_for_another_cause_is_not_judged():
    # A CI run: a host stall's missing sample put the guard in hold at run step 549, the step
    # before an out-of-range gyro of two steps; the hold went on through it, and the fault
    # read "not detected, reaction none".
    sc = load_scenario(
        "paper_fig4",
        {"faults": [{"kind": "out_of_range", "target": "yaw_rate", "start": 5.5, "duration": 0.02}]},
    )

    def unseen(guard_at_start: str | None) -> FaultRecord:
        return FaultRecord(
            index=0, kind="out_of_range", target="yaw_rate", owner="plant", start_s=5.5, end_s=5.52,
            injected=2, detected=False, reaction="none", guard_at_start=guard_at_start,
        )  # fmt: skip

    (masked,) = fault_checks(sc, [unseen("hold (missing) since run step 549")])
    assert masked.verdict is Verdict.INCONCLUSIVE and "already in hold (missing) since run step 549" in masked.detail
    (missed,) = fault_checks(sc, [unseen(None)])
    assert missed.verdict is Verdict.FAIL, "a guard at ok that did not see it: the controller's"


def test_a_platform_failsafe_latched_on_a_command_silence_the_hosts_stalls_explain_is_the_hosts():
    # The CI run: both sentinels saw the host stop 23.5 and 29.3 ms at once; the emulator's
    # steps had no command for 41 ms, past its 30 ms watchdog.
    latch = WatchdogLatch(step=1169, t=3753.02, silence_s=0.041)
    stalls = spans((3752.9704, 0.0235), (3752.9681, 0.0293))
    never = lambda j: False  # noqa: E731 - no fault of the rig's own
    assert host_watchdog_latch(latch, stalls, 0.03, never, 0.01) is latch
    assert host_watchdog_latch(latch, Spans(), 0.03, never, 0.01) is None  # the controller really went quiet
    assert host_watchdog_latch(None, stalls, 0.03, never, 0.01) is None
    # The two sentinels saw one stop of the host: counted once. Of a 60 ms silence it took
    # 29.3 ms, not 52.8: the other 30.7 ms pass the hold, and the latch is judged.
    assert host_watchdog_latch(WatchdogLatch(1169, 3753.02, 0.060), stalls, 0.03, never, 0.01) is None
    # A silence the rig made, its commands dropped four steps up to the latch: the fault's.
    assert host_watchdog_latch(latch, stalls, 0.03, lambda j: 1166 <= j <= 1169, 0.01) is None


def test_the_sentinel_starts_without_the_rigs_heavy_imports():
    # It is started beside the real-time loops in every real-time run, and its start is
    # the run's: without numpy, pydantic, python-can or cantools, 0.1 s rather than 1.1 s
    # here (under the VM's emulation, seconds rather than about 30). What `hilrig sentinel`
    # imports, from its command line to its loop, in a fresh interpreter:
    probe = (
        "import sys; from hilrig.cli import build_parser; build_parser('sentinel');"
        " import hilrig.cli.sentinel, hilrig.nodes.sentinel;"
        " print(sorted(m for m in ('numpy', 'pydantic', 'can', 'cantools', 'yaml', 'scipy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_tracking_failed_over_a_run_the_host_latched_is_judged_on_the_window_before_the_latch():
    whole = Check("tracking", Verdict.FAIL, "RMS after 10 s 5.0000 deg, the true angle (limit 0.05)")
    reason = "the platform's failsafe latched at 59.90 s on a command silence of 40 ms that the host's stalls explain"
    # 5 deg, a hundred times the bound, before a latch at 59.9 s of a 60 s run: a failure, not an excuse.
    failed = tracking_before_latch(whole, LatchWindow(at_s=59.9, rmse_deg=5.0, seconds=49.9, reason=reason), 0.05)
    assert failed.verdict is Verdict.FAIL and "failed before it" in failed.detail, failed.detail
    # Within the bound until the latch: what followed was the failsafe's, not judged.
    held = tracking_before_latch(whole, LatchWindow(at_s=30.0, rmse_deg=0.02, seconds=20.0, reason=reason), 0.05)
    assert held.verdict is Verdict.INCONCLUSIVE and "passes" in held.detail
    # A latch before the window opens, or just after: nothing to judge.
    for w in (LatchWindow(8.0, float("nan"), 0.0, reason), LatchWindow(10.5, 0.01, 0.49, reason)):
        short = tracking_before_latch(whole, w, 0.05)
        assert short.verdict is Verdict.INCONCLUSIVE and "too short to judge" in short.detail


def test_a_wait_is_counted_only_from_the_step_windows_start_and_never_its_other_threads():
    def mark(t: float, wait: float, others: float = 0.5, **read: float) -> Mark:
        return Mark(t=t, wait_s=wait, others_cpu_s=others, **read)

    b = mark(10.010, 1.008)
    assert RunQueue.waited(mark(10.0, 1.0), b) == pytest.approx(0.008)
    # Blocked on its socket until the frame came at 10.003: nothing before it was a wait for a CPU.
    assert RunQueue.waited(mark(10.0, 1.0), b, start=10.003) == pytest.approx(0.008)
    # Its read's timeout ran out at 10.001: from there to the frame it may have waited, taken off.
    assert RunQueue.waited(mark(10.0, 1.0, until=10.001), b, start=10.003) == pytest.approx(0.006)
    # Its read returned at 10.0025, before the frame came: busy with another frame, it may have waited.
    assert RunQueue.waited(mark(10.0, 1.0, returned=10.0025), b, start=10.003) == pytest.approx(0.0075)
    assert RunQueue.waited(mark(10.0, 1.0, until=10.0), b, start=10.009) == 0.0
    # Its own threads ran 6 ms meanwhile: their share of the wait is the controller's, not the host's.
    assert RunQueue.waited(mark(10.0, 1.0), mark(10.010, 1.008, others=0.506)) == pytest.approx(0.002)
    assert RunQueue.waited(None, b) is None, "no schedstat: no evidence"


def test_a_controller_with_processes_of_its_own_or_above_the_sentinel_has_no_host_evidence(tmp_path):
    # What its own processes ran on its CPU, or what it ran above the sentinel's priority,
    # cannot be told from the host's: the same stall and run-queue wait excuse nothing then.
    above = took(2, 20.0, 0.006, runq=0.0).model_copy(update={"sched_other": False})
    _run_dir(tmp_path, [miss(1, 10.0, 0.006), miss(2, 20.0, 0.006)], [took(1, 10.0, 0.006, runq=0.005), above],
             {1: [(20.001, 0.005)]})  # fmt: skip
    sentinel = report(cpu=1, fifo=True, stall_count=1, seconds=60.0)
    ctl = ControllerReport(outcome=Outcome.COMPLETED, cpu=1, slow_steps=2)

    def judged(c: ControllerReport) -> list[Cause]:
        ev = RunEvidence.read(tmp_path, "conductor", 2, c, [sentinel])
        return attribute(ev.misses, ev.steps, ev.host, DEADLINE, PERIOD).causes

    assert judged(ctl) == [Cause.HOST_STALL, Cause.CONTROLLER], "step 2 ran above the sentinel"
    assert judged(ctl.model_copy(update={"own_processes": True})) == [Cause.CONTROLLER] * 2


def test_a_sentinel_file_that_is_not_the_one_its_report_counts_excuses_nothing(tmp_path):
    # A stall file left by an earlier run, or broken: its records are not the ones the report counts.
    _run_dir(tmp_path, [miss(1, 10.0, 0.006)], [took(1, 10.0, 0.006)], {1: [(10.001, 0.005)]})
    ctl = ControllerReport(outcome=Outcome.COMPLETED, cpu=1, slow_steps=1)

    def judged(sentinel: SentinelReport) -> list[Cause]:
        ev = RunEvidence.read(tmp_path, "conductor", 1, ctl, [sentinel])
        return attribute(ev.misses, ev.steps, ev.host, DEADLINE, PERIOD).causes

    assert judged(report(cpu=1, fifo=True, stall_count=1, seconds=60.0)) == [Cause.HOST_STALL]
    assert judged(report(cpu=1, fifo=True, stall_count=0, seconds=60.0)) == [Cause.CONTROLLER]
    assert judged(report(cpu=1, fifo=True, stall_count=1, seconds=0.001)) == [Cause.CONTROLLER], "longer than it ran"
    (tmp_path / "evidence" / "controller.steps.bin").unlink()
    (tmp_path / "evidence" / "controller.steps.bin").mkdir()
    with pytest.raises(EvidenceError, match="cannot be read"):
        RunEvidence.read(tmp_path, "conductor", 1, ctl, [])


def test_a_process_of_its_own_is_seen_while_it_runs_and_after_it_is_reaped():
    # Once reaped, a child is seen by the CPU it used (in clock ticks): one that used none did no harm.
    burn = "import time; end = time.process_time() + 0.1\nwhile time.process_time() < end: pass"
    probe = (
        "import subprocess, sys; from hilrig.nodes.runqueue import own_processes; print(own_processes());"
        f" p = subprocess.Popen([sys.executable, '-c', {burn!r}]); print(own_processes()); p.wait();"
        " print(own_processes())"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "True", "True"], out


def test_an_inconclusive_run_is_run_again_every_attempt_kept_and_none_overwritten(tmp_path):
    """The attempts' loop alone: each run is played by writing what `hilrig run` writes, its exit code given."""
    codes = iter([5, 5, 0])
    (tmp_path / "run.attempt-1").mkdir()
    (tmp_path / "run.attempt-1" / "precious").write_text("an earlier invocation's")

    def run_once(out):
        out.mkdir()
        (out / "metrics.json").write_text(json.dumps({"verdict_reasons": [], "attempts": []}))
        return next(codes)

    assert run_attempts(run_once, tmp_path / "run", 3) == 0
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["attempts"] == [str(tmp_path / f"run.attempt-{k}") for k in (2, 3)] + [str(tmp_path / "run")]
    assert (tmp_path / "run.attempt-1" / "precious").exists(), "an existing directory is never overwritten"
    codes = iter([5, 5])
    assert run_attempts(run_once, tmp_path / "again", 1) == 5
    m = json.loads((tmp_path / "again" / "metrics.json").read_text())
    assert "still inconclusive after 2 attempts: the host was too noisy to judge" in m["verdict_reasons"][-1]
    with pytest.raises(ConfigError, match="a run directory of its own"):
        run_attempts(run_once, Path.cwd(), 1)


def test_the_window_before_a_latch_is_the_runs_own_time_from_10_s_to_the_latch():
    t = np.arange(0.0, 30.0, 0.01)
    err = np.where(t < 20.0, 0.01, 3.0)  # tracking fine until the failsafe took over at 20 s
    cols = {c: np.zeros_like(t) for c in COLUMNS}
    cols.update(t=t, true_angle=err, ref_angle=np.zeros_like(t))
    trace = Trace(cols)
    latch = WatchdogLatch(step=2000, t=12345.0, silence_s=0.04)  # t: the host's clock, not the run's
    w = _before_latch(trace, None, latch, 0.01)
    assert w is not None and w.at_s == pytest.approx(20.0)
    assert w.rmse_deg == pytest.approx(0.01) and w.seconds == pytest.approx(10.0, abs=0.02)
    assert _before_latch(trace, None, None, 0.01) is None
