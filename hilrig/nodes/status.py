"""The platform's failsafe status as the conductor hears it: the binding's servo_status, judged per frame."""

from __future__ import annotations

from hilrig.bus import FrameKey
from hilrig.protocol import Frame
from hilrig.protocol.binding import Binding, frame_key
from hilrig.protocol.e2e import E2EStatus
from hilrig.safety import StatusWatch
from hilrig.verdict.reports import PlatformStatus


class StatusReader:
    """The binding's servo_status (None: it names none), heard frame by frame into a StatusWatch.

    A frame counts while its CRC holds, its counter frozen or not: a platform whose counter
    stops as it fails must not hide its failsafe.
    """

    def __init__(self, binding: Binding, silent_s: float, dt: float) -> None:
        self.status = binding.servo_status
        # Silent for longer than the platform's own silence bound, and than 3 of its periods and steps.
        period = self.status.message.period_s if self.status is not None else 0.0
        self.watch = StatusWatch(max(silent_s, 3 * period, 3 * dt))
        others = {binding.stream.name, binding.yaw_angle.message.name, binding.servo_command.message.name}
        #: The message to pass to the node even when its E2E fails (not one the loop paces on).
        self.pass_invalid = (
            frozenset({self.status.message.name})
            if self.status is not None and self.status.message.name not in others
            else frozenset()
        )

    @property
    def key(self) -> FrameKey | None:
        return frame_key(self.status.message) if self.status is not None else None

    def heard(self, f: Frame, t_run: float) -> None:
        """A frame, at run time *t_run*: its failsafe, if it is the status message and its CRC holds."""
        if self.status is not None and f.name == self.status.message.name and f.status is not E2EStatus.WRONGCRC:
            self.watch.heard(t_run, self.status.in_failsafe(f.signals))

    def report(self, t_end: float) -> PlatformStatus:
        """What it heard, the run having ended at *t_end*."""
        if self.status is None:
            return PlatformStatus()
        w = self.watch
        w.end(t_end)
        return PlatformStatus(
            message=self.status.message.name, frames=w.frames, failsafe_spans=w.spans, silent_spans=w.silences
        )
