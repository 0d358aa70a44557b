"""The guard's detectors with scripted inputs: the frozen sensor (firmware_model/frozen.py) and the servo that does
not follow (firmware_model/servo_check.py). Each bound as its docstring states it, and what neither may flag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_model.failsafe import Cause, FailsafeConfig, InputGuard, LossState
from firmware_model.frozen import FrozenConfig, FrozenSensorCheck
from firmware_model.servo_check import ServoCheckConfig, ServoFollowCheck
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


def test_a_gap_restarts_the_check_and_disabled_it_never_flags():
    check = FrozenSensorCheck(FrozenConfig(), DT)
    angles, rates = motion(30, 20.0)
    for a, r in zip(angles[:15], rates[:15], strict=True):
        check.update(float(a), float(r), 0.0)
    check.gap()
    assert not check.update(float(angles[29]), float(rates[29]), 0.0), "no window across a hole"
    off = FrozenSensorCheck(FrozenConfig(enabled=False), DT)
    assert first_flag(off, np.zeros(50), np.full(50, 50.0)) is None


def test_the_guard_holds_on_a_frozen_sample_latches_past_the_hold_and_says_why():
    sc = load_scenario("paper_fig4")
    guard = InputGuard(build_controller(sc), FailsafeConfig(hold_s=0.03))
    guard.rearm()
    angles, rates = motion(200, 20.0)
    angles[100:], rates[100:] = angles[100], rates[100]
    states = []
    for a, r in zip(angles, rates, strict=True):
        guard.step((float(a), float(r)), (10.0, 0.0))
        states.append(guard.state)
        if guard.state is LossState.HOLD:
            assert guard.last_event is not None and guard.last_event.cause is Cause.FROZEN
    first_hold = states.index(LossState.HOLD)
    assert 100 < first_hold <= 103 and states.index(LossState.LATCHED) == first_hold + 3, states[95:110]


def _servo_check(commands, feedback) -> int | None:
    check = ServoFollowCheck(ServoCheckConfig())
    for k, (u, p) in enumerate(zip(commands, feedback, strict=True)):
        if check.update(float(u), float(p)):
            return k
    return None


def test_a_servo_that_follows_with_its_delay_is_never_flagged():
    u = 9.0 + 3.0 * np.sin(np.arange(600) * DT * 2.0)
    for delay in range(6):  # up to response_periods behind
        assert _servo_check(u, np.concatenate([np.full(delay, u[0]), u[: len(u) - delay]])) is None, delay


@pytest.mark.parametrize(
    ("fault", "within"),
    [("stuck", 12), ("reversed", 4), ("saturated", 12), ("slowed", 12)],
)
def test_a_servo_that_does_not_follow_is_flagged_within_its_bound(fault, within):
    u = np.concatenate([np.full(100, 9.0), 9.0 + 0.2 * np.arange(1, 101)])  # the command ramps from step 100
    p = u.copy()
    if fault == "stuck":
        p[100:] = 9.0
    elif fault == "reversed":
        p[100:] = 2 * 8.0 - u[100:]  # reversed about 8 deg
    elif fault == "saturated":
        p = np.minimum(u, 9.0)  # its travel cut at 9 deg
    else:
        p[100:] = 9.0 + 0.02 * np.arange(1, 101)  # slewing a tenth as fast
    k = _servo_check(u, p)
    assert k is not None and 100 <= k <= 100 + within, k


def test_the_servo_check_waits_for_feedback_and_can_be_turned_off():
    u = np.linspace(0, 20, 100)
    check = ServoFollowCheck(ServoCheckConfig())
    assert not any(check.update(float(x), None) for x in u), "no feedback: nothing judged"
    off = ServoFollowCheck(ServoCheckConfig(enabled=False))
    assert not any(off.update(float(x), 0.0) for x in u)
