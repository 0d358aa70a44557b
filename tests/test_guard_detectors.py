"""The guard's detectors with scripted inputs: the frozen sensor (firmware_model/frozen.py) and the servo that does
not follow (firmware_model/servo_check.py). Each bound as its docstring states it, and what neither may flag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_model.failsafe import Cause, FailsafeConfig, InputGuard, LossState
from firmware_model.frozen import FrozenConfig, FrozenSensorCheck
from firmware_model.servo_check import ServoCheckConfig, ServoFollowCheck
from hilrig.offline.simulation import simulate
from hilrig.scenario import build_controller, load_scenario

DT = 0.01


def motion(n: int, rate: float = 20.0, accel: float = 0.0):
    """A platform turning: angle and rate sampled each period (exactly consistent)."""
    t = np.arange(n) * DT
    return rate * t + 0.5 * accel * t**2, rate + accel * t


def first_flag(check: FrozenSensorCheck, angles, rates, command=lambda k: 0.0) -> int | None:
    for k, (a, r) in enumerate(zip(angles, rates, strict=True)):
        if check.update(float(a), float(r), command(k)):
            return k
    return None


@pytest.mark.parametrize(("rate", "within"), [(25.0, 2), (10.0, 4), (2.5, 10)])
def test_both_sensors_frozen_while_turning_are_flagged_within_the_stated_bound(rate, within):
    angles, rates = motion(200, rate)
    angles[100:], rates[100:] = angles[100], rates[100]  # both frozen from step 100
    k = first_flag(FrozenSensorCheck(FrozenConfig(), DT), angles, rates)
    assert k is not None and 100 < k <= 100 + within, k
    # The bound of the docstring: the first n > threshold / (dt |r|) + skew_periods.
    assert k - 100 == math.floor(0.2 / (DT * rate) + 1.0) + 1


def test_one_sensor_stuck_or_stepped_is_flagged_too():
    angles, rates = motion(200, 20.0)
    angles[100:] = angles[100]  # the angle stuck, the gyro alive
    assert first_flag(FrozenSensorCheck(FrozenConfig(), DT), angles, rates) is not None
    angles, rates = motion(200, 0.0)
    angles[100:] += 2.0  # a 2 deg step in the angle alone
    assert first_flag(FrozenSensorCheck(FrozenConfig(), DT), angles, rates) == 100


def test_both_frozen_at_rest_are_flagged_once_the_command_moves_and_not_before():
    angles, rates = np.full(100, 3.0), np.zeros(100)
    still = FrozenSensorCheck(FrozenConfig(), DT)
    assert first_flag(still, angles, rates) is None, "a platform at rest with a steady command is no fault"
    moving = FrozenSensorCheck(FrozenConfig(), DT)
    k = first_flag(moving, angles, rates, command=lambda k: 0.1 * k)  # 1 deg per 10 periods
    assert k == 10, k


def test_consistent_motion_noise_and_a_constant_bias_are_not_flagged():
    rng = np.random.default_rng(3)
    angles, rates = motion(3000, 15.0, accel=-8.0)
    angles += 0.001 * np.round(rng.normal(0, 1, 3000))  # the DBC's 0.001 deg steps
    rates += 0.5 + rng.normal(0, 0.1, 3000)  # the robustness campaign's worst gyro: bias 0.5, noise 0.1 deg/s
    assert first_flag(FrozenSensorCheck(FrozenConfig(), DT), angles, rates) is None
    # A gyro sampled a period behind the angle: within skew_periods.
    a, r = motion(600, 40.0, accel=-60.0)
    assert first_flag(FrozenSensorCheck(FrozenConfig(), DT), a[1:], r[:-1]) is None


def test_a_long_gap_restarts_the_check_and_disabled_it_never_flags():
    check = FrozenSensorCheck(FrozenConfig(), DT)
    angles, rates = motion(30, 20.0)
    for a, r in zip(angles[:15], rates[:15], strict=True):
        check.update(float(a), float(r), 0.0)
    for _ in range(FrozenConfig().max_gap_periods + 1):
        check.gap()
    assert not check.update(float(angles[29]), float(rates[29]), 0.0), "no window across a long hole"
    off = FrozenSensorCheck(FrozenConfig(enabled=False), DT)
    assert first_flag(off, np.zeros(50), np.full(50, 50.0)) is None


def test_the_guard_holds_a_detection_and_releases_it_or_latches_past_its_hold_and_says_why():
    sc = load_scenario("paper_fig4")

    def states(freeze: int) -> list[LossState]:
        guard = InputGuard(build_controller(sc), FailsafeConfig(hold_s=0.03))
        guard.rearm()
        angles, rates = motion(400, 20.0)
        angles[100 : 100 + freeze], rates[100 : 100 + freeze] = angles[100], rates[100]
        out = []
        for a, r in zip(angles, rates, strict=True):
            guard.step((float(a), float(r)), (10.0, 0.0))
            out.append(guard.state)
            if guard.state is LossState.HOLD:
                assert guard.last_event is not None and guard.last_event.cause is Cause.FROZEN
        return out

    short = states(30)  # frozen 0.3 s: held, then released once the window agrees again
    first = short.index(LossState.HOLD)
    assert 100 < first <= 103 and LossState.LATCHED not in short and short[-1] is LossState.OK
    assert short.index(LossState.OK, first) <= 100 + 30 + 10 + 1, "released within a window of the freeze's end"
    long = states(200)  # frozen 2 s: latched 0.5 s (detection_hold_s) after the detection
    assert long.index(LossState.LATCHED) == long.index(LossState.HOLD) + 51


def _servo_check(commands, feedback, **model) -> int | None:
    check = ServoFollowCheck(ServoCheckConfig(**model), DT)
    for k, (u, p) in enumerate(zip(commands, feedback, strict=True)):
        if check.update(float(u), float(p)):
            return k
    return None


def _servo(u, delay: int = 0, tau: float = 0.0, rate: float | None = None):
    """A healthy servo's position, one period after each command: delay, first-order lag, slew limit."""
    a = 1.0 - np.exp(-DT / tau) if tau else 1.0
    p, out = float(u[0]), []
    for k in range(len(u)):
        target = u[max(k - delay, 0)]
        move = (target - p) * a
        if rate is not None:
            move = float(np.clip(move, -rate * DT, rate * DT))
        p += move
        out.append(p)
    return np.array(out)


