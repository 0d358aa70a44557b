"""The safety rules as state machines, driven with a fake clock: no process, no bus, no sleep."""

import pytest
from helpers import PAPER

from hilrig.core import InProcessLink, PlantLoop, Reply, SimulatedClock
from hilrig.model.emulator import PlantEmulator, SensorSample
from hilrig.safety import (
    Arming,
    ArmState,
    ArmSwitch,
    CommandWatchdog,
    CycleWatch,
    DeadlineAction,
    DeadlinePolicy,
    SilenceWatch,
    SwitchAction,
)
from hilrig.scenario import load_scenario


def test_arming_starts_disarmed_and_arms_only_when_asked():
    a = Arming()
    assert not a.armed
    assert a.arm(1.0, "conductor")
    assert a.state is ArmState.ARMED
    a.disarm(2.0, "operator")
    assert not a.armed
    assert [(e.t, e.state, e.source) for e in a.events] == [
        (1.0, ArmState.ARMED, "conductor"),
        (2.0, ArmState.DISARMED, "operator"),
    ]


def test_arming_says_how_long_it_has_been_armed_for_the_maximum_run_time():
    a = Arming()
    assert a.armed_for(5.0) == 0.0, "never armed"
    a.arm(10.0, "operator")
    assert a.armed_for(12.5) == 2.5
    a.arm(11.0, "conductor")  # a second ARM while armed does not restart the clock
    assert a.armed_for(12.5) == 2.5
    a.disarm(13.0, "operator")
    assert a.armed_for(20.0) == 0.0
    a.arm(30.0, "operator")
    assert a.armed_for(31.0) == 1.0, "a new arm starts its own count"


def test_an_emergency_stop_latches_until_it_is_cleared_by_hand():
    a = Arming()
    a.arm(0.0, "conductor")
    a.estop(1.0, "operator")
    assert a.state is ArmState.ESTOPPED
    # Nothing re-arms a latched emergency stop: not the conductor, not an operator's arm.
    assert not a.arm(2.0, "conductor")
    assert not a.arm(3.0, "operator")
    a.disarm(4.0, "conductor")
    assert a.state is ArmState.ESTOPPED
    # The hand reset leaves it disarmed, never armed.
    a.clear_estop(5.0, "operator")
    assert a.state is ArmState.DISARMED
    assert a.arm(6.0, "operator")


def test_a_failsafe_latched_on_a_sensor_loss_is_left_only_by_a_rearm_by_hand():
    a = Arming()
    a.arm(0.0, "conductor")
    a.latch_failsafe(1.0, "its input guard (missing samples past the hold)")
    # Still commanding, its safe command only: the servo is not left to chance.
    assert a.state is ArmState.FAILSAFE and a.armed
    a.arm(2.0, "conductor")  # the conductor's ARM of a new run does not clear it
    assert a.state is ArmState.FAILSAFE
    assert a.armed_for(3.0) == 3.0, "the maximum run time counts on from the arm"
    assert a.arm(4.0, "operator", by_hand=True) and a.state is ArmState.ARMED
    assert a.armed_for(5.0) == 1.0, "a re-arm starts its own count"
    a.latch_failsafe(6.0, "its input guard (implausible samples past the hold)")
    a.disarm(7.0, "operator")
    assert a.state is ArmState.DISARMED
    a.latch_failsafe(8.0, "its input guard (missing samples past the hold)")
    assert a.state is ArmState.DISARMED, "a disarmed controller has nothing to latch"
    a.arm(9.0, "conductor")
    a.latch_failsafe(10.0, "its input guard (missing samples past the hold)")
    a.estop(11.0, "operator")
    assert a.state is ArmState.ESTOPPED and not a.arm(12.0, "operator", by_hand=True)
    assert [e.state for e in a.events] == [
        ArmState.ARMED,
        ArmState.FAILSAFE,
        ArmState.ARMED,
        ArmState.FAILSAFE,
        ArmState.DISARMED,
        ArmState.ARMED,
        ArmState.FAILSAFE,
        ArmState.ESTOPPED,
    ]


