"""The conductor: the test sequencer, the one rig-side node besides the controller.

It owns the scenario's timeline: it waits for the controller (and, in lockstep, the
emulator), sends the reference, arms the controller, starts and ends the run, and
declares a lost controller. On a real rig it is all the rig needs besides the
controller: the platform only streams its sensors and takes commands.

**The reference never adds a hop to the lockstep critical path.** It is known ahead of
time, so the conductor sends it ahead: the Reference for platform step q carries
ref[q - s0] and Step q - s0 (mod 256), where s0 is the platform step at which the run's
time zero is. In lockstep
s0 = 0 and the conductor keeps up to LOCKSTEP_LEAD steps ahead (the 8-bit Step tells at
most 255 apart; 64 leaves room). In real time it sends REALTIME_LEAD steps ahead of the
sensor frame it just heard, and the controller falls back to the freshest reference if
one is missing.

**Lost controller.** Counted in the platform's sensor frames: when `peer_timeout_periods`
of them in a row are not answered by a ServoCommand, the controller is lost, and the
conductor ends the run. The emulator's own watchdog has already put the servo in failsafe.
A controller that answers, but late, is as far behind as its newest answer (CycleWatch):
its late answers are deadline misses, not a silence that grows by one every frame.

**A silent controller that is alive** (`watched`: `hilrig run` started it on this host and
signals this node at once when its process dies) is not lost at 3 periods: these hosts
deschedule a process for tens of milliseconds, and a run must not end on the host's stall.
While its last heartbeat said OPERATIONAL, a silence is held up to `timing.peer_stall_s`
and counted as an event; the run goes on, the platform's watchdog holds the servo in
failsafe, and the unanswered steps are deadline misses, put to their cause like any other
(a host stall makes the verdict inconclusive, not failed). Past the stall window, or from
a controller that said it is disarmed, the silence is a loss as before. An outside
controller ECU has no host to stall on: for it, the 3-period rule stands.
"""

from __future__ import annotations

import math
import signal
from pathlib import Path

import can
import numpy as np

from hilrig.bus import BusConfig, FrameKey
from hilrig.errors import EXIT_ESTOP, EXIT_FAILED, EXIT_INCONCLUSIVE, EXIT_OK, PeerLostError
from hilrig.faults.inject import BusFaults, FaultBook, faulted_steps, span_of
from hilrig.faults.spec import Owner
from hilrig.model.reference import Reference, sample_reference
from hilrig.nodes.bounded import keep
from hilrig.nodes.common import MODES, PEER_DIED_SIGNALS, HeartbeatState, ReportingNode, bus_lost, now, run_node
from hilrig.nodes.port import Port
from hilrig.nodes.responses import MAX_QUEUED_S, ResponseWatch, clock_offset, host_time
from hilrig.nodes.status import StatusReader
from hilrig.observe.metrics import error_figures
from hilrig.observe.trace import SHARE_FILES, ReferenceRow, ShareWriter
from hilrig.protocol import Codec, Frame
from hilrig.protocol.binding import Binding, frame_key, hilrig_binding
from hilrig.protocol.steps import RunStart, StepClock, StreamSteps
from hilrig.protocol.vocabulary import MessageId, RunControlCommand
from hilrig.safety import CycleWatch, SilenceWatch
from hilrig.scenario import Scenario
from hilrig.verdict.checks import Verdict, conductor_checks, run_verdict
from hilrig.verdict.evidence import event_file
from hilrig.verdict.reports import MISSES, BusTracking, ConductorReport, Outcome

LOCKSTEP_LEAD = 64
LOCKSTEP_BATCH_S = 0.002
#: Real time: the conductor reads its frames in batches, once a period (see _recv), so a
#: reference goes out up to a period after the sensor frame it follows; three steps ahead
#: it still lands a period before the controller needs it.
REALTIME_LEAD = 3
#: What the conductor reads, by mode, besides the E-stop and the binding's frames: the fewer
#: frames it decodes, the less CPU it takes from the loop (on udp_multicast every process
#: receives every frame; on SocketCAN and udp_loopback the kernel drops the rest).
LISTENS = {
    "lockstep": (
        MessageId.ServoFeedback,
        MessageId.ControllerTelemetry2,
        MessageId.PlantHeartbeat,
        MessageId.ControllerHeartbeat,
    ),
    "realtime": (  # and the binding's sensor stream and command
        MessageId.DryRunCommand,
        MessageId.ControllerHeartbeat,
    ),
}
#: What answers a sensor frame besides the binding's command: in a dry run, the command it would have been.
DRY_RUN = "DryRunCommand"
#: Real time: the run starts this long after ARM, so that the controller's real-time set-up
#: (a full garbage collection, then CPU pinning) is done before its first deadline.
ARM_SETTLE_S = 0.1
#: Lockstep: the sensor frames kept unread at most (100 s at 100 Hz, about 3 MB), then read.
DEFER_FRAMES = 10_000
#: Lockstep: after the last step's feedback, how long to wait for the controller's last telemetry.
END_GRACE_S = 1.0