def test_a_servo_that_follows_as_declared_is_never_flagged():
    u = 9.0 + 3.0 * np.sin(np.arange(600) * DT * 2.0) + np.where(np.arange(600) > 300, 4.0, 0.0)  # and a step
    for delay, tau, rate in [(0, 0.0, None), (2, 0.0, None), (0, 0.05, None), (1, 0.04, 40.0)]:
        p = _servo(u, delay, tau, rate)
        model = {"delay_periods": delay, "time_constant_s": tau, "rate_limit_deg_s": rate}
        assert _servo_check(u, p, **model) is None, model
        late = np.concatenate([[p[0]] * 2, p[:-2]])  # its feedback two periods late: within the slack
        assert _servo_check(u, late, **model) is None, model


@pytest.mark.parametrize(
    ("fault", "within"),
    [("stuck", 8), ("reversed", 4), ("saturated", 8), ("slowed", 12)],
)
def test_a_servo_that_does_not_follow_is_flagged_within_its_bound(fault, within):
    u = np.concatenate([np.full(100, 9.0), 9.0 + 0.2 * np.arange(1, 101)])  # the command ramps from step 100
    p = _servo(u)
    if fault == "stuck":
        p[100:] = 9.0
    elif fault == "reversed":
        p[100:] = 2 * 8.0 - u[100:]  # reversed about 8 deg
    elif fault == "saturated":
        p = np.minimum(p, 9.0)  # its travel cut at 9 deg
    else:
        p[100:] = 9.0 + 0.02 * np.arange(1, 101)  # slewing a tenth as fast
    k = _servo_check(u, p)
    assert k is not None and 100 <= k <= 100 + within, k


def test_the_servo_check_waits_for_feedback_and_can_be_turned_off():
    u = np.linspace(0, 20, 100)
    check = ServoFollowCheck(ServoCheckConfig(), DT)
    assert not any(check.update(float(x), None) for x in u), "no feedback: nothing judged"
    off = ServoFollowCheck(ServoCheckConfig(enabled=False), DT)
    assert not any(off.update(float(x), 0.0) for x in u)


def test_the_frozen_check_integrates_across_short_gaps():
    angles, rates = motion(300, 20.0)
    angles[150:], rates[150:] = angles[150], rates[150]
    check = FrozenSensorCheck(FrozenConfig(), DT)
    flagged = None
    for k, (a, r) in enumerate(zip(angles, rates, strict=True)):
        if k % 4 == 3:  # one sample in four lost
            check.gap()
        elif check.update(float(a), float(r), 0.0):
            flagged = k
            break
    assert flagged is not None and 150 < flagged <= 158, flagged


