"""The plant emulator: yaw dynamics, disturbance, servo and sensors, one sample at a time.

The offline simulation and the CAN plant node both step this same object, which is
what lets a lockstep run over CAN match the offline run.
"""

from __future__ import annotations

from dataclasses import dataclass

from hilrig.disturbance import build_disturbance
from hilrig.plant import YawPlant
from hilrig.scenario import Scenario
from hilrig.sensors import Sensor
from hilrig.servo import Servo


@dataclass(frozen=True, slots=True)
class SensorSample:
    """What the sensors report at one instant, and the truth behind it."""

    t: float
    angle: float
    rate: float
    servo_position: float
    true_angle: float
    true_rate: float
    disturbance: float


class PlantEmulator:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.dt = scenario.sample_time
        self._disturbance = build_disturbance(scenario.disturbance)
        self.plant = YawPlant(scenario.plant, self._disturbance)
        self.servo = Servo(scenario.servo, scenario.servo.initial)
        self.encoder = Sensor(scenario.sensors.encoder)
        self.gyro = Sensor(scenario.sensors.gyro)
        self._substeps = scenario.plant.substeps

    def reset(self) -> None:
        self.plant.reset()
        self.servo.reset()
        self.encoder.reset()
        self.gyro.reset()

    @property
    def t(self) -> float:
        return self.plant.t

    def sample(self) -> SensorSample:
        p = self.plant
        t = p.t
        return SensorSample(
            t=t,
            angle=self.encoder.read(t, p.phi),
            rate=self.gyro.read(t, p.r),
            servo_position=self.servo.position,
            true_angle=p.phi,
            true_rate=p.r,
            disturbance=self._disturbance(t),
        )

    def apply(self, command: float) -> None:
        """Apply *command* for one sample period and advance the plant."""
        target = self.servo.command(command)
        cfg = self.servo.cfg
        if cfg.time_constant == 0.0 and cfg.rate_limit is None:
            self.plant.advance(self.dt, self.servo.move(target, self.dt))
            return
        h = self.dt / self._substeps
        for _ in range(self._substeps):
            self.plant.advance(h, self.servo.move(target, h), substeps=1)