def test_a_rigs_arm_switch_arms_only_on_a_move_from_safe_and_disarms_at_safe():
    sw = ArmSwitch()
    assert not sw.permits, "not heard yet: nothing may arm"
    # Already at ARM when first heard: no arming by surprise, until it is seen at SAFE.
    assert sw.heard(True) is None and sw.permits
    assert sw.heard(True) is None
    assert sw.heard(False) is SwitchAction.DISARM and not sw.permits
    assert sw.heard(False) is None, "no move, no action"
    assert sw.heard(True) is SwitchAction.ARM
    assert sw.heard(True) is None
    fresh = ArmSwitch()
    assert fresh.heard(False) is None, "first heard at SAFE: nothing was armed by it"
    assert fresh.heard(True) is SwitchAction.ARM


def test_a_rigs_arm_switch_gone_silent_permits_nothing_and_must_be_seen_at_safe_again():
    sw = ArmSwitch(max_age_s=0.25)
    assert sw.check(10.0) is None, "never heard: nothing to lose"
    sw.heard(False, 0.0)
    assert sw.heard(True, 0.1) is SwitchAction.ARM
    assert sw.check(0.35) is None and sw.permits, "heard within its max age"
    assert sw.check(0.36) is SwitchAction.DISARM, "silent past its max age while at ARM"
    assert not sw.permits and sw.silent and sw.check(0.5) is None
    # Back at ARM, it arms nothing: the panel that came back must be seen at SAFE first.
    assert sw.heard(True, 0.6) is None and sw.permits and not sw.silent
    assert sw.heard(False, 0.7) is SwitchAction.DISARM
    assert sw.heard(True, 0.8) is SwitchAction.ARM
    at_safe = ArmSwitch(max_age_s=0.25)
    at_safe.heard(False, 0.0)
    assert at_safe.check(1.0) is None and at_safe.silent, "silent at SAFE: nothing armed to disarm"


def test_command_watchdog_starts_latched_holds_a_short_loss_and_latches_a_long_one():
    w = CommandWatchdog(0.03)
    assert w.expired(0.0), "a platform never armed holds its failsafe"
    w.feed(0.5)
    assert w.expired(0.5), "a command does not arm the platform: only a re-arm does"
    w.rearm(1.0)
    w.feed(1.0)
    assert not w.expired(1.03), "a loss of up to the timeout is held"
    w.feed(1.03)
    assert not w.expired(1.06)
    assert w.expired(1.0601), "past the timeout the failsafe latches"
    w.feed(1.07)
    assert w.expired(1.07), "and commands that come back do not release it"
    assert w.latches == 1
    w.rearm(2.0)
    assert not w.expired(2.0)


def test_cycle_watch_declares_a_peer_lost_after_n_unanswered_cycles_in_a_row():
    c = CycleWatch(3)
    assert not c.cycle(False)
    assert not c.cycle(False)
    assert not c.cycle(True), "an answer resets the count"
    assert not c.cycle(False)
    assert not c.cycle(False)
    assert c.cycle(False)
    assert c.unanswered == 3


def test_cycle_watch_holds_a_peer_that_answers_every_cycle_late_as_far_behind_as_its_newest_answer():
    c = CycleWatch(3)
    # Each cycle's answer is for the cycle two before it: late every time, never silent.
    assert not any(c.cycle(False, behind=2) for _ in range(100))
    assert c.unanswered == 2
    # Its answers fall further behind, one cycle a cycle: that is silence, and a loss at 3.
    assert [c.cycle(False, behind=b) for b in (3, 4)] == [True, True]
    # A late answer does not count as more cycles than have passed since it kept up.
    c = CycleWatch(3)
    assert not c.cycle(False, behind=50) and c.unanswered == 1


def test_silence_watch_is_quiet_until_the_peer_was_heard_once():
    s = SilenceWatch(0.03)
    assert not s.lost(100.0), "monitoring starts at the first frame, as CANopen's heartbeat consumer"
    s.heard(1.0)
    assert not s.lost(1.03)
    assert s.lost(1.031)
    assert s.silence(1.05) == pytest.approx(0.05)


@pytest.mark.parametrize(
    ("policy", "late", "missing"),
    [
        ("warn", DeadlineAction.APPLY, DeadlineAction.HOLD),
        ("failsafe", DeadlineAction.FAILSAFE, DeadlineAction.FAILSAFE),
        ("abort", DeadlineAction.ABORT, DeadlineAction.ABORT),
    ],
)
def test_deadline_policy_counts_every_late_or_missing_answer(policy, late, missing):
    d = DeadlinePolicy(0.002, policy)
    assert d.judge(0.0019) is DeadlineAction.APPLY
    assert d.judge(0.0021) is late
    assert d.judge(None) is missing
    assert d.misses == 2


