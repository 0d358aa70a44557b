"""Each deadline miss is put to its cause, and only the controller's and the transport's count."""

import math
import signal
import subprocess
import sys
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hilrig.bus import BusConfig
from hilrig.nodes.bounded import MAX_EVENTS
from hilrig.nodes.port import WRITE_CPU_S, Port
from hilrig.nodes.reports import DeadlineMiss, GuardChange, SlowStep
from hilrig.nodes.sentinel import MAX_FIFO_DUTY, DutyWatch, SentinelReport, cpu_ticks
from hilrig.protocol import Codec
from hilrig.protocol.binding import hilrig_binding
from hilrig.run.attribution import (
    LONG_STALL_S,
    Cause,
    Stall,
    StallIndex,
    attribute,
    cpu_busy,
    evidence_until,
    host_latch,
    host_watchdog_latch,
    read_sentinels,
    stalls_seen,
)
from hilrig.run.checks import Verdict, deadline_check, run_verdict
from hilrig.run.faults import fault_checks
from hilrig.run.results import FaultRecord
from hilrig.safety import WatchdogLatch
from hilrig.scenario import load_scenario

DEADLINE = 0.002
#: A command frame's signals, as the controller sends them.
COMMAND = hilrig_binding().command_signals(1.0)


def miss(step: int, t: float, wake_late: float = 0.0, latency: float | None = None) -> DeadlineMiss:
    return DeadlineMiss(step=step, t_sent=t, latency_s=latency, wake_late_s=wake_late)


def test_a_miss_when_the_emulator_itself_woke_late_is_the_hosts():
    att = attribute([miss(1, 10.0, wake_late=0.004)], [], [], DEADLINE)
    assert att.causes == [Cause.HOST_STALL]


def test_a_miss_during_a_stall_the_sentinel_saw_is_the_hosts():
    stall = Stall(t=10.0005, late=0.006)  # the sentinel slept through the step's window
    att = attribute([miss(1, 10.0)], [], [stall], DEADLINE)
    assert att.causes == [Cause.HOST_STALL]
    # The same miss, with the stall a second earlier: not the host's.
    assert attribute([miss(1, 10.0)], [], [Stall(9.0, 0.006)], DEADLINE).causes == [Cause.TRANSPORT]


def test_a_miss_whose_step_the_controller_computed_slowly_is_the_controllers():
    slow = [SlowStep(step=1, t_rx=10.0001, compute_s=0.006)]
    assert attribute([miss(257, 10.0)], slow, [], DEADLINE).causes == [Cause.CONTROLLER]  # 257 is step 1 mod 256
    # A slow step of the same 8-bit number 2.56 s earlier is another step.
    assert attribute([miss(257, 12.56)], slow, [], DEADLINE).causes == [Cause.TRANSPORT]


def test_only_the_controllers_and_the_transports_misses_count_and_stalls_make_it_inconclusive():
    stalls = attribute([miss(1, 1.0, wake_late=0.01), miss(2, 2.0, wake_late=0.01)], [], [], DEADLINE)
    check = deadline_check(stalls, misses=2, limit=0)
    assert check.verdict is Verdict.INCONCLUSIVE and "2 host stall" in check.detail
    assert run_verdict([check]) is Verdict.INCONCLUSIVE
    own = attribute([miss(1, 1.0, wake_late=0.01), miss(2, 2.0)], [], [], DEADLINE)
    failing = deadline_check(own, misses=2, limit=0)
    assert failing.verdict is Verdict.FAIL and "1 misses of the controller or the transport" in failing.detail
    assert run_verdict([check, failing]) is Verdict.FAIL
    assert deadline_check(None, misses=0, limit=0).verdict is Verdict.PASS
    # Within the limit even counting the host's misses: judged, and passed.
    assert deadline_check(stalls, misses=2, limit=5).verdict is Verdict.PASS


def test_misses_past_those_a_report_keeps_are_named_and_cannot_pass_a_run():
    # A long run kept its first misses only (hilrig.nodes.reports.keep): here 2 of 5.
    stalls = attribute([miss(1, 1.0, wake_late=0.01), miss(2, 2.0, wake_late=0.01)], [], [], DEADLINE)
    check = deadline_check(stalls, misses=5, limit=0)
    assert check.verdict is Verdict.INCONCLUSIVE, check
    assert "all 5: 0 controller, 0 transport, 2 host stall, and 3 past the first 2 not attributed" in check.detail
    # Those it kept already fail it: the rest change nothing.
    own = attribute([miss(1, 1.0)], [], [], DEADLINE)
    assert deadline_check(own, misses=4, limit=0).verdict is Verdict.FAIL


