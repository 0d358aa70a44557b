"""The conductor's view of the deadline: each run step's response as the bus shows it.

No processes: ResponseWatch is fed platform steps and made-up arrival times. Its figures
are what the real-time verdict judges, on the emulator and on an outside platform alike.
"""

import time

import pytest

from hilrig.nodes.responses import ResponseWatch, clock_offset, host_time
from hilrig.protocol import Frame
from hilrig.protocol.e2e import E2EStatus

DEADLINE = 0.002
DT = 0.01


def watch(origin: int = 100, broken=lambda j: False) -> ResponseWatch:
    return ResponseWatch(DEADLINE, origin, broken)


def test_an_answer_within_the_deadline_is_timed_and_not_missed():
    w = watch()
    w.sensor(100, 1.000)
    w.command(100, 1.0004)
    r = w.finish(1.01)
    assert (r.judged, r.deadline_misses) == (1, 0)
    assert r.response_us.p50 == pytest.approx(400, rel=0.01)


def test_a_late_answer_is_a_miss_with_its_latency_and_a_missing_one_a_miss_without():
    w = watch()
    w.sensor(100, 1.00)
    w.command(100, 1.005)  # 5 ms: late
    w.sensor(101, 1.01)  # never answered
    w.sensor(102, 1.02)
    w.command(102, 1.0201)
    w.sensor(103, 1.03)  # step 101 is two steps behind now: missed
    r = w.finish(1.0301)  # 103 is 0.1 ms old at the end: not judged yet, not a miss
    assert r.judged == 3 and r.deadline_misses == 2
    assert [(m.step, m.latency_s) for m in r.misses] == [(100, pytest.approx(0.005)), (101, None)]
    assert r.misses[0].t_sent == 1.00, "the miss is placed at the sensor frame's arrival, for the attribution"


def test_only_the_first_command_answers_a_step():
    w = watch()
    w.sensor(100, 1.0)
    w.command(100, 1.0003)
    w.command(100, 1.0090)  # a duplicate: no second response, no miss
    r = w.finish(1.02)
    assert (r.judged, r.deadline_misses, r.response_us.count) == (1, 0, 1)


def test_a_step_the_rig_broke_on_purpose_is_not_judged():
    w = watch(origin=100, broken=lambda j: j == 1)  # run step 1 = platform step 101
    w.sensor(101, 1.0)  # its command was dropped by the rig's fault
    w.sensor(102, 1.01)
    w.sensor(103, 1.02)
    w.command(103, 1.0201)
    r = w.finish(1.03)
    assert r.unjudged == 1
    assert [m.step for m in r.misses] == [102], "102 went unanswered with no fault: a miss; 101 is the fault's"


def test_a_step_unanswered_when_the_run_ends_is_missed_once_its_deadline_has_passed():
    w = watch()
    w.sensor(100, 1.0)
    assert w.finish(1.0 + 2 * DEADLINE).deadline_misses == 1


def frame(ts: float) -> Frame:
    return Frame("Sensor", {}, E2EStatus.OK, 0, ts)


def test_receive_timestamps_are_put_on_the_hosts_clock_and_a_foreign_clock_is_not_trusted():
    offset = 1_000_000.0  # time.time() - time.perf_counter()
    assert host_time(frame(offset + 5.0), offset, read_at=5.003) == pytest.approx(5.0)
    # No timestamp, or an adapter's own clock (seconds since it powered up): when it was read.
    assert host_time(frame(0.0), offset, read_at=5.003) == 5.003
    assert host_time(frame(123.4), offset, read_at=5.003) == 5.003


def test_a_command_before_its_sensor_frame_is_the_platforms_lateness_not_a_miss():
    # The platform stalled before sending step 101; the controller, finding no sample half a
    # period after it was due, commanded step 101 on its own timer.
    w = watch()
    w.sensor(100, 1.000)
    w.command(100, 1.0003)
    w.command(101, 1.015)
    w.sensor(101, 1.018)
    w.sensor(102, 1.020)
    w.command(102, 1.0203)
    r = w.finish(1.03)
    assert (r.sensor_late, r.deadline_misses, r.judged) == (1, 0, 2)


