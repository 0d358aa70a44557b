"""A frozen or inconsistent yaw sensor, told from the two sensors together: pure, fixed-step.

The angle is the integral of the rate. Over the last W periods, the angle's change and the
rate's trapezoid integral agree within the sensors' noise; when the frames keep coming
with good E2E but their values stop changing, they do not:

- **consistency**: |Δangle − ∫rate| over W periods above `threshold_deg`, plus
  `skew_periods` · dt · max|rate| for sensors sampled apart in time. Both sensors frozen
  with the rate at r: the residual grows by dt·|r| a period, so it is detected after the
  first n periods with n > threshold / (dt·|r|) + skew_periods, if n ≤ W: at 100 Hz, with
  the defaults, once |r| > 2.3 deg/s (within 10 periods), within 4 at 10 deg/s and 2 at
  25 deg/s. One sensor stuck, or a step in one, shows the same way.
- **repeats**: both values exactly unchanged for `repeat_periods` samples while the
  command moved by `repeat_command_deg` or more: both frozen with the platform at rest,
  which the consistency cannot see (a real sensor of a platform that is pushed changes).

Up to `max_gap_periods` without a sample are integrated across (a lossy bus); hilrig.scenario
widens the threshold by what the scenario's sensors declare (resolution, noise, bias, rate).
Neither can see a bias that was there from the start, or noise within the threshold: those
stay undetectable with this sensor set (docs/faults.md). How a detection is held, released
and latched: decision 3 in docs/decisions.md.
"""

from __future__ import annotations

from collections import deque

from pydantic import Field

from firmware_model.config import StrictModel


class FrozenConfig(StrictModel):
    """The frozen-sensor check of the controller's input guard."""

    enabled: bool = True
    window_periods: int = Field(default=10, ge=2, le=1000, description="W: periods compared over")
    threshold_deg: float = Field(default=0.2, gt=0.0, description="largest |Δangle − ∫rate| over W periods, deg")
    skew_periods: float = Field(
        default=1.0, ge=0.0, description="how far apart the two sensors may be sampled, in periods"
    )
    max_gap_periods: int = Field(default=3, ge=0, le=1000, description="periods without a sample integrated across")
    repeat_periods: int = Field(default=10, ge=2, le=1000, description="exact repeats of both values that are frozen")
    repeat_command_deg: float = Field(
        default=0.5, gt=0.0, description="...while the command moved at least this much over them, deg"
    )


class FrozenSensorCheck:
    """Once a period, `update` with a good sample and the last command: True while frozen or inconsistent.

    A period without a usable sample is a `gap`: up to `max_gap_periods` running, the
    rate is integrated across it; a longer one restarts the check.
    """

    def __init__(self, config: FrozenConfig, dt: float) -> None:
        self.cfg = config
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        #: (period, angle, the rate's trapezoid integral so far, rate) of each sample in the window.
        self._window: deque[tuple[int, float, float, float]] = deque()
        self._command: deque[float] = deque(maxlen=self.cfg.repeat_periods + 1)
        self._k = 0
        self._missing = 0
        self._repeats = 0
        self._frozen_seen = False
        #: The last residual and what it was allowed, deg (0 until W periods are in): terms for telemetry.
        self.residual_deg = 0.0
        self.allowed_deg = 0.0

    def release(self) -> None:
        """The commands do not reach the platform (its servo in failsafe): they prove no repeat."""
        self._command.clear()

    def gap(self) -> None:
        self._k += 1
        self._missing += 1
        if self._missing > self.cfg.max_gap_periods:
            self.reset()

    def update(self, angle: float, rate: float, command: float) -> bool:
        c = self.cfg
        if not c.enabled:
            return False
        self._k += 1
        w = self._window
        if w:
            k0, a0, i0, r0 = w[-1]
            same = angle == a0 and rate == r0
            self._repeats = self._repeats + 1 if same else 0
            self._frozen_seen = self._frozen_seen and same  # frozen values stay frozen until they change
            total = i0 + 0.5 * (rate + r0) * (self._k - k0) * self.dt
        else:
            total = 0.0
        self._missing = 0
        w.append((self._k, angle, total, rate))
        while len(w) > 2 and self._k - w[1][0] >= c.window_periods:
            w.popleft()
        self._command.append(command)
        return self._inconsistent() or self._repeated()

    def _inconsistent(self) -> bool:
        w = self._window
        if self._k - w[0][0] < self.cfg.window_periods:
            return False
        (_, a0, i0, _), (_, a1, i1, _) = w[0], w[-1]
        self.residual_deg = (a1 - a0) - (i1 - i0)
        worst = max(abs(x[3]) for x in w)
        self.allowed_deg = self.cfg.threshold_deg + self.cfg.skew_periods * self.dt * worst
        return abs(self.residual_deg) > self.allowed_deg

    def _repeated(self) -> bool:
        c = self.cfg
        if self._frozen_seen:
            return True  # seen frozen, and not one value has changed since: the held command proves nothing
        if self._repeats < c.repeat_periods or len(self._command) <= c.repeat_periods:
            return False
        self._frozen_seen = abs(self._command[-1] - self._command[0]) >= c.repeat_command_deg
        return self._frozen_seen