def test_misses_past_where_a_list_of_evidence_stopped_keeping_are_not_attributed():
    # A full list of slow steps ends at its last: a miss after it would lose its compute.
    slow = [SlowStep(step=k & 0xFF, t_rx=1.0 + k * 1e-3, compute_s=0.006) for k in range(MAX_EVENTS)]
    until = evidence_until(slow, [], [])
    assert until == slow[-1].t_rx
    late = miss(MAX_EVENTS + 5, until + 0.005)
    att = attribute([miss(1, 1.001), late], slow, [], DEADLINE, until)
    assert att.causes == [Cause.CONTROLLER]  # the late one is not read as the transport's
    assert "and 1 past the first 1 not attributed" in deadline_check(att, misses=2, limit=0).detail
    # Lists that are not full bound nothing; a sentinel's stalls are kept to their own bound.
    assert evidence_until(slow[:-1], [], [SentinelReport(period_s=1e-3, stall_threshold_s=2e-3)]) == math.inf


def test_a_slow_controller_cannot_hide_behind_a_stall_of_the_host():
    slow = [SlowStep(step=1, t_rx=10.0001, compute_s=0.006)]
    # The host stalled 2 ms in the window, but the controller computed for 6 ms: 4 ms more
    # than the stall explains, twice the half-deadline rule.
    assert attribute([miss(1, 10.0)], slow, [Stall(10.0005, 0.002)], DEADLINE).causes == [Cause.CONTROLLER]
    # A stall as long as the compute explains it all: the host's.
    assert attribute([miss(1, 10.0)], slow, [Stall(10.0005, 0.006)], DEADLINE).causes == [Cause.HOST_STALL]


def test_a_frame_left_in_the_controllers_socket_is_a_stall_of_the_host_not_transport():
    # The sentinel runs on the other vCPU and saw nothing; the controller computed in 0.2 ms,
    # but read the frame 3 ms after the kernel received it: its process was not running.
    queued = [SlowStep(step=1, t_rx=10.003, compute_s=0.0002, queued_s=0.003)]
    assert attribute([miss(1, 10.0)], queued, [], DEADLINE).causes == [Cause.HOST_STALL]
    # Read at once and computed at once: the time went elsewhere, on the bus or in a queue not its own.
    prompt = [SlowStep(step=1, t_rx=10.0001, compute_s=0.0002, queued_s=0.0)]
    assert attribute([miss(1, 10.0)], prompt, [], DEADLINE).causes == [Cause.TRANSPORT]
    # A queue wait does not excuse compute: 6 ms of it, 3 ms queued, is still the controller's.
    both = [SlowStep(step=1, t_rx=10.003, compute_s=0.006, queued_s=0.003)]
    assert attribute([miss(1, 10.0)], both, [], DEADLINE).causes == [Cause.CONTROLLER]
    # Nor a longer one: a slowed controller's step of a local run (4 ms deadline), 6.3 ms of
    # compute, 6.2 of it its own CPU, read 4.9 ms after its frame came: once put to the host.
    long_wait = [SlowStep(step=1, t_rx=10.0049, compute_s=0.00633, queued_s=0.0049, cpu_s=0.00624, write_cpu_s=0.00023)]
    assert attribute([miss(1, 10.0)], long_wait, [], 0.004).causes == [Cause.CONTROLLER]
    # The same wait with 0.3 ms of compute: the host's.
    light = [SlowStep(step=1, t_rx=10.0049, compute_s=0.0003, queued_s=0.0049, cpu_s=0.0003, write_cpu_s=0.0001)]
    assert attribute([miss(1, 10.0)], light, [], 0.004).causes == [Cause.HOST_STALL]


