"""What the platform's own frames say of its servo: where it is, and whether it is in failsafe.

The controller's guard checks that the servo follows its commands (firmware_model/servo_check.py)
on the feedback's position, and does not judge it while the platform says it is in failsafe
(docs/decisions.md, decision 4).
"""

from __future__ import annotations

from collections.abc import Callable

from hilrig.protocol.binding import DEFAULT_AGE_PERIODS, Binding, BoundMessage, BoundSignal, BoundStatus
from hilrig.protocol.codec import Frame


class ServoWatch:
    """The binding's servo feedback and failsafe status, as last heard; either may be absent."""

    def __init__(self, binding: Binding) -> None:
        self.feedback: BoundSignal | None = binding.servo_feedback
        self.status: BoundStatus | None = binding.servo_status
        self._position: tuple[float, float] | None = None  # its value, and when it was heard
        self._failsafe_said: float | None = None  # when the status last said failsafe

    @property
    def messages(self) -> tuple[BoundMessage, ...]:
        """The messages it reads."""
        return tuple(r.message for r in (self.feedback, self.status) if r is not None)

    def hear(self, f: Frame, now: Callable[[], float]) -> None:
        """A decoded frame, heard now: a feedback or status frame whose E2E holds is kept (the clock read only then)."""
        if not f.status.valid:
            return
        if (fb := self.feedback) is not None and f.name == fb.message.name:
            self._position = (fb.read(f.signals), now())
        if (st := self.status) is not None and f.name == st.message.name:
            self._failsafe_said = now() if st.in_failsafe(f.signals) else None

    def position(self, t: float) -> float | None:
        """The servo's position at *t*, if its feedback is within its age."""
        fb, last = self.feedback, self._position
        if fb is None or last is None:
            return None
        value, at = last
        return value if t - at <= fb.max_age_s else None

    def released(self, t: float) -> bool:
        """Whether the status said failsafe within 2.5 of its periods of *t*: the servo follows no command."""
        st, said = self.status, self._failsafe_said
        return st is not None and said is not None and t - said <= DEFAULT_AGE_PERIODS * st.message.period_s
