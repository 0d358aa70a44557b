"""What the firmware does when its input goes bad: one rule for short and long losses.

`LossLatch` is the rule, shared by the controller (lost or bad sensor samples) and the
platform's servo watchdog (lost commands, hilrig.safety.CommandWatchdog):

- a loss no longer than the hold time is *held*: the last good value stays, and when the
  input comes back the loop carries on from it;
- a loss past the hold time *latches* the failsafe; only an explicit re-arm leaves it.

`InputGuard` wraps a controller with that rule, once per sample period:

- a valid, plausible sample runs the control law;
- a missing, stale, corrupt (the node tells it: no sample), implausible or frozen
  sample (firmware_model/frozen.py: the angle and the integrated rate disagree), or a
  servo whose feedback does not follow its commands (firmware_model/servo_check.py), holds
  the last good command, and the law is not stepped, so the adaptive state (PPD
  estimate, observer) is frozen and bad data cannot poison it;
- past the hold time the command ramps to trim at a bounded rate and stays there,
  latched, until `rearm`; a detection (frozen, servo) is held up to `detection_hold_s`.

Release after a held loss is bumpless: the law steps on from the held command, which
is its own last output, so the first command after release differs from the held one by
one ordinary step of the law (bounded by its rate limit where it has one).

Time here is the sample count times the period: fixed-step and deterministic, no clock.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from pydantic import Field

from firmware_model.config import StrictModel
from firmware_model.controller import Controller
from firmware_model.frozen import FrozenConfig, FrozenSensorCheck
from firmware_model.servo_check import ServoCheckConfig, ServoFollowCheck

#: Times equal on paper (30 ms after a sample, at a 10 ms step) are not split by float rounding.
EPS = 1e-9


class LossState(enum.IntEnum):
    """Values as in the DBC's ControllerTelemetry Guard signal."""

    OK = 0
    HOLD = 1  # a short loss: the last good value is held
    LATCHED = 2  # a loss past the hold time: failsafe until re-armed


class LossLatch:
    """Hold through a loss of up to *hold_s* seconds; latch the failsafe past it.

    It starts latched: an input that has never been seen is lost, and only `rearm` (with
    the time of re-arming, which counts as the last good input) releases it.
    """

    def __init__(self, hold_s: float) -> None:
        self.hold_s = hold_s
        self._last: float | None = None
        self.latched = True

    def rearm(self, t: float) -> None:
        self.latched = False
        self._last = t

    @property
    def last(self) -> float | None:
        """When the last good input came (or the re-arm); None before any."""
        return self._last

    def feed(self, t: float) -> LossState:
        """A good input at *t*: it resets the hold, unless the failsafe has latched.

        A loss is judged only where an input was due and missing (`state`); the gap between
        two good inputs is the period, which may be longer than the hold time (1 s samples
        with a 30 ms watchdog), and is no loss.
        """
        if self.latched:
            return LossState.LATCHED
        self._last = t
        return LossState.OK

    def state(self, t: float) -> LossState:
        """The state at *t* with no new input since the last one fed."""
        if self.latched:
            return LossState.LATCHED
        if self._last is None or t - self._last > self.hold_s + EPS:
            self.latched = True
            return LossState.LATCHED
        return LossState.OK if t == self._last else LossState.HOLD


class FailsafeConfig(StrictModel):
    """The controller's reaction to bad input. `hold_s` is the platform's watchdog time: one rule."""

    hold_s: float = Field(default=0.03, gt=0.0, description="longest loss held, s; past it the failsafe latches")
    ramp_rate_deg_s: float = Field(default=20.0, gt=0.0, description="ramp to trim once latched, deg/s")
    max_abs_angle_deg: float = Field(default=180.0, gt=0.0, description="a yaw angle beyond this is implausible")
    max_abs_rate_deg_s: float = Field(default=300.0, gt=0.0, description="a yaw rate beyond this is implausible")
    detection_hold_s: float = Field(
        default=0.5, gt=0.0, description="longest a frozen sensor or a servo off its model is held, s; past it, latch"
    )
    detection_clear_periods: int = Field(
        default=20, ge=1, description="clean periods running that end a detection: one that flickers keeps its time"
    )
    frozen: FrozenConfig = Field(default_factory=FrozenConfig, description="the two yaw sensors checked together")
    servo: ServoCheckConfig = Field(default_factory=ServoCheckConfig, description="the servo's feedback checked")


class Cause(enum.Enum):
    MISSING = "missing"  # no usable sample this period: lost, stale or corrupt frame
    IMPLAUSIBLE = "implausible"  # a sample outside the plausible range, or not finite
    FROZEN = "frozen"  # the angle and the integrated rate disagree, or both stopped as the command moved
    SERVO = "servo"  # the servo's feedback does not follow its commands (firmware_model/servo_check.py)
    RELEASED = "released"  # the platform says its servo is in failsafe: no command moves it, the law waits


@dataclass(frozen=True, slots=True)
class GuardEvent:
    """A change of the guard's state, at sample *step* (the guard's own count from arming)."""

    step: int
    state: LossState
    cause: Cause | None  # what made the sample bad; None on recovery
    command: float  # the command sent at this step
    held: float  # the command held before it (its step from the held one is the release bump)