def test_a_step_preempted_mid_compute_is_the_hosts_and_its_own_cpu_time_the_controllers():
    # 4 ms of wall time for a step that used 0.3 ms of CPU: the host took the rest.
    preempted = [SlowStep(step=1, t_rx=10.0001, compute_s=0.004, cpu_s=0.0003)]
    assert attribute([miss(1, 10.0)], preempted, [], DEADLINE).causes == [Cause.HOST_STALL]
    # 4 ms of wall and 4 ms of CPU: a slow law, not a stall.
    busy = [SlowStep(step=1, t_rx=10.0001, compute_s=0.004, cpu_s=0.004)]
    assert attribute([miss(1, 10.0)], busy, [], DEADLINE).causes == [Cause.CONTROLLER]


def test_a_frame_that_waits_while_the_controller_finishes_its_last_step_is_the_controllers_backlog():
    # A law slower than its period: the next frame queues behind the step still computing.
    # That wait is the controller's own (backlog), not a stall of the host.
    backlog = [SlowStep(step=1, t_rx=10.008, compute_s=0.0002, backlog_s=0.008, queued_s=0.0, cpu_s=0.0002)]
    assert attribute([miss(1, 10.0)], backlog, [], DEADLINE).causes == [Cause.CONTROLLER]


def test_a_frame_held_up_by_a_previous_step_the_host_preempted_is_the_hosts():
    # Seen in a 60 s series here: a frame waited 8.2 ms behind the step before, which took
    # 8.4 ms of wall time for 0.2 ms of CPU; this step computed in 0.2 ms.
    held = [SlowStep(step=1, t_rx=10.008, compute_s=0.0002, backlog_s=0.0082, cpu_s=0.0002, backlog_host_s=0.0080)]
    assert attribute([miss(1, 10.0)], held, [], DEADLINE).causes == [Cause.HOST_STALL]


def test_the_cpu_a_send_takes_is_not_the_laws_and_past_what_a_send_costs_is_the_hosts():
    # 5.3 ms of CPU in a 6.8 ms step, 5 ms of it in sending the command: the law took 0.3 ms.
    sending = [SlowStep(step=1, t_rx=10.0001, compute_s=0.0068, cpu_s=0.0053, write_cpu_s=0.005)]
    assert attribute([miss(1, 10.0)], sending, [], DEADLINE).causes == [Cause.HOST_STALL]  # 1.5 ms preempted too
    # No preemption seen, but the write held the CPU 4 ms past what a write costs: a vCPU
    # taken away mid-write, charged to the thread (series here: 1.2 to 4.9 ms, 10 misses).
    held = [SlowStep(step=1, t_rx=10.0001, compute_s=0.0053, cpu_s=0.0053, write_cpu_s=0.005, write_host_s=0.004)]
    assert attribute([miss(1, 10.0)], held, [], DEADLINE).causes == [Cause.HOST_STALL]
    # A report with no such measure (written before it was): the send's time stays the transport's.
    sent_only = [SlowStep(step=1, t_rx=10.0001, compute_s=0.0053, cpu_s=0.0053, write_cpu_s=0.005)]
    assert attribute([miss(1, 10.0)], sent_only, [], DEADLINE).causes == [Cause.TRANSPORT]
    # The same step with the 5 ms in the law: the controller's.
    law = [SlowStep(step=1, t_rx=10.0001, compute_s=0.0053, cpu_s=0.0053, write_cpu_s=0.0001)]
    assert attribute([miss(1, 10.0)], law, [], DEADLINE).causes == [Cause.CONTROLLER]


def test_the_hosts_parts_of_one_step_add_up():
    # Seen in a series: 0.94 ms queued in the socket and 0.94 ms of the write past its
    # cost, neither over the 1 ms that makes a stall, together 1.88 ms of a 2.58 ms miss.
    parts = [SlowStep(step=1, t_rx=10.0012, compute_s=0.0013, queued_s=0.00095, cpu_s=0.0013, write_cpu_s=0.00082)]
    assert attribute([miss(1, 10.0)], parts, [], DEADLINE).causes == [Cause.TRANSPORT]
    parts[0] = parts[0].model_copy(update={"write_host_s": 0.00094})
    assert attribute([miss(1, 10.0)], parts, [], DEADLINE).causes == [Cause.HOST_STALL]


def _latch(silence_ms: float, t: float = 100.0, step: int = 12078) -> GuardChange:
    return GuardChange(step=step, state="latched", cause="missing", command=9.56, held=9.76, silence_ms=silence_ms, t=t)


