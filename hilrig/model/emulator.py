"""The plant emulator: yaw dynamics, disturbance, servo and sensors, one sample at a time.

The offline simulation and the CAN plant node both step this same object, which is
what lets a lockstep run over CAN match the offline run.
"""

from __future__ import annotations

from dataclasses import dataclass

from hilrig.model.disturbance import build_disturbance
from hilrig.model.dynamics import YawPlant
from hilrig.model.sensors import Sensor
from hilrig.model.servo import Servo
from hilrig.scenario import Scenario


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
        self._target = scenario.servo.initial
        self.time_origin = 0.0

    def reset(self) -> None:
        self.plant.reset()
        self.servo.reset()
        self.encoder.reset()
        self.gyro.reset()
        self._target = self.scenario.servo.initial

    @property
    def t(self) -> float:
        return self.plant.t

    def set_time_origin(self, t0: float) -> None:
        """Count the disturbance's time from *t0* (plant time), the start of a run.

        A platform that streams from power-up meets its scenario's disturbance on the
        run's clock, not its own: 10 s after the start, not 10 s after power-up.
        """
        self.time_origin = t0
        base = self._disturbance
        self.plant.set_disturbance(base if t0 == 0.0 else lambda t: base(t - t0))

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
            disturbance=self._disturbance(t - self.time_origin),
        )

    def apply(self, command: float, delay: float = 0.0) -> None:
        """Advance the plant one sample period, with *command* landing *delay* seconds into it.

        Until the command lands, the servo holds the previous one, as the platform's does:
        the period is integrated up to the arrival with the old target, then with the new.
        With no delay this is one segment, the same arithmetic as a zero-latency loop.
        """
        delay = min(max(delay, 0.0), self.dt)
        if delay > 0.0:
            self._advance(self._target, delay, substeps=1)
        self._target = self.servo.command(command)
        if delay < self.dt:
            self._advance(self._target, self.dt - delay, self._substeps)

    def _advance(self, target: float, dt: float, substeps: int) -> None:
        if self.servo.instant:
            self.plant.advance(dt, self.servo.move(target, dt), substeps=substeps)
            return
        h = dt / substeps
        for _ in range(substeps):
            self.plant.advance(h, self.servo.move(target, h), substeps=1)