#: Healthy platforms a scenario may declare, which the detectors must not flag (the
#: scenario fits them: hilrig.scenario.Scenario.guard). From an adversarial review.
HEALTHY = [
    ({}, None),
    ({}, "pid"),
    ({"servo": {"time_constant": 0.05}}, "pid"),
    ({"servo": {"time_constant": 0.04, "rate_limit": 60.0, "delay_samples": 2}}, None),
    ({"sensors": {"encoder": {"resolution": 0.25}}}, None),
    ({"sensors": {"gyro": {"rate_hz": 25.0}}}, None),
    ({"sensors": {"gyro": {"bias": 2.5}}}, None),
    ({"sensors": {"encoder": {"noise_std": 0.1}}}, None),
    ({"sensors": {"encoder": {"rate_hz": 8.0}, "gyro": {"rate_hz": 8.0}}}, None),  # both held: exact repeats
]


@pytest.mark.parametrize(("changes", "controller"), HEALTHY)
def test_no_detector_flags_a_healthy_platform_that_the_scenario_declares(changes, controller):
    sc = load_scenario("paper_fig4")
    updates = {k: getattr(sc, k).model_copy(update={**v}) for k, v in changes.items() if k != "sensors"}
    if "sensors" in changes:
        s = sc.sensors
        updates["sensors"] = s.model_copy(
            update={n: getattr(s, n).model_copy(update=v) for n, v in changes["sensors"].items()}
        )
    case = sc.model_copy(update=updates)
    counts: dict[Cause, int] = {}
    simulate(case, build_controller(case, controller), on_guard=lambda g: counts.update(g.bad_by_cause))
    assert counts[Cause.FROZEN] == 0 and counts[Cause.SERVO] == 0, (changes, counts)


def test_a_freeze_that_never_ends_latches_though_its_detection_flickers():
    # Held, the command stops moving, so the both-frozen check has nothing to see, and the
    # law would be released to wind the servo to its limit: the freeze must latch instead.
    guard = InputGuard(build_controller(load_scenario("paper_fig4")), FailsafeConfig(hold_s=0.03))
    guard.rearm()
    for _ in range(300):
        guard.step((5.0, 0.0), (10.0, 0.0))  # both sensors frozen, the reference away
    assert guard.state is LossState.LATCHED and guard.u == pytest.approx(guard.trim)
    sc = load_scenario("paper_fig4", {"faults": [{"kind": "frozen", "start": 20.0}]})  # to the end
    states: list[LossState] = []
    trace = simulate(sc, build_controller(sc), on_guard=lambda g: states.append(g.state))
    assert states == [LossState.LATCHED]
    # Held 0.5 s under the paper's disturbance it drifts to 31 deg, then trim holds it; the
    # detection that flickered let it run to 769 deg.
    assert float(abs(trace["true_angle"]).max()) < 40.0, "the platform ran away on a frozen sensor"


def test_a_servo_its_platform_says_is_in_failsafe_is_not_judged_and_the_law_waits():
    # The platform armed 2 s after the controller: its servo held at trim (its failsafe), its
    # status saying so, the sensors at rest while the law commands away from trim. Then the
    # servo follows. (Judged through those 2 s, the servo check latched at 0.5 s.)
    sc = load_scenario("paper_fig4")
    for released in (False, True):
        guard = InputGuard(build_controller(sc), FailsafeConfig())
        guard.rearm()
        trim = guard.trim
        log = []
        for k in range(300):
            armed = k >= 200
            feedback = guard.u if armed else trim  # once armed, the servo follows at once
            sample = (5.0 - DT * (k - 200), -1.0) if armed else (5.0, 0.0)  # and the platform turns
            guard.step(sample, (0.0, 0.0), feedback, released=released and not armed)
            log.append((guard.state, guard.last_event.cause if guard.last_event else None, guard.ctl.command))
        if not released:
            assert log[199][0] is LossState.LATCHED, "the check this test needs: judged, it latches"
            continue
        assert {(s, c) for s, c, _ in log[:200]} == {(LossState.HOLD, Cause.RELEASED)}
        assert {c for _, _, c in log[:200]} == {trim}, "the law held: it is not stepped while the servo follows nothing"
        assert log[-1][0] is LossState.OK and guard.bad_samples == 0
        assert log[-1][2] != trim, "stepped again once the servo follows"