def test_a_failsafe_latched_on_a_silence_the_hosts_stalls_explain_is_the_hosts():
    # A 10-minute soak here: two stalls of 23.5 and 27.2 ms back to back left the sensors
    # silent 52 ms at the controller, past its 30 ms hold, and latched its failsafe.
    latch = _latch(52.2)
    stalls = [Stall(t=100.0 - 0.050, late=0.0235), Stall(t=100.0 - 0.0265, late=0.0272)]
    never = lambda j: False  # noqa: E731 - no fault of the rig's own
    assert host_latch([latch], stalls, 0.03, never, 0.01) is latch
    # Without the stalls the platform really went silent: the latch stands, and is judged.
    assert host_latch([latch], [], 0.03, never, 0.01) is None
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
    assert host_latch([_latch(2.0)], [], 0.03, never, 0.01) is None
    assert host_latch([_latch(2.0)], [Stall(t=100.5, late=0.05)], 0.03, never, 0.01) is None


def test_a_fault_that_only_touches_a_silence_the_host_made_did_not_latch_it():
    # The VM's red CI run, at 20 Hz with a 1 s hold: two corrupt Sensor frames at run steps
    # 50-51, then no sample until the latch at step 70, 1.05 s after the last good one; a
    # counter skip began at step 70. The guest stalled 0.9 s in between.
    latch = _latch(1050.0, t=200.0, step=70)
    faults = lambda j: j in (50, 51, 70)  # noqa: E731
    stall = [Stall(t=199.05, late=0.9)]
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


def test_a_port_counts_the_cpu_its_writes_took_past_what_a_write_costs(monkeypatch):
    """A vCPU taken away mid-write cannot be had on demand, and a real write's CPU time
    varies with the host's stalls (a CI run read 3 ms for a 2 ms spin): the thread's CPU
    clock is a stand-in here, advanced by the send, on python-can's virtual bus."""
    cpu = [0.0]
    monkeypatch.setattr(time, "thread_time", lambda: cpu[0])
    port = Port(BusConfig(interface="virtual", channel="write-host"), Codec(), listens=())
    try:
        real_send = port.bus.send
        took = [0.0]

        def send(msg, timeout=None):
            cpu[0] += took[0]
            real_send(msg, timeout)

        port.bus.send = send
        took[0] = 0.8 * WRITE_CPU_S
        port.send("ServoCommand", COMMAND)
        port.transmit("ServoCommand", [port.codec.encode("ServoCommand", COMMAND)])
        assert port.write_host_s == 0.0, "a write within its cost is the sender's, none of it the host's"
        took[0] = WRITE_CPU_S + 0.002
        port.send("ServoCommand", COMMAND)
        assert port.write_host_s == pytest.approx(0.002)
        port.transmit("ServoCommand", [port.codec.encode("ServoCommand", COMMAND)] * 2)
        assert port.write_host_s == pytest.approx(0.006), "each frame written is judged on its own"
    finally:
        port.bus.shutdown()


def test_a_sentinel_whose_own_cpu_share_passes_the_bound_is_told_so():
    # The clocks are given (a stand-in for the VM's emulation, which cannot be had here):
    # 1.3% of its CPU is what a 1 kHz sentinel takes on this host; 20% is over the bound.
    watch = DutyWatch(MAX_FIFO_DUTY, cpu=0.0, wall=0.0)
    assert not watch.over(cpu=0.0065, wall=0.5) and watch.duty == pytest.approx(0.013)
    assert watch.over(cpu=0.0065 + 0.1, wall=1.0) and watch.duty == pytest.approx(0.2)
    assert not watch.over(cpu=0.2, wall=1.0), "no time passed: nothing to judge"


def test_a_miss_that_the_hosts_part_alone_took_past_a_short_deadline_is_the_hosts():
    # 500 Hz, a 1 ms deadline: the frame sat 0.85 ms in the controller's socket and was
    # computed in 0.21 ms; the response took 1.14 ms. Under the 1 ms that makes a stall, but
    # without it the response was 0.29 ms: the host's (a run here put 362 such to the transport).
    step = [SlowStep(step=1, t_rx=10.00085, compute_s=0.00021, queued_s=0.00085, cpu_s=0.0002, write_cpu_s=0.0001)]
    assert attribute([miss(1, 10.0, latency=0.00114)], step, [], 0.001).causes == [Cause.HOST_STALL]
    # The same wait in a response of 2.25 ms: 1.4 ms that the host does not explain.
    assert attribute([miss(1, 10.0, latency=0.00225)], step, [], 0.001).causes == [Cause.TRANSPORT]
    # Never answered: no response to take the host's part from.
    assert attribute([miss(1, 10.0)], step, [], 0.001).causes == [Cause.TRANSPORT]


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
    assert cpu_busy([], 10.6, 11.4) is None and stalls_seen([]) is None, "no sentinel"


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


