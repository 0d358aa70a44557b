"""Sensor and servo models."""

import numpy as np
import pytest

from hilrig.model.sensors import Sensor, SensorConfig
from hilrig.model.servo import Servo, ServoConfig


def test_sensor_quantises_biases_and_holds_between_samples():
    s = Sensor(SensorConfig(rate_hz=50.0, resolution=0.01, bias=0.1))
    assert s.read(0.0, 1.2345) == pytest.approx(1.33)
    assert s.read(0.01, 9.0) == pytest.approx(1.33), "held: next sample is due at 0.02 s"
    assert s.read(0.02, 2.0) == pytest.approx(2.1)


def test_sensor_noise_is_seeded_and_has_the_configured_spread():
    a, b = Sensor(SensorConfig(noise_std=0.2, seed=5)), Sensor(SensorConfig(noise_std=0.2, seed=5))
    xa = [a.read(k * 0.01, 0.0) for k in range(3000)]
    assert xa == [b.read(k * 0.01, 0.0) for k in range(3000)]
    assert np.std(xa) == pytest.approx(0.2, rel=0.1)


def test_servo_saturates_rate_limits_and_lags():
    sv = Servo(ServoConfig(limits=(-10, 10), rate_limit=50.0), initial=0.0)
    assert sv.move(100.0, 0.01) == pytest.approx(0.5)  # 50 deg/s for 10 ms
    for _ in range(100):
        sv.move(100.0, 0.01)
    assert sv.position == 10.0  # saturated at the mechanical limit
    lag = Servo(ServoConfig(time_constant=0.1), initial=0.0)
    lag.move(1.0, 0.1)
    assert lag.position == pytest.approx(1 - np.exp(-1.0))


def test_servo_delay_holds_commands_back_by_whole_samples():
    sv = Servo(ServoConfig(delay_samples=2), initial=3.0)
    assert [sv.command(u) for u in (1.0, 2.0, 4.0, 5.0)] == [3.0, 3.0, 1.0, 2.0]
