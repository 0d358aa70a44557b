"""A PID with derivative on the measured rate, output limits and anti-windup.

u = trim + kp e + I + kd (ref_rate - rate),  I += ki e Ts,
with conditional integration as anti-windup: while the output is saturated, I does not
grow further in the direction that drives it into the limit.
"""

from __future__ import annotations

from pydantic import Field

from firmware_model.controller import Controller, ControllerConfig


class PIDConfig(ControllerConfig):
    kp: float = Field(default=0.1, description="deg of command per deg of error")
    ki: float = Field(default=0.0, description="deg of command per deg s of error")
    kd: float = Field(default=0.0, description="deg of command per deg/s of rate error")


class PID(Controller):
    type_name = "pid"
    config_class = PIDConfig
    config: PIDConfig

    def _reset_state(self) -> None:
        self._i = 0.0
        self._internals.update(p_term=0.0, i_term=0.0, d_term=0.0)

    def _step(self, y: float, y_star: float, angle: float, rate: float, ref: float, ref_rate: float) -> float:
        c = self.config
        e = ref - angle
        p = c.kp * e
        d = c.kd * (ref_rate - rate)
        increment = c.ki * e * c.sample_time
        base = c.trim + p + d
        i = self._i + increment
        if (base + i > self._hi and increment > 0.0) or (base + i < self._lo and increment < 0.0):
            i = self._i
        self._i = i
        self._internals.update(p_term=p, i_term=i, d_term=d)
        return base + i