class _PeerDied(BaseException):
    """The supervisor's signal that a peer's process died, raised from the signal handler.

    Not PeerLostError there: the signal lands wherever the conductor is, often inside a
    python-can call, and the udp bus wraps any OSError in its select() (PeerLostError is a
    TimeoutError) as a CanOperationError. A plant killed mid-run then read bus_lost, once in
    402 tests here. A BaseException passes through, as KeyboardInterrupt does.
    """


class ConductorNode(ReportingNode[ConductorReport]):
    def __init__(
        self,
        scenario: Scenario,
        bus_cfg: BusConfig,
        mode: str,
        out: Path,
        steps: int | None = None,
        watched: bool = False,
        binding: Binding | None = None,
    ) -> None:
        self.sc = scenario
        self.binding = b = binding or hilrig_binding()
        self.reference = b.reference.message.name
        #: Real time: how far ahead of the sensor frame just heard the reference goes out. A
        #: reference with no step is one value: sent a step ahead, so that the freshest at
        #: the next sensor frame is that frame's (or, when this node reads late, the one before).
        self.lead = REALTIME_LEAD if b.reference.message.step is not None else 2
        self.sensor = b.stream.name  # the platform's steps: the trigger's frames
        self.stream = StreamSteps(b.stream.step)
        #: What answers a sensor frame, and the signal that says which step it answers (None: the last one).
        self.answers = {b.servo_command.message.name: b.servo_command.message.step, DRY_RUN: "Step"}
        self._start_sent = math.inf  # real time: when START went out (a counted stream is numbered from it)
        #: The controller is a process of this host that the supervisor watches (see the module's doc).
        self.watched = watched
        self.controller_state: int | None = None  # its last heartbeat's State
        self.mode = mode
        self.realtime = mode == "realtime"
        self.out = out
        self.n = steps if steps is not None else scenario.steps
        # Prepared before the bus opens: frames queued meanwhile would be stale.
        # Kept as float64 arrays, 8 bytes a step: as Python lists (32 bytes a step), the three
        # took 29 MB in a 10-minute run at 500 Hz, and would take 0.35 GB in an hour at 1 kHz.
        # A step reads up to five values from them: float() of an item costs 0.15 us more than
        # a list's item (0.21 against 0.06 us), under 1 us a step.
        ref: Reference = sample_reference(scenario.reference, scenario.sample_time, self.n + 1)
        self._angle, self._rate, self._command = ref.angle, ref.rate, ref.command
        self.codec = Codec(binding=b)
        self.report = ConductorReport(
            mode=mode, steps_planned=self.n, outcome=Outcome.RUNNING, controller_timer=b.timer
        )
        self.trace = ShareWriter(out / SHARE_FILES[ReferenceRow], ReferenceRow)
        #: The platform's angle sensor as the bus carries it, by run step: the tracking the
        #: conductor judges (NaN: no frame of that step heard).
        self.angle = b.yaw_angle
        self.bus_angle = np.full(self.n, np.nan)
        self._angle_now = math.nan
        self.dry_run_seen = False  # a controller answered with DryRunCommand: it commanded nothing
        listens: list[int | FrameKey] = [
            *LISTENS[mode],
            b.estop_key,
            frame_key(b.stream),
            frame_key(self.angle.message),
        ]
        if self.realtime:
            listens.append(frame_key(b.servo_command.message))
        silent_s = scenario.timing.lockstep_timeout_s if not self.realtime else max(0.5, 50 * scenario.sample_time)
        self.status = StatusReader(b, silent_s, scenario.sample_time)  # a failsafe unasked is no pass
        if self.status.key is not None:
            listens.append(self.status.key)
        self.port = Port(bus_cfg, self.codec, listens, large_buffer=True)
        self.port.pass_invalid = self.status.pass_invalid
        if not self.realtime:
            # Lockstep paces the run by ServoFeedback: the sensor frames are read for the
            # verdict only, once the run is over, and cost the loop no decoding meanwhile.
            self.port.defer = frozenset({frame_key(b.stream), frame_key(self.angle.message)})
        self._sensor_steps = StepClock()
        self.report.frames, self.report.sent = self.port.health, self.port.sent
        self.steps = StepClock()
        self.s0 = 0  # platform step (unwrapped, in this node's count) of the run's time zero
        self.sent_upto = 0  # highest platform step whose reference has been sent
        self.last_answered = -1
        # The bus's own faults are the conductor's to inject (the others it only schedules).
        self.faults = FaultBook(Owner.CONDUCTOR, scenario.faults)
        self.faults.schedule_all(scenario.sample_time)
        self.bus_faults = BusFaults(self.faults, self.port.bus.send, scenario.sample_time, bus_cfg.bitrate)
        #: Run steps whose commands the rig itself drops or breaks: not the controller's silence.
        self.command_faulted = faulted_steps(scenario.faults, scenario.sample_time, "ServoCommand")
        self.sensor_faulted = faulted_steps(scenario.faults, scenario.sample_time, "Sensor")
        #: Real time: the deadline as the bus shows it (set when the run's first step is known).
        self.responses: ResponseWatch | None = None
        self.clock_offset = clock_offset()
        self.controller = CycleWatch(scenario.timing.peer_timeout_periods)
        self.platform = SilenceWatch(silent_s)

    @property
    def events(self) -> list[str]:
        return self.report.events

    def close(self) -> None:
        for sig in PEER_DIED_SIGNALS.values():
            signal.signal(sig, signal.SIG_IGN)  # the run is ending anyway: nothing may cut the report short
        r = self.report
        r.faults = list(self.faults.injected.values())
        if self.responses is not None:
            r.ended_at = now()
            r.responses = self.responses.finish(r.ended_at)
        self._judge()
        try:
            self._send_control(RunControlCommand.STOP, 0)
        except can.CanError:
            r.events.append("could not send STOP: the bus failed")
        self.port.shutdown()
        self.trace.close()
        r.write(self.out / "conductor.json")

    def _judge(self) -> None:
        """The conductor's verdict, from what it saw on the bus (hilrig.verdict.checks)."""
        r = self.report
        self._read_deferred()
        r.platform_status = self.status.report((self.steps.current - self.s0) * self.sc.sample_time)
        heard = np.flatnonzero(np.isfinite(self.bus_angle))
        if heard.size:
            err = self.bus_angle[heard] - self._angle[heard]
            fig = error_figures(heard * self.sc.sample_time, err)
            r.tracking = BusTracking(
                samples=int(heard.size), **{k: v if math.isfinite(v) else None for k, v in fig.items()}
            )
        checks = conductor_checks(self.sc, r, dry_run=self.dry_run_seen)
        r.checks = [c.result() for c in checks]
        r.verdict = run_verdict(checks).value

    @property
    def exit_code(self) -> int:
        """The exit code of its verdict, for `hilrig conductor` on its own (hilrig run gives the run's)."""
        return {Verdict.PASS: EXIT_OK, Verdict.INCONCLUSIVE: EXIT_INCONCLUSIVE}.get(
            Verdict(self.report.verdict), EXIT_FAILED
        )

    def _read_deferred(self) -> None:
        """Lockstep: the sensor frames kept unread, in the order they came (their steps count on from the last)."""
        for f in self.port.decode_deferred():
            self._heard_angle(f)
            if f.name == self.sensor:
                self._record_angle(self._sensor_steps.advance(self.stream.raw(f.signals, f.lost)))
            self.status.heard(f, max(self._sensor_steps.current, 0) * self.sc.sample_time)  # a status bound in them

    def _heard_angle(self, f: Frame) -> None:
        if f.name == self.angle.message.name:
            self._angle_now = self.angle.read(f.signals)

    def _record_angle(self, j: int) -> None:
        """The angle in force when run step j's sensor frame came."""
        if 0 <= j < self.n:
            self.bus_angle[j] = self._angle_now

    def _send_control(self, command: RunControlCommand, arg: int) -> None:
        self.port.send("RunControl", {"Command": command, "Mode": MODES[self.mode], "Arg": arg})

    def _send_reference(self, upto: int) -> None:
        """References for platform steps (sent_upto, upto]: each is run step q - s0's, and says so.

        Its Step is the run step (mod 256), which every node knows from START, not the
        platform's: a platform whose frames carry no step number gives none to key on. A
        rig's reference message with no step can hold one value only: the newest is sent,
        that of *upto*.
        """
        last, keyed = self.n, self.binding.reference.message.step is not None
        for q in range(self.sent_upto + 1 if keyed else max(self.sent_upto + 1, upto), upto + 1):
            run_step = q - self.s0
            j = min(max(run_step, 0), last)
            angle, rate = float(self._angle[j]), float(self._rate[j])
            self.port.send(self.reference, self.binding.reference_signals(angle, rate, run_step))
            self.report.references_sent += 1
        self.sent_upto = max(self.sent_upto, upto)

    def _recv(self, timeout: float) -> Frame | None:
        # Off the critical path, it reads in batches rather than waking at every frame: once
        # a period in real time; every 2 ms in lockstep, where the reference runs 32 to 64
        # steps ahead (and the controller holds a step whose reference is late).
        return self.port.recv_batched(timeout, self.sc.sample_time if self.realtime else LOCKSTEP_BATCH_S)

    def wait_for_peers(self) -> Frame | None:
        """Until the controller's heartbeat is fresh and the platform is there; returns its first Sensor frame.

        Frames queued before this node listened are dropped first: a heartbeat queued for
        seconds does not show that the controller is alive now.
        """
        tm = self.sc.timing
        self.port.discard_backlog()
        deadline = now() + tm.startup_timeout_s
        controller = platform = False
        while True:
            t = now()
            if t > deadline:
                missing = [
                    what
                    for what, seen in (
                        ("a controller heartbeat (is `hilrig controller` on this bus?)", controller),
                        ("the platform's sensor frames" if self.realtime else "the emulator's heartbeat", platform),
                    )
                    if not seen
                ]
                self.outcome = Outcome.PLANT_LOST if controller else Outcome.CONTROLLER_LOST
                raise PeerLostError(f"nothing heard within {tm.startup_timeout_s:g} s from: {'; '.join(missing)}")
            f = self._recv(deadline - t)
            if f is None:
                continue
            if f.name == "ControllerHeartbeat":
                controller = True
                self.controller_state = int(f["State"])
            elif f.name == self.sensor and self.realtime:
                self._sensor_step(f)
                platform = True
            elif f.name == "PlantHeartbeat" and not self.realtime:
                platform = True
            elif f.name == "EmergencyStop":
                return f
            if controller and platform and (not self.realtime or f.name == self.sensor):
                return f

    def _peer_died(self, signum: int, frame: object) -> None:
        """`hilrig run` saw a node's process exit: end the run now, as if its silence had timed out."""
        name = next(n for n, sig in PEER_DIED_SIGNALS.items() if sig == signum)
        self.outcome = Outcome.PLANT_LOST if name == "plant" else Outcome.CONTROLLER_LOST
        self.events.append(f"{name} lost: its process died (said the supervisor) at step {self.report.steps}")
        raise _PeerDied(f"{name} lost: its process died at run step {self.report.steps}")

    def run(self) -> int:
        try:
            return self._run()
        except _PeerDied as died:
            raise PeerLostError(str(died)) from None
        except can.CanError as exc:
            self.outcome = Outcome.BUS_LOST
            self.events.append(f"the bus failed at run step {self.report.steps}")
            raise bus_lost("conductor", exc) from None

    def _run(self) -> int:
        for sig in PEER_DIED_SIGNALS.values():
            signal.signal(sig, self._peer_died)
        first = self.wait_for_peers()
        if first is not None and first.name == "EmergencyStop":
            return self._estop(first)
        if self.realtime and first is not None:
            return self._run_realtime()
        return self._run_lockstep()

    def _estop(self, f: Frame) -> int:
        self.events.append(f"emergency stop (source {int(f['Source'])})")
        self.outcome = Outcome.EMERGENCY_STOP
        return EXIT_ESTOP

    def _record(self, j: int) -> None:
        """The reference in force at run step j, for the trace."""
        if 0 <= j < self.n:
            self.trace.write(ReferenceRow(j, float(self._command[j]), float(self._angle[j]), float(self._rate[j])))

    def _send_faults(self) -> None:
        """The scenario's faults, each with its span in run steps, before START: the owners inject them."""
        for i, spec in enumerate(self.sc.faults):
            first, steps = span_of(spec, self.sc.sample_time)
            self.port.send("FaultSchedule", {"Index": i, "FirstStep": first, "Steps": steps or 0})
            self.events.append(f"scheduled fault {i} ({spec.kind} on {spec.target}): steps {first} + {steps or 'end'}")

    def begin_lockstep(self) -> None:
        """The first references and the faults, then ARM (the controller) and START (the emulator, for n steps)."""
        self.s0, self.sent_upto = 0, 0
        self._send_reference(min(LOCKSTEP_LEAD, self.n))
        self._send_faults()
        self._send_control(RunControlCommand.ARM, self.n)
        self._send_control(RunControlCommand.START, self.n)
        self.events.append("armed and started")

    def _run_lockstep(self) -> int:
        self.begin_lockstep()
        end_by: float | None = None  # set once the last step's feedback is in
        telemetry = 0
        expected = len(range(0, self.n, self.sc.timing.telemetry_every))  # the controller's last telemetry
        while True:
            t = now()
            if end_by is not None and t > end_by:
                self.events.append(f"ended without the controller's last telemetry ({telemetry} of {expected})")
                break
            f = self._recv(self.platform.timeout if end_by is None else end_by - t)
            t = now()
            if f is None:
                if end_by is not None:
                    continue
                self.outcome = Outcome.PLANT_LOST
                raise PeerLostError(
                    f"lockstep stalled at step {self.report.steps}: no frame for {self.platform.timeout:g} s"
                )
            self._heard_status(f)
            name = f.name
            if name == "ServoFeedback" and f.status.valid:
                # The step's last frame, and one no fault touches: it paces the reference
                # (a Sensor frame may be dropped on purpose) and ends the run.
                k = self.steps.advance(int(f["Step"]))
                self.platform.heard(t)
                self._record(k)
                self.report.steps = k + 1
                if self.faults:
                    self.bus_faults.apply(k)
                if self.sent_upto < self.n and k + LOCKSTEP_LEAD // 2 >= self.sent_upto:
                    self._send_reference(min(k + LOCKSTEP_LEAD, self.n))
                if self.report.steps == self.n and end_by is None:
                    end_by = t + END_GRACE_S
                if self.port.deferred >= DEFER_FRAMES:
                    self._read_deferred()  # a long run's frames are read as it goes, memory bounded
            elif name == "ControllerTelemetry2":
                telemetry += 1
                self.report.commands_seen += 1
            elif name == "PlantHeartbeat" and int(f["State"]) == HeartbeatState.STOPPED:
                self.outcome = Outcome.PLANT_LOST
                raise PeerLostError(f"the emulator stopped at step {self.report.steps}")
            elif name == "EmergencyStop":
                return self._estop(f)
            if end_by is not None and telemetry >= expected:
                break
        self.outcome = Outcome.COMPLETED
        return EXIT_OK

    def _heard_status(self, f: Frame) -> None:
        self.status.heard(f, (self.steps.current - self.s0) * self.sc.sample_time)

    def _sensor_step(self, f: Frame) -> int:
        """The platform step (unwrapped) of a frame of the sensor stream: its number, or its place in the count."""
        return self.steps.advance(self.stream.raw(f.signals, f.lost))

    def _freshest_sensor(self) -> tuple[int, Frame | None]:
        """The step of the newest sensor frame queued: the run is scheduled from where the platform is now.

        And an EmergencyStop, if one came meanwhile: nothing is armed then.
        """
        while (g := self.port.recv(0.0)) is not None:
            if g.name == self.sensor:
                self._sensor_step(g)
            elif g.name == "EmergencyStop":
                return self.steps.current, g
        return self.steps.current, None

    def _run_realtime(self) -> int:
        r = self.report
        k, estop = self._freshest_sensor()
        if estop is not None:
            return self._estop(estop)
        lead = max(REALTIME_LEAD, math.ceil(ARM_SETTLE_S / self.sc.sample_time))
        self.s0 = k + lead
        self.sent_upto = k
        r.first_step = self.s0 & 0xFF
        self._send_reference(k + self.lead)  # ref[0] until the run starts
        self._send_faults()
        self._send_control(RunControlCommand.ARM, self.n)
        self._start_sent = r.started_at = now()
        self._send_control(RunControlCommand.START, RunStart.arg(self.stream.counted, self.s0, lead))
        self.events.append(f"armed; run starts at platform step {self.s0 & 0xFF} (mod 256)")
        responses = self.responses = ResponseWatch(
            self.sc.timing.deadline_s,
            self.s0,
            lambda j: self.command_faulted(j) or self.sensor_faulted(j),
            event_file(self.out, "conductor", MISSES),
        )
        while True:
            f = self._recv(self.platform.timeout)
            t = now()
            # The platform is judged by its sensor frames only: a controller in failsafe goes
            # on commanding at its own rate when the platform has gone silent.
            if f is None or (f.name != self.sensor and self.platform.lost(t)):
                self.outcome = Outcome.PLANT_LOST
                raise PeerLostError(
                    f"the platform went silent: no sensor frame for {self.platform.timeout * 1000:.0f} ms"
                )
            self._heard_angle(f)
            self._heard_status(f)
            if f.name in self.answers:
                r.commands_seen += 1
                self.dry_run_seen |= f.name == DRY_RUN
                step = self.answers[f.name]
                # A command that carries no step answers the last sensor frame.
                its_step = self.steps.near(int(f[step])) if step else self.steps.current
                # The newest step answered: a command held up behind a newer one answers nothing new.
                self.last_answered = max(self.last_answered, its_step)
                responses.command(its_step, host_time(f, self.clock_offset, t, MAX_QUEUED_S))
            elif f.name == self.sensor:
                if self.stream.counted and host_time(f, self.clock_offset, t) < self._start_sent:
                    # On the bus before START, read after it: the other nodes count from the
                    # first frame after START, so it takes no place in the count.
                    k = self.steps.current
                else:
                    k = self._sensor_step(f)
                self.platform.heard(t)
                j = k - self.s0
                if j >= self.n:
                    break
                if j >= 0:
                    responses.sensor(k, host_time(f, self.clock_offset, t, MAX_QUEUED_S))
                    self._record_angle(j)
                self._send_reference(k + self.lead)
                self._record(j)
                if self.faults and j >= 0:
                    self.bus_faults.apply(j)
                r.steps = max(r.steps, j + 1) if j >= 0 else r.steps
                if j > 0:
                    # One cycle of ours: was the previous sensor frame answered?
                    answered = self.last_answered >= k - 1 or self.command_faulted(j - 1)
                    lost = self.controller.cycle(answered, behind=k - 1 - self.last_answered)
                    r.max_unanswered = max(r.max_unanswered, self.controller.unanswered)
                    if lost and not self._holds_silence(j):
                        self.outcome = Outcome.CONTROLLER_LOST
                        said = self._controller_said()
                        self.events.append(f"controller lost at run step {j}{said}")
                        raise PeerLostError(
                            f"controller lost: {self.controller.unanswered} sensor frames unanswered"
                            f" at run step {j}{said}; the platform's watchdog holds the servo in failsafe"
                        )
            elif f.name == "ControllerHeartbeat":
                self.controller_state = int(f["State"])
                responses.controller_armed(
                    self.controller_state == HeartbeatState.OPERATIONAL, host_time(f, self.clock_offset, t)
                )
            elif f.name == "EmergencyStop":
                return self._estop(f)
        self.outcome = Outcome.COMPLETED
        return EXIT_OK

    def _controller_said(self) -> str:
        """What a lost controller's last heartbeat said, when it was not OPERATIONAL: it had stopped on its own."""
        state = self.controller_state
        if state is None or state == HeartbeatState.OPERATIONAL:
            return ""
        name = HeartbeatState(state).name if state in set(HeartbeatState) else str(state)
        return f" (its last heartbeat said {name}: it had disarmed itself; controller.json's arming says why)"

    def _holds_silence(self, j: int) -> bool:
        """Whether a controller silent for `peer_timeout_periods` is held rather than lost (module doc)."""
        silence_s = self.controller.unanswered * self.sc.sample_time
        if not self.watched or self.controller_state != HeartbeatState.OPERATIONAL:
            return False
        if silence_s > self.sc.timing.peer_stall_s:
            return False
        if self.controller.unanswered == math.ceil(self.controller.periods):
            self.report.controller_silences += 1
            keep(
                self.events,
                f"controller silent at run step {j}, alive (heartbeat OPERATIONAL): held up to"
                f" {self.sc.timing.peer_stall_s * 1000:.0f} ms (timing.peer_stall_s)",
            )
        return True


def run_conductor(node: ConductorNode) -> int:
    return run_node(node, "conductor")