class InputGuard:
    """The controller with the loss rule around it: `step` once per period, sample or not."""

    def __init__(self, controller: Controller, config: FailsafeConfig, trim: float | None = None) -> None:
        self.ctl = controller
        self.cfg = config
        self.dt = controller.sample_time
        self.trim = controller.config.trim if trim is None else trim
        self.latch = LossLatch(config.hold_s)
        self.frozen = FrozenSensorCheck(config.frozen, self.dt)
        self.servo = ServoFollowCheck(config.servo, self.dt)
        self._suspect_since: float | None = None  # when a detection began, its hold's start
        self._clean = 0  # good samples running since the last detection
        #: Its state changes so far, and the last of them: a register the caller reads after
        #: a step, not a list that grows with a long, bad run (the node keeps its own, capped).
        self.changes = 0
        self.last_event: GuardEvent | None = None
        self.state = LossState.LATCHED
        self.bad_samples = 0
        self.bad_by_cause: dict[Cause, int] = dict.fromkeys(Cause, 0)
        self._k = 0
        self.u = self.trim

    def rearm(self) -> None:
        """Armed (again): the law starts afresh from trim."""
        self.ctl.reset()
        self._k = 0
        self.u = self.ctl.command
        self.latch.rearm(0.0)
        self.frozen.reset()
        self.servo.reset()
        self._suspect_since = None
        self._clean = 0
        self.state = LossState.OK

    def plausible(self, angle: float, rate: float) -> bool:
        c = self.cfg
        return (
            math.isfinite(angle)
            and math.isfinite(rate)
            and abs(angle) <= c.max_abs_angle_deg
            and abs(rate) <= c.max_abs_rate_deg_s
        )

    def _loss(self, t: float, cause: Cause | None) -> LossState:
        """The loss rule: a good sample feeds it (and ends a detection's hold); a missing or bad one is a loss."""
        if cause is None:
            self._clean += 1
            if self._clean >= self.cfg.detection_clear_periods:
                self._suspect_since = None  # a detection that has cleared for good
        return self.latch.feed(t) if cause is None else self.latch.state(t)

    def _detected(self, t: float) -> LossState:
        """A sample that came but disagrees (frozen, or the servo off its model): held, the law
        frozen, and released once it agrees again. Past `detection_hold_s` from its start, latched:
        a detection ends only after `detection_clear_periods` clean, so one that flickers (the law
        released, the command moving, the freeze seen again) keeps counting its time."""
        state = self.latch.feed(t)  # it came: no loss of input
        self._clean = 0
        if state is LossState.LATCHED:
            return state
        if self._suspect_since is None:
            self._suspect_since = t
        if t - self._suspect_since > self.cfg.detection_hold_s + EPS:
            self.latch.latched = True
            return LossState.LATCHED
        return LossState.HOLD

    def step(
        self,
        sample: tuple[float, float] | None,
        ref: tuple[float, float],
        feedback: float | None = None,
        released: bool = False,
    ) -> float:
        """One period: *sample* is (angle, rate), or None when no usable frame came; *feedback*
        the servo's position, where there is one (None: not checked this period). *released*:
        the platform says its servo is in failsafe, so commands do not move it. The law is held
        (it would learn from a plant that does not answer), a loss still counts, and neither
        the servo's following nor a frozen sensor's repeats can be judged: both start afresh
        (decision 4 in docs/decisions.md)."""
        self._k += 1
        if released:
            self.servo.reset()
            self.frozen.release()
        servo_fault = False if released else self.servo.update(self.u, feedback)
        t = self._k * self.dt
        cause: Cause | None = None
        if sample is None:
            cause = Cause.MISSING
        elif not self.plausible(*sample):
            cause = Cause.IMPLAUSIBLE
        elif self.frozen.update(sample[0], sample[1], self.u):
            cause = Cause.FROZEN
        elif servo_fault:
            cause = Cause.SERVO
        elif released:
            cause = Cause.RELEASED
        if cause in (Cause.MISSING, Cause.IMPLAUSIBLE):
            self.frozen.gap()
        if cause is Cause.RELEASED:
            state = self.latch.feed(t)  # a sample came: no loss; nor a clean one, that ends a detection
            state = LossState.HOLD if state is LossState.OK else state
        else:
            state = self._detected(t) if cause in (Cause.FROZEN, Cause.SERVO) else self._loss(t, cause)
        held = self.u
        if state is LossState.OK:
            assert sample is not None
            u = self.ctl.step(sample[0], sample[1], ref[0], ref[1])
        elif state is LossState.HOLD:
            u = held  # the law is not stepped: its state is frozen
        else:
            step = self.cfg.ramp_rate_deg_s * self.dt
            u = min(max(self.trim, held - step), held + step)
        if cause is not None and cause is not Cause.RELEASED:
            self.bad_samples += 1
            self.bad_by_cause[cause] += 1
        if state is not self.state:
            self.last_event = GuardEvent(self._k, state, cause, u, held)
            self.changes += 1
            self.state = state
        self.u = u
        return u