class ScriptedLink:
    """A controller that answers as scripted: a command, or None for no answer."""

    def __init__(self, script):
        self.script = list(script)

    def exchange(self, step: int, sample: SensorSample) -> Reply:
        return Reply(self.script[step])


def test_plant_loop_holds_the_last_command_then_goes_to_failsafe_when_commands_stop():
    sc = load_scenario(PAPER)
    dt = sc.sample_time
    rows = []
    # Three periods of watchdog at 100 Hz: commands for 5 steps, then silence.
    link = ScriptedLink([10.0] * 5 + [None] * 6)
    watchdog = CommandWatchdog(0.03)
    watchdog.rearm(0.0)
    loop = PlantLoop(PlantEmulator(sc), link, watchdog, failsafe_position=-1.0, sink=rows.append)
    clock = SimulatedClock(dt)
    for k in range(11):
        loop.step(k, clock.now())
        clock.wait_until((k + 1) * dt)
    applied = [r.command for r in rows]
    failsafe = [bool(r.failsafe) for r in rows]
    # Held for the 30 ms of the watchdog (steps 5, 6, 7 are 10, 20, 30 ms after the last command)...
    assert applied[:8] == [10.0] * 8
    assert failsafe[:8] == [False] * 8
    # ...then failsafe, and the loop goes on stepping.
    assert applied[8:] == [-1.0] * 3 and all(failsafe[8:])
    assert loop.failsafe_steps == 3


def test_a_command_that_lands_late_in_the_period_acts_only_from_then_on():
    sc = load_scenario(PAPER)

    def run(delay: float) -> float:
        emu = PlantEmulator(sc)
        emu.apply(emu.servo.position + 5.0, delay=delay)
        return emu.plant.r

    on_time, late, whole = run(0.0), run(0.003), run(sc.sample_time)
    held = PlantEmulator(sc)
    held.apply(held.servo.position)  # the old command over the whole period
    # The later the command lands, the closer the period is to one with the old command held.
    assert abs(on_time - held.plant.r) > abs(late - held.plant.r) > 0
    assert whole == pytest.approx(held.plant.r)


def test_in_process_link_is_the_offline_loop():
    sc = load_scenario(PAPER)
    from hilrig.model.reference import sample_reference
    from hilrig.offline.simulation import simulate
    from hilrig.scenario import build_controller

    trace = simulate(sc, build_controller(sc))
    ctl = build_controller(sc)
    ref = sample_reference(sc.reference, sc.sample_time, sc.steps + 1)
    link = InProcessLink(ctl, ref)
    emu = PlantEmulator(sc)
    u0 = link.exchange(0, emu.sample()).command
    assert u0 == pytest.approx(trace["command"][0])


def test_stats_memory_stays_flat_and_its_percentiles_are_good_to_half_a_percent():
    import numpy as np

    from hilrig.verdict.reports import Stats

    rng = np.random.default_rng(0)
    values = rng.lognormal(np.log(300e-6), 0.6, 1_000_000)  # an hour-long run's latencies, roughly
    s = Stats()
    for v in values:
        s.add(float(v))
    assert len(s.bins) < 2000, "bins, not samples"
    summary = s.summary()
    assert summary.count == values.size and summary.max == values.max()
    for q, got in ((50, summary.p50), (99, summary.p99)):
        exact = float(np.percentile(values, q))
        assert abs(got - exact) <= 0.005 * exact, (q, got, exact)
    s.add(0.0)
    assert Stats().summary().p50 is None


def test_asking_whether_the_watchdog_is_latched_judges_no_time():
    """Only the loop's decision point judges a loss: a question in between must not latch it early."""
    w = CommandWatchdog(0.03)
    w.rearm(0.0)
    w.feed(0.0)
    assert not w.latched, "0.05 s may have passed, but no one judged it"
    w.feed(0.029)  # the command that keeps the loss short lands
    assert not w.expired(0.031)
    assert not w.latched
    assert w.expired(0.0600) and w.latched


def test_the_one_miss_rule_counts_no_answer_and_a_late_one_and_not_one_at_the_deadline():
    from hilrig.safety import missed

    assert missed(None, 0.002) and missed(0.0020001, 0.002)
    assert not missed(0.002, 0.002) and not missed(0.0, 0.002)
