"""The controller node: the firmware on its ECU, between the platform and the conductor.

It reads the sensors and the reference and sends commands, nothing else. It answers each
valid Sensor frame of step k with the ServoCommand of step k, using the reference for
run step j+1 (j = k less the platform step START named as run step 0): the one the
conductor sent ahead for that step when there is one, otherwise the freshest valid
reference (before START in real time, or when one was lost). It runs its own arming
state machine (hilrig.safety.Arming): it commands nothing until it is armed by the
conductor's RunControl ARM or an operator's OperatorControl ARM, and an EmergencyStop
latches it. It stops on the conductor's STOP.

**Dry run** (`--dry-run`): it listens to the real sensors and computes every command, and
sends each as a DryRunCommand frame, an ID no servo listens to, never as a ServoCommand.
The frame log and the monitor show what it would have done; the platform's own watchdog
holds its servo in failsafe, as with no controller at all.
"""

from __future__ import annotations

import contextlib
import enum
import math
import time
from collections.abc import Collection
from pathlib import Path
from typing import Any, TypeVar

import can

from firmware_model import Controller
from firmware_model.failsafe import InputGuard, LossState
from hilrig.bus import BusConfig, FrameKey
from hilrig.errors import EXIT_ESTOP, EXIT_OK, EXIT_PEER_LOST, PeerLostError
from hilrig.faults.inject import DelayFaults, FaultBook, FrameFaults, OverrunFaults
from hilrig.faults.spec import Owner
from hilrig.nodes.bounded import keep
from hilrig.nodes.common import (
    Heartbeat,
    HeartbeatState,
    ReportingNode,
    bus_lost,
    now,
    pinned_cpu,
    realtime_setup,
    run_node,
)
from hilrig.nodes.operator import REPEATS as ESTOP_REPEATS
from hilrig.nodes.port import Port
from hilrig.nodes.process import Interrupted
from hilrig.nodes.references import ReferenceBook
from hilrig.nodes.responses import MAX_QUEUED_S, clock_offset, host_time
from hilrig.nodes.runqueue import Mark, RunQueue, own_processes, sched_other
from hilrig.observe.trace import SHARE_FILES, ControllerRow, ShareWriter
from hilrig.protocol import Codec, Frame
from hilrig.protocol.binding import Binding, frame_key, hilrig_binding
from hilrig.protocol.e2e import E2EStatus
from hilrig.protocol.fresh import FreshValues
from hilrig.protocol.servo_watch import ServoWatch
from hilrig.protocol.steps import RunStart, StepClock, StreamSteps, after, ahead, newer
from hilrig.protocol.vocabulary import (
    EmergencyStopSource,
    MessageId,
    OperatorControlCommand,
    RunControlCommand,
    RunControlMode,
)
from hilrig.safety import Arming, ArmState, ArmSwitch, SilenceWatch, SwitchAction, missed
from hilrig.scenario import ARMED_MARGIN_S, Scenario
from hilrig.verdict.evidence import event_file
from hilrig.verdict.reports import (
    MISSES,
    SLOW_SHARE,
    STEPS,
    ControllerReport,
    DeadlineMiss,
    GuardChange,
    Outcome,
    Stats,
    StepTiming,
)

FLAG_BITS = (("rate_limited", 1), ("saturated", 2), ("ppd_reset", 4), ("input_fault", 8))
#: The modes an ARM may name: NONE arms nothing.
ARM_MODES = (RunControlMode.LOCKSTEP, RunControlMode.REALTIME)
#: How often, at least, it checks its inputs' silences while frames keep coming.
LOSS_CHECK_S = 0.002
#: How often it looks for processes of its own (hilrig.nodes.runqueue.own_processes).
CHILD_CHECK_S = 0.1
#: Who armed it, in its arming log, when the rig's own switch did.
SWITCH = "rig's arm switch"
#: What it listens to besides the binding's sensor and reference messages and the E-stop (where the binding puts it).
LISTENS = (
    MessageId.LockstepSkip,
    MessageId.FaultSchedule,
    MessageId.RunControl,
    MessageId.OperatorControl,
)


_E = TypeVar("_E", bound=enum.IntEnum)


def _member(kind: type[_E], raw: int) -> _E | None:
    """*raw* as a member of *kind*, or None: a frame may carry a value its DBC's table does not have."""
    try:
        return kind(raw)
    except ValueError:
        return None


def _finite(x: Any, default: float = 0.0) -> float:
    v = float(x)
    return v if math.isfinite(v) else default


