"""The freshest valid value of each sensor role of a binding, and a step's sample of them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from hilrig.protocol.binding import Binding, BoundSignal


@dataclass(frozen=True, slots=True)
class Sample:
    """The sensor values for one control step, or why there are none."""

    angle: float | None
    rate: float | None
    #: The roles with no value young enough: never heard, or older than their max_age_s.
    too_old: tuple[str, ...] = ()

    @property
    def usable(self) -> tuple[float, float] | None:
        if self.too_old or self.angle is None or self.rate is None:
            return None
        return (self.angle, self.rate)


class FreshValues:
    """The freshest valid value of each sensor role, and when it came.

    The controller feeds it every valid sensor frame; the trigger (a message, or its own
    timer) decides when a step runs, and the step takes what is here, each value within
    its age or none at all.
    """

    def __init__(self, binding: Binding) -> None:
        self.binding = binding
        self._by_message: dict[str, tuple[BoundSignal, ...]] = {}
        for s in binding.sensors:
            self._by_message[s.message.name] = (*self._by_message.get(s.message.name, ()), s)
        #: The messages that carry a sensor value: set once, as the control loop asks it of every frame.
        self.messages = frozenset(self._by_message)
        self._value: dict[str, float] = {}
        self._at: dict[str, float] = {}
        self.too_old = 0  # steps that had a value past its age

    def update(self, message: str, signals: Any, t: float) -> bool:
        """Take the values a valid frame of *message* carries, heard at *t*; whether it triggers a step."""
        for s in self._by_message.get(message, ()):
            self._value[s.role] = s.read(signals)
            self._at[s.role] = t
        trigger = self.binding.trigger
        return trigger is not None and trigger.name == message

    def sample(self, t: float) -> Sample:
        old = tuple(s.role for s in self.binding.sensors if t - self._at.get(s.role, -math.inf) > s.max_age_s)
        if old:
            self.too_old += 1
        return Sample(self._value.get("yaw_angle"), self._value.get("yaw_rate"), old)

    def oldest(self, t: float) -> float:
        """How long ago at *t* the stalest value a step needs came; 0 before any came.

        With the angle and the gyro in messages of their own, either one's silence leaves
        the step without a sample: a latch names the longer one, not the trigger's alone.
        """
        return max((t - self._at[s.role] for s in self.binding.sensors if s.role in self._at), default=0.0)

    def clear(self) -> None:
        self._value.clear()
        self._at.clear()