def test_the_deadline_check_says_how_busy_the_cpus_were_and_what_lightens_a_saturated_rig():
    stalls = attribute([miss(1, 1.0, wake_late=0.01)], [], [], DEADLINE)
    light = deadline_check(stalls, misses=1, limit=0, cpu_busy=0.38)
    assert light.verdict is Verdict.INCONCLUSIVE and light.detail.endswith("the CPUs were 38% busy in the run")
    heavy = deadline_check(stalls, misses=1, limit=0, cpu_busy=0.99)
    assert "99% busy" in heavy.detail and "--no-monitor" in heavy.detail
    assert "--no-monitor" not in deadline_check(None, misses=0, limit=0, cpu_busy=0.99).detail, "no misses, no advice"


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
    stalls = [Stall(t=3752.9704, late=0.0235), Stall(t=3752.9681, late=0.0293)]
    never = lambda j: False  # noqa: E731 - no fault of the rig's own
    assert host_watchdog_latch(latch, stalls, 0.03, never, 0.01) is latch
    assert host_watchdog_latch(latch, [], 0.03, never, 0.01) is None  # the controller really went quiet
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


def test_a_step_the_controller_did_not_answer_being_late_is_judged_on_the_answer_it_would_have_sent():
    # 1 kHz, a 0.5 ms deadline: the frame sat 0.9 ms in the controller's socket, was read
    # 1.3 ms after it came, computed in 25 us, and no command went (superseded: the next
    # sample was queued). Without the host's 0.9 ms its answer was in time: the host's.
    def unsent(read_after: float, queued: float) -> SlowStep:
        return SlowStep(step=1, t_rx=10.0 + read_after, compute_s=25e-6, queued_s=queued, sent=False)

    deadline = 0.0005
    assert attribute([miss(1, 10.0)], [unsent(0.0013, 0.0009)], [], deadline).causes == [Cause.HOST_STALL]
    # Read 1.6 ms after it came, of which 0.9 ms in the socket: 0.7 ms on the way is the transport's.
    assert attribute([miss(1, 10.0)], [unsent(0.0016, 0.0009)], [], deadline).causes == [Cause.TRANSPORT]
    # Answered (its command lost on the way): no answer it would have sent to judge, the transport's.
    sent = SlowStep(step=1, t_rx=10.0013, compute_s=25e-6, queued_s=0.0009)
    assert attribute([miss(1, 10.0)], [sent], [], deadline).causes == [Cause.TRANSPORT]


_times = st.floats(0.0, 10.0, allow_nan=False)
_stalls = st.lists(st.builds(Stall, _times, st.one_of(st.floats(0.0, 0.05), st.floats(LONG_STALL_S, 5.0))), max_size=60)


@settings(max_examples=300)
@given(_stalls, _times, st.floats(0.0, 0.2))
def test_the_stall_index_finds_exactly_the_stalls_a_scan_of_them_all_finds(stalls, start, width):
    # The rule the index must keep: began before the window's end, ended after its start.
    expected = sorted((s for s in stalls if s.t < start + width and s.t + s.late > start), key=lambda s: (s.t, s.late))
    found = sorted(StallIndex(stalls).overlapping(start, start + width), key=lambda s: (s.t, s.late))
    assert found == expected


def test_a_long_stall_that_began_long_before_a_window_is_found_beside_short_ones():
    index = StallIndex([Stall(0.0, 3.0), Stall(2.9, 0.002), Stall(2.5, 0.01), Stall(3.2, 0.001)])
    found = sorted(index.overlapping(2.9005, 2.9010), key=lambda s: s.t)
    assert found == [Stall(0.0, 3.0), Stall(2.9, 0.002)]
    assert index.overlapping(3.1, 3.15) == []  # after the long one ended, before the next began