def test_a_command_read_before_its_sensor_frame_but_stamped_after_it_is_timed_by_the_stamps():
    # Two senders' datagrams delivered from two CPUs: the conductor's socket is handed the
    # command first, though the kernel stamped the sensor frame 6 us before it.
    w = watch()
    w.command(100, 1.000406)
    w.sensor(100, 1.000400)
    w.command(101, 1.0125)  # stamped 2.5 ms after its sensor frame: a miss, whichever was read first
    w.sensor(101, 1.0100)
    w.command(101, 1.0126)  # a repeat answer counts for nothing
    r = w.finish(1.02)
    assert (r.sensor_late, r.judged, r.deadline_misses) == (0, 2, 1)
    assert [m.step for m in r.misses] == [101] and r.misses[0].latency_s == pytest.approx(0.0025)
    assert r.response_us.max == pytest.approx(2500)


def test_the_clock_offset_keeps_its_tightest_reading_so_a_stall_mid_reading_does_not_skew_the_run(monkeypatch):
    """A preemption between the two clocks' readings cannot be had on demand: made-up clocks
    stand in, the first reading stalled 5 ms after time.time() was read."""
    true_offset = 1000.0
    readings = iter([0.0, 0.005, 0.010, 0.0100002, 0.020, 0.0200004])  # perf_counter: before, after, ...
    walls = iter([true_offset + 0.0, true_offset + 0.0100001, true_offset + 0.0200002])
    monkeypatch.setattr(time, "perf_counter", lambda: next(readings))
    monkeypatch.setattr(time, "time", lambda: next(walls))
    assert clock_offset(samples=3) == pytest.approx(true_offset, abs=1e-6)
    # The first reading alone, as before: off by half the stall.
    readings, walls = iter([0.0, 0.005]), iter([true_offset])
    assert abs(clock_offset(samples=1) - true_offset) > 0.002


def test_steps_left_unanswered_after_the_controller_said_it_disarmed_are_not_misses():
    w = watch()
    w.controller_armed(True, 0.99)
    w.sensor(100, 1.000)  # unanswered, its deadline passed while the controller was armed: missed
    w.controller_armed(False, 1.005)  # its arm switch went to SAFE: it commands nothing from here
    w.sensor(101, 1.010)
    w.sensor(102, 1.020)
    w.sensor(103, 1.030)
    r = w.finish(1.04)
    assert (r.judged, r.deadline_misses, r.after_disarm) == (1, 1, 3)
    assert [m.step for m in r.misses] == [100]
    # Armed again (by hand): its steps are judged again, and one it answers late is a miss.
    w = watch()
    w.controller_armed(False, 0.99)
    w.controller_armed(True, 0.995)
    w.sensor(100, 1.000)
    w.command(100, 1.004)
    w.sensor(101, 1.010)
    r = w.finish(1.02)
    assert (r.judged, r.deadline_misses, r.after_disarm) == (2, 2, 0)


def test_a_step_answered_late_after_the_controller_disarmed_is_still_a_miss():
    w = watch()
    w.sensor(100, 1.000)
    w.controller_armed(False, 1.001)
    w.command(100, 1.004)  # its answer came, late: the disarm does not excuse it
    r = w.finish(1.02)
    assert (r.judged, r.deadline_misses, r.after_disarm) == (1, 1, 0)


def test_a_long_bad_run_keeps_the_first_misses_and_counts_them_all(monkeypatch):
    # The cap that bounds every report's list of events (hilrig.verdict.reports.keep), made
    # small here so that the run need not be 10 000 misses long.
    monkeypatch.setattr("hilrig.nodes.bounded.MAX_EVENTS", 5)
    w = watch()
    for k in range(100, 120):
        w.sensor(k, (k - 100) * DT)
        w.command(k, (k - 100) * DT + 0.005)  # every answer 5 ms late
    r = w.finish(0.3)
    assert r.deadline_misses == 20
    assert [m.step for m in r.misses] == [100, 101, 102, 103, 104]
