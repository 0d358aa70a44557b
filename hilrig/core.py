"""The one closed loop: read the platform, let the controller update, write the command.

`PlantLoop.step` is a sample period of the platform, as ros2_control's read → update →
write: it samples the sensors, hands them to a `CommandLink` and applies what comes
back. The link is the only thing that differs between the ways a loop runs:

- `InProcessLink` calls the controller directly (`hilrig sim`, campaigns);
- the plant emulator node's CAN link sends the Sensor frame and waits for the command
  (lockstep and real time, see hilrig.nodes.plant_emulator).

The clock is passed in too. A lockstep or offline loop is on simulated time, which
advances only when a step completes (as PX4's lockstep simulator); a real-time loop is
on the wall clock. So lockstep equals offline by construction: the same loop and the
same physics, with the frames' quantisation as the only difference.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from firmware_model import Controller
from firmware_model.failsafe import FailsafeConfig, InputGuard
from hilrig.model.emulator import PlantEmulator, SensorSample
from hilrig.model.reference import Reference
from hilrig.observe.trace import ControllerRow, PlantRow, ReferenceRow
from hilrig.safety import CommandWatchdog, WatchdogLatch

if TYPE_CHECKING:
    from hilrig.faults.inject import FrameFaultPair, PlatformFaults


class Clock(Protocol):
    def now(self) -> float: ...

    def wait_until(self, t: float) -> None: ...


class SimulatedClock:
    """Time that moves only when the loop says a step is done: lockstep and offline."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.k = 0

    def now(self) -> float:
        return self.k * self.dt

    def wait_until(self, t: float) -> None:
        self.k = max(self.k, round(t / self.dt))


class WallClock:
    """The host's monotonic clock; waits sleep, then spin the last 0.3 ms (timer slack is ~50 us)."""

    def now(self) -> float:
        return time.perf_counter()

    def wait_until(self, t: float) -> None:
        while True:
            remaining = t - time.perf_counter()
            if remaining <= 0.0:
                return
            if remaining > 0.0005:
                time.sleep(remaining - 0.0003)


@dataclass(frozen=True, slots=True)
class Reply:
    """What the controller answered to one sensor sample."""

    command: float | None  # None: no valid command for this step (late, lost, not armed)
    delay: float = 0.0  # when it landed, seconds after the sample: the servo holds the old one until then
    failsafe: bool = False  # the deadline policy puts the servo to failsafe for this period


class CommandLink(Protocol):
    def exchange(self, step: int, sample: SensorSample) -> Reply: ...


class PlantLoop:
    """One platform: its physics, its servo watchdog, and the rows of its share of the trace."""

    def __init__(
        self,
        emulator: PlantEmulator,
        link: CommandLink,
        watchdog: CommandWatchdog,
        failsafe_position: float,
        sink: Callable[[PlantRow], None],
        faults: PlatformFaults | None = None,
    ) -> None:
        self.emu = emulator
        self.link = link
        self.watchdog = watchdog
        self.failsafe_position = failsafe_position
        self.sink = sink
        self.faults = faults
        #: The platform step of the run's step 0, which fault schedules count from; None: not started.
        self.run_origin: int | None = 0
        self.held = emulator.servo.position  # the command the servo holds
        self.failsafe_steps = 0
        #: The first time in the run a loss of commands latched the failsafe.
        self.first_latch: WatchdogLatch | None = None

    def arm(self, now: float) -> None:
        """The run starts: the platform's watchdog is re-armed, and the servo follows commands."""
        self.watchdog.rearm(now)

    def step(self, k: int, now: float) -> PlantRow:
        s = self.emu.sample()  # read
        faults, origin = self.faults, self.run_origin
        if faults is not None and origin is not None:
            s = faults.sample(k - origin, s)
            faults.servo(k - origin)
        reply = self.link.exchange(k, s)  # update: the controller, in process or over CAN
        if reply.command is not None:
            self.watchdog.feed(now + reply.delay)
            self.held = reply.command
        latches = self.watchdog.latches
        failsafe = reply.failsafe or self.watchdog.expired(now + reply.delay)
        if self.watchdog.latches > latches and self.first_latch is None and origin is not None:
            t = now + reply.delay
            self.first_latch = WatchdogLatch(k - origin, t, self.watchdog.silence(t))
        applied = self.failsafe_position if failsafe else self.held
        self.failsafe_steps += failsafe
        self.emu.apply(applied, delay=reply.delay)  # write
        row = PlantRow(
            k,
            s.t,
            s.angle,
            s.rate,
            s.true_angle,
            s.true_rate,
            applied,
            s.servo_position,
            s.disturbance,
            float(failsafe),
        )
        self.sink(row)
        return row


class InProcessLink:
    """The controller called directly: the firmware with no bus between, in simulated time.

    The controller runs behind its input guard, as on its ECU. With frame faults, each
    step's Sensor and ServoCommand frames are encoded and put through them as a node
    would send them; a frame that does not arrive intact is a lost sample or command.
    (Over CAN a replayed frame whose old counter happens to look fresh is accepted; here
    every frame a fault touches is lost.)
    """

    def __init__(
        self,
        controller: Controller,
        reference: Reference,
        delay: float = 0.0,
        on_reference: Callable[[ReferenceRow], None] | None = None,
        on_controller: Callable[[ControllerRow], None] | None = None,
        guard: FailsafeConfig | None = None,
        frames: FrameFaultPair | None = None,
    ) -> None:
        self.ctl = controller
        self.guard = None if guard is None else InputGuard(controller, guard)
        if self.guard is not None:
            self.guard.rearm()
        self.ref = reference
        self.delay = delay
        self._angle, self._rate, self._command = (
            reference.angle.tolist(),
            reference.rate.tolist(),
            reference.command.tolist(),
        )
        self.on_reference = on_reference
        self.on_controller = on_controller
        self.frames = frames

    def exchange(self, step: int, sample: SensorSample) -> Reply:
        frames = self.frames
        got: tuple[float, float] | None = (sample.angle, sample.rate)
        if frames is not None and not frames.sensor_intact(step, sample):
            got = None
        ref = (self._angle[step + 1], self._rate[step + 1])
        if self.guard is not None:
            u = self.guard.step(got, ref, sample.servo_position)
        else:  # the bare law, as printed: what it does with every sample, bad ones included
            u = self.ctl.step(sample.angle, sample.rate, *ref) if got is not None else self.ctl.command
        if self.on_reference is not None:
            self.on_reference(ReferenceRow(step, self._command[step], self._angle[step], self._rate[step]))
        if self.on_controller is not None:
            self.on_controller(ControllerRow.from_terms(step, self.ctl.internals))
        if frames is not None and not frames.command_intact(step, u):
            return Reply(None, self.delay)
        return Reply(u, self.delay + (frames.command_delay(step) if frames is not None else 0.0))
