"""The reference of each step as the controller keeps it: by step, or the freshest (ReferenceBook)."""

from __future__ import annotations

import math

from hilrig.protocol.steps import wrap


class ReferenceBook:
    """The reference of each step, as the conductor sends it: by step, or else the freshest.

    Keyed (its message carries the run step, as hilrig's Reference does): the conductor
    sends it ahead, at most 64 steps, so no two pending references share the 8-bit key; a
    step whose own has not come takes the freshest, and is counted. Unkeyed (a rig's
    message with no step): every step takes the freshest; one older than *max_age_s* is
    still held, as a setpoint stays where it was set, and is counted as stale.
    """

    def __init__(self, keyed: bool = True, max_age_s: float = math.inf) -> None:
        self.keyed = keyed
        self.max_age_s = max_age_s
        self._by_step: dict[int, tuple[float, float]] = {}
        self.freshest: tuple[float, float] | None = None
        self._freshest_at = -math.inf
        self.missing = 0  # keyed: steps answered with the freshest reference, not their own
        self.stale = 0  # unkeyed: steps that took a reference older than its max age

    def add(self, step: int | None, angle: float, rate: float, t: float) -> None:
        """A reference heard at *t*: for run step *step* (mod 256), or, unkeyed, the freshest."""
        self.freshest, self._freshest_at = (angle, rate), t
        if self.keyed and step is not None:
            self._by_step[wrap(step)] = self.freshest

    def for_step(self, step: int, t: float) -> tuple[float, float] | None:
        if not self.keyed:
            if self.freshest is not None and t - self._freshest_at > self.max_age_s:
                self.stale += 1
            return self.freshest
        ref = self._by_step.pop(wrap(step), None)
        if ref is None:
            self.missing += 1
            return self.freshest
        return ref

    def has(self, step: int) -> bool:
        return wrap(step) in self._by_step if self.keyed else self.freshest is not None

    def clear(self) -> None:
        self._by_step.clear()
        self.freshest = None