class ControllerNode(ReportingNode[ControllerReport]):
    def __init__(
        self,
        scenario: Scenario,
        controller: Controller,
        bus_cfg: BusConfig,
        out: Path | None,
        slow_s: float = 0.0,
        dry_run: bool = False,
        binding: Binding | None = None,
    ) -> None:
        self.sc = scenario
        #: Which frames carry its sensors and its command (hilrig's own DBC unless told).
        self.binding = b = binding or hilrig_binding()
        self.fresh = FreshValues(b)
        self.servo = ServoWatch(b)  # its feedback and failsafe status, for the guard's servo check
        trigger = b.stream
        self.trigger = trigger.name
        #: `trigger: timer`: steps run on its own clock, with the freshest values; the stream's
        #: frames (the angle's) only say which platform step is the freshest.
        self.timer = b.timer
        self._freshest: int | None = None  # timer: the 8-bit step of the freshest stream frame
        self.stream = StreamSteps(trigger.step)
        self.start = RunStart(self.stream.counted)
        self.ctl = controller
        self.out = out
        self.slow_s = slow_s
        #: Commands go out as DryRunCommand, never as ServoCommand.
        self.command_message = "DryRunCommand" if dry_run else b.servo_command.message.name
        self.codec = Codec(binding=b)
        self.report = ControllerReport(controller=controller.type_name, outcome=Outcome.RUNNING)
        # Every slow step and timer miss: the verdict's evidence (hilrig.verdict.evidence). Made at
        # the first: the mode comes with the run.
        self.slow_file = event_file(out, "controller", STEPS, lazy=True)
        self.misses_file = event_file(out, "controller", MISSES, lazy=True)
        self.arming = Arming()
        self.guard = InputGuard(controller, scenario.guard)
        #: This thread's run-queue wait: the host's evidence for a slow step (docs/verdict.md).
        self.runq = RunQueue()
        self._children_checked = self._losses_checked = -math.inf
        self._loss_check_s = min(LOSS_CHECK_S, 0.5 * scenario.sample_time)
        #: The CPU its loop is pinned to in real time (before it is pinned: then it sees one CPU).
        self.cpu = pinned_cpu(1) if scenario.timing.pin_cpus else None
        self.faults = FaultBook(Owner.CONTROLLER, scenario.faults)
        self.frame_faults = FrameFaults(self.faults, self.codec)
        self.delays = DelayFaults(self.faults, "ServoCommand")
        self.overruns = OverrunFaults(self.faults)
        self.run_steps = StepClock()  # the sensor stream's steps, unwrapped
        self.run_origin = 0  # the platform step of the run's step 0 (real time: from START)
        ref = b.reference
        #: The reference's message; a rig's own with no step gives its freshest value.
        self.reference = ref.message.name
        self.refs = ReferenceBook(keyed=ref.message.step is not None, max_age_s=ref.max_age_s)
        self.mode = RunControlMode.NONE
        self.compute, self.interval = Stats(), Stats()
        self.clock_offset = clock_offset()  # frames' receive timestamps onto the host's monotonic clock
        self.trace = ShareWriter(out / SHARE_FILES[ControllerRow], ControllerRow) if out is not None else None
        # A large receive buffer: a babbling node on udp_multicast overflowed the default one.
        listens: list[int | FrameKey] = [
            *LISTENS,
            b.estop_key,
            frame_key(ref.message),
            *(frame_key(b.messages[m]) for m in self.fresh.messages),
            *((frame_key(b.arm.message),) if b.arm is not None else ()),
            *(frame_key(m) for m in self.servo.messages),
        ]
        #: The rig's arm switch, where the binding names one: a permit to arm, and an arming by hand.
        self.switch = ArmSwitch(b.arm.max_age_s) if b.arm is not None else None
        self.port = Port(bus_cfg, self.codec, listens, large_buffer=True, probe=self.runq)
        self.report.frames, self.report.sent = self.port.health, self.port.sent
        self.hb = Heartbeat(self.port, "ControllerHeartbeat", scenario.timing.heartbeat_s)
        self.plant = SilenceWatch(scenario.timing.lockstep_timeout_s)
        #: Lockstep: the steps the conductor armed for, and a sensor frame waiting for its reference.
        self.steps_armed: int | None = None
        #: Real time: armed this long at most (Scenario.armed_limit_s); the conductor's ARM sets it for its run.
        self.max_armed_s = scenario.max_armed_s
        #: Real time, a conductor's run: the run step at which it disarms instead (Scenario.armed_limit_steps).
        self.run_limit: int | None = None
        self.sensors = 0
        self._pending: tuple[int, tuple[float, float] | None] | None = None
        self._pending_at = 0.0
        self._last_step: int | None = None  # the 8-bit step of the last sample period taken
        #: Real time: when the next sensor frame is expected (None until the first one).
        self._expected: float | None = None
        #: Real time: the step the timer last ran with no frame, until that frame comes (if it does).
        self._timed_out: int | None = None
        self._doubted: int | None = None  # the step of a frame that came too early for it (_gap)
        #: Real time: the silence, ms, at which a loss of sensor frames latched the failsafe.
        self.plant_lost_at: float | None = None
        #: When its last command went out (host clock): a late sample is superseded only within a period of it.
        self._commanded_at: float | None = None

    def close(self) -> None:
        self.hb.stop()
        self.port.shutdown()
        self.runq.close()
        if self.trace is not None:
            self.trace.close()
        for f in (self.slow_file, self.misses_file):
            if f is not None:
                f.close()
        r = self.report
        r.compute_us, r.sensor_interval_us = self.compute.summary(1e6), self.interval.summary(1e6)
        r.slow_steps = self.slow_file.count if self.slow_file is not None else 0
        r.own_processes = r.own_processes or own_processes()
        r.missing_reference, r.stale_reference = self.refs.missing, self.refs.stale
        r.arming = list(self.arming.events)
        r.bad_samples = self.guard.bad_samples
        r.faults = list(self.faults.injected.values())
        if self.out is not None:
            r.write(self.out / "controller.json")

    def run(self) -> int:
        try:
            return self._loop()
        except Interrupted as exc:
            # The operator's Ctrl-C on an armed controller is an emergency stop: the servo
            # goes to failsafe now, on every node that hears it, not a watchdog time later.
            # A supervisor's SIGTERM is an orderly stop, not an emergency.
            if exc.args and exc.args[0] == "SIGINT" and self.arming.armed:
                self.arming.estop(now(), "operator (Ctrl-C)")
                for _ in range(ESTOP_REPEATS):
                    self.port.send("EmergencyStop", {"Source": EmergencyStopSource.CONTROLLER, "Reason": 0})
                print("hilrig controller: Ctrl-C while armed: emergency stop sent", flush=True)
            raise
        except can.CanError as exc:
            # A bus error or an adapter unplugged: the safe state of an emergency stop. The
            # servo is out of this node's reach now; the platform's own watchdog takes it to
            # failsafe, and the controller latches disarmed until someone re-arms it by hand.
            self.arming.estop(now(), "bus failure")
            self.hb.state = HeartbeatState.STOPPED
            self.outcome = Outcome.BUS_LOST
            with contextlib.suppress(can.CanError):  # what the bus may carry yet, it is told
                self.port.send("EmergencyStop", {"Source": EmergencyStopSource.CONTROLLER, "Reason": 0})
            raise bus_lost("controller", exc) from None

    def _loop(self) -> int:
        tm = self.sc.timing
        start = now()
        self.report.scheduling = realtime_setup()
        while True:
            t = now()
            self.hb.poll(t)
            if t >= self._children_checked + CHILD_CHECK_S and not self.report.own_processes:
                self._children_checked = t
                self.report.own_processes = own_processes()
            if self._armed_too_long(t):
                self._time_up(f"max run time ({self.max_armed_s:g} s armed)")
            timeout = min(tm.heartbeat_s, self.plant.timeout / 12)
            expected = self._expected
            if self.mode == RunControlMode.REALTIME and expected is not None:
                # Sleep until shortly before the next sensor frame is due, then poll for it;
                # half a period after it was due, the period is taken with no sample. On its
                # own timer, the step is due at the tick.
                due = expected if self.timer else expected + 0.5 * self.sc.sample_time
                if self.timer and self.arming.armed and t >= due:
                    self._tick(t)
                    continue
                to_spin = expected - tm.spin_s - t
                if to_spin > 0:
                    timeout = min(timeout, to_spin)
                else:
                    # Its own tick is woken by no frame: it is polled for, as a sleep to it woke
                    # about 1.4 ms late here (the tick's deadline misses, 20 s at 100 Hz: 24).
                    timeout = 0.0 if self.timer else min(timeout, max(due - t, 0.0))
            f = self.port.recv(timeout)
            t = now()
            inputs = self.fresh.messages
            since = t - self._losses_checked
            input_waits = f.name in inputs or self.port.waiting(inputs) if f is not None else False
            if f is None or (since >= self._loss_check_s and not input_waits):
                # When nothing usable came, and while frames keep coming (a flood of bad CRCs on
                # the sensor's ID, a stream on another): not while a sensor frame waits unread,
                # for after a stall of this process the frames queued meanwhile are read first.
                self._losses_checked = t
                self._check_losses(t, expected, start)
            if f is None:
                continue
            code = self.handle(f)
            if code is not None:
                return code

    def _check_losses(self, t: float, expected: float | None, start: float) -> None:
        """The silences the controller acts on: the arm switch's, a period with no sample, the plant's."""
        tm = self.sc.timing
        if self.switch is not None:
            self._switch_silent(t)
        if self.mode == RunControlMode.REALTIME:
            due = expected is not None and t >= expected + 0.5 * self.sc.sample_time
            # Given up on only if it is not in the socket now: this process may have been stopped
            # between the read that found nothing and here, while the frame came.
            if not self.timer and self.arming.armed and due and not self.port.ready(self.fresh.messages):
                self._missed_realtime(t)
        elif self.arming.armed and self._expects_sensors() and self.plant.lost(t):
            self.outcome = Outcome.PLANT_LOST
            raise PeerLostError(f"plant lost: no sensor frame for {self.plant.silence(t) * 1000:.0f} ms")
        if self.arming.armed and self.plant.last is None and t - start > tm.startup_timeout_s:
            self.outcome = Outcome.PLANT_LOST
            raise PeerLostError("armed, but no sensor frame arrived")

    def _newer(self, raw: int) -> bool:
        """Whether platform step *raw* comes after the last sample taken (mod 256)."""
        return newer(raw, self._last_step)

    def _from_the_past(self, f: Frame) -> bool:
        """Whether a frame the E2E check put out of sequence carries an older step than the last taken.

        Its CRC held, so its step can be read; a stream with no step of its own cannot tell.
        """
        step = self.stream.signal
        return f.status is E2EStatus.WRONGSEQUENCE and step is not None and not self._newer(int(f.signals[step]))

    def handle(self, f: Frame) -> int | None:
        """Act on one valid frame; an exit code when it ends the node."""
        name = f.name
        self.servo.hear(f, now)
        if name in self.fresh.messages:
            if f.status.valid:
                t_read = now()
                arrived = host_time(f, self.clock_offset, t_read)
                # Its step is timed from its arrival however long it sat queued (a law blocked for
                # seconds): from its read only where the stamp is not the host's, and then recorded.
                came = host_time(f, self.clock_offset, t_read, max_age_s=MAX_QUEUED_S)
                mark = self.port.mark_before(came)
                if not self.fresh.update(name, f.signals, arrived):
                    if self.timer and name == self.trigger:
                        self._stream_frame(f, arrived)
                    return None  # a value for the next step, not a step
                renumbering = self.start.renumbering
                raw = self.stream.next_raw(f.signals, f.lost, self.start)
                if renumbering and self._last_step is not None:
                    self._last_step = after(raw, -1)  # the count goes on from the conductor's number
            if not f.status.valid:
                # Lockstep only (pass_invalid): a frame came but fails E2E, such as the first
                # one after a long loss. Its data, Step included, is not trusted: the step is
                # the next one, run with no sample. A repeated counter is a copy of a frame
                # already taken (or one the platform said it broke): nothing to run.
                if self._from_the_past(f):
                    # Out of sequence, with a step not newer than the last one taken: a frame
                    # that was reordered or held up, not the next one. Stale; no step to run.
                    self.port.health.stale += 1
                elif self.arming.armed and self._last_step is not None and f.status is not E2EStatus.REPEATED:
                    self._missed(after(self._last_step))
            elif self.arming.armed:
                last = self._last_step
                if last is not None and not self._newer(raw):
                    # Not newer than the sample last taken: a replayed or delayed frame.
                    # E2E alone passes a replayed run of consecutive counters; the step does not.
                    self.port.health.stale += 1
                    if self.mode == RunControlMode.LOCKSTEP:
                        self._missed(after(last))
                    elif raw == self._timed_out:
                        self._late(arrived)
                    return None
                if self.mode == RunControlMode.REALTIME and last is not None and not self._gap(last, raw, t_read, came):
                    return None
                self.sensors += 1  # then the freshest valid values, each within its age, or none
                values = self.fresh.sample(arrived).usable
                send = not self._superseded(arrived, t_read)
                self.sample(raw, values, send=send, arrived=came, mark=mark, unstamped=came == t_read)
        elif name == "LockstepSkip":
            # Lockstep: the platform broke its Sensor frame of this step on purpose (a fault);
            # the step is run as one with no sample, as a real-time ECU's timer would.
            if self.arming.armed and int(f["Skipped"]) == MessageId.Sensor & 0xFF:
                self._missed(int(f["Step"]))
        elif name == "FaultSchedule":
            steps = int(f["Steps"])
            self.faults.schedule(int(f["Index"]), int(f["FirstStep"]), steps or None)
        elif name == self.reference:
            key = self.binding.reference.message.step
            step = int(f[key]) if key is not None else None
            self.refs.add(step, *self.binding.read_reference(f.signals), now())
            pending = self._pending
            if pending is not None and step is not None and after(pending[0]) == step:
                self._pending = None
                self.step(*pending, received=self._pending_at)
        elif name == "RunControl":
            cmd = self._known(f, RunControlCommand, "Command")
            if cmd == RunControlCommand.ARM:
                if (mode := self._known(f, RunControlMode, "Mode", ARM_MODES)) is None:
                    return None
                self.arm("conductor", mode)
                self.steps_armed = int(f["Arg"]) if self.mode == RunControlMode.LOCKSTEP else None
                # The run's own length (a --duration past the scenario's), not the scenario's.
                self.max_armed_s = self.sc.armed_limit_s(int(f["Arg"]))
                realtime = self.mode == RunControlMode.REALTIME
                self.run_limit = self.sc.armed_limit_steps(int(f["Arg"])) if realtime else None
            elif cmd == RunControlCommand.START and self.mode == RunControlMode.REALTIME:
                # The platform step of the run's step 0 (mod 256): placed on this node's count
                # at its next step, when that count is surely running.
                self.start.started(int(f["Arg"]))
            elif cmd == RunControlCommand.DISARM:
                self.disarm("conductor")
            elif cmd == RunControlCommand.STOP:
                self.disarm("conductor (end of run)")
                # Silent when STOP came, on the frames' own arrival stamps: a controller the
                # host had not run for a while reads its last sensor frames and STOP together,
                # long after they came (the VM's guest: a run the platform streamed to its end
                # was said to end with the platform lost).
                silent = self.fresh.oldest(host_time(f, self.clock_offset, now())) > self.guard.cfg.hold_s
                if self.plant_lost_at is not None and self.guard.state is LossState.LATCHED and silent:
                    self.outcome = Outcome.PLANT_LOST  # the run ended with the platform silent
                    return EXIT_PEER_LOST
                self.outcome = Outcome.COMPLETED
                return EXIT_OK
        elif name == "OperatorControl":
            op = self._known(f, OperatorControlCommand, "Command")
            if op == OperatorControlCommand.ARM:
                if (mode := self._known(f, RunControlMode, "Mode", ARM_MODES)) is None:
                    return None
                self.arm("operator", mode, by_hand=True)
            elif op == OperatorControlCommand.DISARM:
                self.disarm("operator")
        elif self.binding.arm is not None and name == self.binding.arm.message.name:
            self._switch(self.binding.arm.says(f.signals))
        elif name == "EmergencyStop":
            # It latches whatever its Source says: a value outside the table is logged as it came.
            raw = int(f["Source"])
            known = _member(EmergencyStopSource, raw)
            source = known.name.lower() if known is not None else f"source {raw} (not in the DBC's table)"
            self.arming.estop(now(), source)
            self.hb.state = HeartbeatState.STOPPED
            self.outcome = Outcome.EMERGENCY_STOP
            return EXIT_ESTOP
        return None

    def _known(self, f: Frame, kind: type[_E], signal: str, allowed: Collection[_E] | None = None) -> _E | None:
        """Signal *signal* of frame *f* as a member of *kind* (and of *allowed*); None, counted as ignored, if not."""
        member = _member(kind, int(f[signal]))
        if member is not None and allowed is not None and member not in allowed:
            member = None
        if member is None:
            ignored = self.report.ignored_control
            ignored[f.name] = ignored.get(f.name, 0) + 1
        return member

    def _superseded(self, arrived: float, t_read: float) -> bool:
        """Real time, catching up: this sample's answer would be late, the next sample is already
        queued, and a command went out less than a period ago.

        Its command would reach the servo past the deadline, just before the next one's
        overrides it: a controller catching up spends its time on the freshest sample, as an
        ECU whose loop overran does. The law still takes this sample (it stays fixed-step);
        its command and telemetry frames are not sent. The writes are most of a step's cost
        (WRITE_CPU_S: about 130 us each, three a step at telemetry_every 1). Only within a
        period of the last command: a late command still feeds the platform's watchdog, and
        skipping every late one left the servo 50 ms without a command after a 12 ms stall
        (three skipped in a row), past a 30 ms watchdog. Not under a scenario's faults: their
        steps are the ones the scenario names.
        """
        return (
            self.mode == RunControlMode.REALTIME
            and not self.timer
            and not self.faults
            and t_read - arrived >= self.sc.timing.deadline_s
            and self._commanded_at is not None
            and t_read - self._commanded_at < self.sc.sample_time
            and self.port.queued(self.trigger)
        )

    def _switch(self, at_arm: bool) -> None:
        """A frame of the rig's arm switch: moved to ARM, it arms by hand; moved to SAFE, it disarms."""
        assert self.switch is not None
        action = self.switch.heard(at_arm, now())
        if action is SwitchAction.ARM:
            self.arm(SWITCH, RunControlMode.REALTIME, by_hand=True)
        elif action is SwitchAction.DISARM and self.arming.armed:
            self.disarm(SWITCH)
            print("hilrig controller: disarmed: the rig's arm switch went to SAFE", flush=True)

    def _switch_silent(self, t: float) -> None:
        """The rig's panel not heard past its max age: the switch permits nothing, and an armed controller disarms."""
        assert self.switch is not None and self.binding.arm is not None
        if self.switch.check(t) is SwitchAction.DISARM and self.arming.armed:
            self.disarm(f"{SWITCH} (silent)")
            print(
                f"hilrig controller: disarmed: the rig's arm switch ({self.binding.arm.message.name}) was not heard for"
                f" {self.binding.arm.max_age_s * 1000:g} ms; turn it to SAFE, then ARM, to arm again",
                flush=True,
            )

    def arm(self, source: str, mode: RunControlMode, by_hand: bool = False) -> None:
        if self.switch is not None and not self.switch.permits:
            where = "is at SAFE" if self.switch.at_arm is False else "has not been heard"
            where += " since it went silent" if self.switch.silent else ""
            print(f"hilrig controller: not armed by the {source}: the rig's arm switch {where}", flush=True)
            return
        if self.timer and mode == RunControlMode.LOCKSTEP:
            print(
                "hilrig controller: not armed: the binding's trigger is its own timer, and lockstep runs the"
                " controller on the platform's frames (arm it in real time)",
                flush=True,
            )
            return
        if not self.refs.keyed and mode == RunControlMode.LOCKSTEP:
            print(
                f"hilrig controller: not armed: the binding's reference ({self.reference}) carries no step, and"
                " lockstep pairs each step with its own reference (arm it in real time, or bind a step with `step:`)",
                flush=True,
            )
            return
        if self.arming.state is ArmState.FAILSAFE:
            # Latched on a loss of its sensors: an operator re-arms it by hand, and its law
            # starts again from trim, where the failsafe took the command. No one else does.
            if by_hand and self.arming.arm(now(), source, by_hand=True):
                self.guard.rearm()
                print(f"hilrig controller: re-armed by the {source} after its failsafe latched", flush=True)
            return
        if self.arming.armed or not self.arming.arm(now(), source):
            return
        self._freshest = None
        self.mode = mode
        self.guard.rearm()
        self._last_step = self._expected = self.plant_lost_at = None
        self.run_steps = StepClock()
        self.run_origin = 0
        self.start = RunStart(self.stream.counted)
        self.hb.state = HeartbeatState.OPERATIONAL
        self.plant.last = None
        if mode == RunControlMode.REALTIME:
            self.plant.timeout = self.sc.timing.peer_timeout_periods * self.sc.sample_time
            self.report.scheduling = realtime_setup(cpu=1 if self.sc.timing.pin_cpus else None)
            self.report.cpu = self.cpu
        else:
            self.plant.timeout = self.sc.timing.lockstep_timeout_s
            self.port.pass_invalid = frozenset({self.trigger})

    def _armed_too_long(self, t: float) -> bool:
        """Real time: armed past the limit in seconds, where the limit is in seconds.

        A conductor's run counts its limit in run steps once its step 0 is placed (step());
        until then, should its START never come, the seconds of its length bound it.
        """
        if self.mode != RunControlMode.REALTIME or not self.arming.armed:
            return False
        if self.run_limit is not None and self.start.origin is not None:
            return False
        return self.arming.armed_for(t) > self.max_armed_s

    def _time_up(self, reason: str) -> None:
        """The maximum run time: commands stop, and the platform's watchdog takes the servo to failsafe."""
        self.disarm(reason)
        print(f"hilrig controller: disarmed at its {reason}", flush=True)

    def disarm(self, source: str) -> None:
        self.arming.disarm(now(), source)
        self.hb.state = HeartbeatState.PREOPERATIONAL

    def _expects_sensors(self) -> bool:
        """In lockstep, after the steps it was armed for, the platform holds: silence is no loss."""
        return self.steps_armed is None or self.sensors < self.steps_armed

    def _late(self, arrived: float) -> None:
        """Real time: the frame of the step the timer just ran without it came after all.

        Too late for its step, but it says when the platform's frames now come: the timer
        is set from it. Left on its own grid, the timer would fire just before each next
        frame, once the platform ran late by half a period, and take every one as stale:
        under the VM's emulation 36 of 100 frames were, until the silence latched the failsafe.
        """
        self._timed_out = None
        self.plant.heard(arrived)
        self._expected = arrived + self.sc.sample_time

    def _stream_frame(self, f: Frame, arrived: float) -> None:
        """Timer: a valid frame of the stream says which platform step is the freshest; it runs none.

        The timer starts half a period after the first one, and runs on its own clock from
        there: the frames' jitter, up to half a period either way, does not move its ticks.
        """
        if not self.arming.armed:
            return
        raw = self.stream.next_raw(f.signals, f.lost, self.start)
        self._heard(arrived)
        self._freshest = raw
        if self._expected is None:
            self._expected = arrived + 0.5 * self.sc.sample_time

    def _heard(self, t: float) -> None:
        """The platform's stream was heard at *t*: its interval is counted, and its silence starts over."""
        if self.plant.last is not None:
            self.interval.add(t - self.plant.last)
        self.plant.heard(t)

    def _tick(self, t: float) -> None:
        """Timer: one control step at its tick, with the freshest valid values (or none, if too old).

        Its step is the freshest stream frame's, or the one after the last step run when no
        newer frame came since. A tick that fires late is judged against the deadline with
        its compute, as the platform judges a command; one late by whole periods starts the
        grid again from now, rather than running the missed ticks in a burst.
        """
        assert self._expected is not None
        dt, deadline = self.sc.sample_time, self.sc.timing.deadline_s
        scheduled = self._expected
        late = t - scheduled
        self._expected = scheduled + dt if late < dt else t + dt
        if late >= dt:
            self.report.tick_regrid_s += late  # periods the stall took from the grid: their ticks are not run
            self.report.tick_regrids += 1
            self._skipped_ticks(scheduled, t)
        latest, last = self._freshest, self._last_step
        if last is None and latest is None:
            return
        if latest is not None and (last is None or self._newer(latest)):
            step = latest
        else:
            assert last is not None
            step = after(last)
        latched_before = self.guard.state is LossState.LATCHED
        self.sensors += 1
        self.report.ticks += 1
        if self.report.first_tick_due is None:
            self.report.first_tick_due = scheduled
        # From the tick it was due at to its command sent: the answer the deadline is on. Not
        # to its telemetry too: on a slow host two telemetry writes after an on-time command
        # made 2.3 ms ticks of 2 ms deadlines, which the attribution put to the transport
        # (28 and 30 of two 20 s runs' misses; the tick had woken 2 to 760 us late).
        began = now()
        mark = self.port.mark_before(scheduled)
        sent_at = self.step(step, self.fresh.sample(t).usable, received=t, late=late, arrived=scheduled, mark=mark)
        self._note_latch(latched_before, t)
        took = late + ((sent_at or began) - began)
        if missed(took, deadline):
            self.report.tick_miss_count += 1
            miss = DeadlineMiss(step=step, t_sent=scheduled, latency_s=took, wake_late_s=late)
            keep(self.report.tick_misses, miss, file=self.misses_file)

    def _skipped_ticks(self, scheduled: float, t: float) -> None:
        """Timer: the ticks after *scheduled* that the grid's restart at *t* passed over, each a miss.

        None of them sent a command; each is judged on when the loop came back (docs/verdict.md).
        """
        dt, step = self.sc.sample_time, self._last_step or 0
        back = self.runq.mark()
        passed = math.ceil((t - scheduled) / dt - 1e-3) - 1  # the ticks between the two (one due at t is t's)
        for due in (scheduled + i * dt for i in range(1, passed + 1)):
            self.report.tick_miss_count += 1
            keep(self.report.tick_misses, DeadlineMiss(step=step, t_sent=due, latency_s=None, wake_late_s=t - due),
                 file=self.misses_file)  # fmt: skip
            self._record(StepTiming(step=step, arrived=due, law_begin=t, law_end=t, sent=None,
                                    runq_s=RunQueue.waited(self.port.mark_before(due), back, start=due)))  # fmt: skip

    def _record(self, timing: StepTiming) -> None:
        """A slow step, to its evidence file, with whether its thread ran at SCHED_OTHER (below the sentinel)."""
        timing.sched_other = sched_other()
        if self.slow_file is not None:
            self.slow_file.add(timing)

    def _silence(self, t: float) -> float:
        """How long the step's inputs have been silent at *t*: the trigger's stream, or the stalest value it needs."""
        return max(self.plant.silence(t), self.fresh.oldest(t))

    def _note_latch(self, latched_before: bool, t: float) -> None:
        """Say so when a loss of sensor frames has just latched the failsafe."""
        if self.guard.state is LossState.LATCHED and not latched_before:
            silence = self._silence(t) * 1000
            self.plant_lost_at = silence
            print(f"hilrig controller: plant lost: no sensor frame for {silence:.0f} ms; failsafe latched", flush=True)

    def _missed_realtime(self, t: float) -> None:
        """Real time: the sample due half a period ago has not come; the period is run without it.

        The controller keeps its own rate, as an ECU's timer does: it holds the last good
        command through a short loss and ramps to trim once the loss latches its failsafe.
        It does not end the run: whether the platform is lost is the conductor's verdict.
        """
        assert self._last_step is not None and self._expected is not None
        latched_before = self.guard.state is LossState.LATCHED
        due = self._expected
        self._expected += self.sc.sample_time
        self._timed_out = after(self._last_step)
        self.step(self._timed_out, None, received=t, late=t - due)
        self._note_latch(latched_before, t)

    def _gap(self, last: int, raw: int, t: float, came: float) -> bool:
        """Real time: the periods between the last one taken and frame *raw*'s, lost, each run now with no sample.

        This process read the next frame before its timer gave up on them (it woke late), so
        the guard sees the loss as if it had woken on time; a period over sends no command.
        False, nothing run, for a frame that came at *came* skipping two or more periods not
        yet due: its step is doubted (E2E let a corruption or a forgery through), until the
        next frame follows it, which a forgery's does not, and a real jump's does.
        """
        gap, ref = ahead(raw, last) - 1, self.refs.freshest
        doubted, self._doubted = self._doubted, None
        if gap <= 0 or ref is None or self._expected is None:
            return True
        early = came < self._expected + (gap - 1.5) * self.sc.sample_time
        if gap >= 2 and early and (doubted is None or raw != after(doubted)):
            self._doubted, self.port.health.stale = raw, self.port.health.stale + 1
            return False
        latched_before = self.guard.state is LossState.LATCHED
        for i in range(gap):
            step = after(last, 1 + i)
            self._last_step = step
            j = self.run_steps.advance(step) - self.run_origin
            self._update(j, None, ref, t, late=max(t - (self._expected + i * self.sc.sample_time), 0.0))
            self.report.gap_periods += 1
        self._note_latch(latched_before, t)
        return True

    def _missed(self, step: int) -> None:
        """Lockstep: the cycle of *step* had no usable sample; run it once, however often that is said."""
        if step == self._last_step or (self._pending is not None and self._pending[0] == step):
            return
        self.sensors += 1
        self.sample(step, None)

    def sample(
        self,
        step: int,
        sample: tuple[float, float] | None,
        send: bool = True,
        arrived: float | None = None,
        mark: Mark | None = None,
        unstamped: bool = False,
    ) -> None:
        """A sensor frame (or, in lockstep, word that it was broken) for platform step *step* (8-bit).

        *send* False: a newer sample is already queued; the step sends no frame (_superseded).
        *arrived*: when its frame reached this socket; *mark*: the run-queue mark before that;
        *unstamped*: *arrived* is its read, its arrival unknown (the step is then recorded).
        """
        t_rx = now()
        self._heard(t_rx)
        self._expected = t_rx + self.sc.sample_time
        self.step(step, sample, received=t_rx, send=send, arrived=arrived, mark=mark, unstamped=unstamped)

    def step(
        self,
        step: int,
        sample: tuple[float, float] | None,
        received: float,
        late: float = 0.0,
        send: bool = True,
        arrived: float | None = None,
        mark: Mark | None = None,
        unstamped: bool = False,
    ) -> float | None:
        """read → update → write for one sample period; when its command went out (None: it sent none).

        *late*: how long after it was due the step ran (real time: a sample given up on half
        a period after it was due, a tick that fired late; a frame's own step runs on it).
        *send* False: the law takes the sample, and its command and telemetry are not sent.
        *arrived*, *mark*: when its frame (or tick) came, and the run-queue mark before that; a
        step that has them is timed once, and recorded when slow (StepTiming).
        """
        t_rx = received
        self._last_step = step
        k = self.run_steps.advance(step)  # the same k when a held step is taken up again
        lockstep = self.mode == RunControlMode.LOCKSTEP
        origin = 0 if lockstep else self.start.place(k)
        self.run_origin = origin or 0
        j = k - self.run_origin
        if self.run_limit is not None and origin is not None and j >= self.run_limit:
            self._time_up(f"max run time (run step {self.run_limit}: the run's steps and {ARMED_MARGIN_S:g} s)")
            return None
        if lockstep and not self.refs.has(j + 1):
            # Lockstep holds time until every input of the step is here: the conductor sends
            # the reference ahead, and should it fall behind, the step waits for it.
            self._pending, self._pending_at = (step, sample), t_rx
            return None
        # References are keyed by run step; before the run's START names step 0, the freshest.
        ref = self.refs.for_step(j + 1, t_rx) if origin is not None else self.refs.freshest
        if ref is None:
            return None  # no reference at all yet: nothing to track
        law_begin = now()
        u = self._update(j, sample, ref, t_rx, late)
        law_end = now()
        if send:
            self._write(step, j, u)
            self.report.commands += 1
        else:
            self.report.superseded += 1
        sent_at = now()
        sent_mark = self.runq.mark() if arrived is not None else None
        compute = sent_at - t_rx
        if send:
            self._commanded_at = sent_at
        self.compute.add(compute)
        self._telemetry(step, j, compute, send)
        took = (sent_at if send else law_end) - arrived if arrived is not None else 0.0
        if arrived is not None and (unstamped or took > SLOW_SHARE * self.sc.timing.deadline_s):
            timing = StepTiming(
                step=step,
                arrived=arrived,
                law_begin=law_begin,
                law_end=law_end,
                sent=sent_at if send else None,
                runq_s=RunQueue.waited(mark, sent_mark, start=arrived),
            )
            self._record(timing)
        return sent_at if send else None

    def _update(
        self, j: int, sample: tuple[float, float] | None, ref: tuple[float, float], t_rx: float, late: float
    ) -> float:
        """The law behind its input guard; a change of the guard's state is logged with run step *j*."""
        guard = self.guard
        changes = guard.changes
        if self.faults:
            _overrun(*self.overruns.extra(j))
        u = self._law(guard, sample, ref)
        e = guard.last_event if guard.changes > changes else None
        if e is not None and e.cause is not None and guard.state is LossState.LATCHED:
            self.arming.latch_failsafe(t_rx, f"its input guard ({e.cause.value} samples past the hold)")
        if e is not None:
            keep(
                self.report.guard,
                GuardChange(
                    step=j,
                    state=e.state.name.lower(),
                    cause=e.cause.value if e.cause is not None else None,
                    command=e.command,
                    held=e.held,
                    silence_ms=self._silence(t_rx) * 1000,
                    late_ms=late * 1000,
                    t=t_rx,
                ),
            )
        return u

    def _law(self, guard: InputGuard, sample: tuple[float, float] | None, ref: tuple[float, float]) -> float:
        """The law behind its input guard, one period: the step's whole compute."""
        if self.slow_s:
            _overrun(self.slow_s, 0.0)  # --slow-ms: every step slow alike
        t = now()
        position = None if self.command_message == "DryRunCommand" else self.servo.position(t)
        return guard.step(sample, ref, position, released=self.servo.released(t))

    def _write(self, step: int, j: int, u: float) -> None:
        """The command of *step* (the binding's message), through the faults scheduled on it."""
        port = self.port
        if self.command_message == "DryRunCommand":
            port.send("DryRunCommand", {"Step": step, "Command": u})  # what it would have commanded
            return
        if self.faults and self.mode == RunControlMode.REALTIME and (late := self.delays.delay(j)) > 0.0:
            time.sleep(late)  # fault injection: the frame sits in a queue (lockstep: the plant's clock applies it)
        name = self.command_message
        msg = self.codec.encode(name, self.binding.command_signals(u, step))
        if not self.faults:
            port.transmit(name, (msg,))
            return
        out = self.frame_faults.outgoing(j, "ServoCommand", msg)  # the fault's target: the command frame
        port.transmit(name, out.frames)
        if not out.intact and self.mode == RunControlMode.LOCKSTEP:
            port.send("LockstepSkip", {"Step": step, "Skipped": MessageId.ServoCommand & 0xFF})

    def _telemetry(self, step: int, j: int, compute: float, send: bool = True) -> None:
        """The step's trace row (by run step *j*); its telemetry frames (the platform's *step*) when due and *send*."""
        terms = self.ctl.internals
        if self.trace is not None:
            self.trace.write(ControllerRow.from_terms(j, terms))
        if not send or not self.sc.timing.telemetry_due(j):
            return
        guard = self.guard
        self.port.send(
            "ControllerTelemetry",
            {
                "Mode": self.mode,
                "PPD": _finite(terms["ppd"]),
                "ObserverError": _finite(terms["observer_error"]),
                "Guard": guard.state,
                "BadSamples": min(guard.bad_samples, 4095),
                "Step": step,
            },
        )
        self.port.send(
            "ControllerTelemetry2",
            {
                "Flags": sum(bit for key, bit in FLAG_BITS if terms.get(key)),
                "DdHat": _finite(terms["dd_hat"]),
                "FilteredError": _finite(terms["filtered_error"]),
                "ComputeUs": min(compute * 1e6, 65535),
                "Step": step,
            },
        )


def _overrun(burn_s: float, block_s: float) -> None:
    """Fault injection: a law slower by *burn_s* of its own CPU, spun, and *block_s* asleep."""
    if burn_s:
        end = time.thread_time() + burn_s  # its CPU, however often the host preempts it
        while time.thread_time() < end:
            pass
    if block_s:
        time.sleep(block_s)


def run_controller(node: ControllerNode) -> int:
    """Run the node to its end: its exit code, its report written whatever happens."""
    return run_node(node, "controller")
