"""The plant-emulator node: plays the platform, and only what the platform has.

It samples the sensors and sends them, applies the servo commands it receives, sends
the servo's feedback, and, as an emulator only, the plant's truth. It has the platform's
own watchdog: with no valid command for `timing.watchdog_s`, the servo goes to its
failsafe and the emulator goes on streaming. It sends no reference and arms nothing:
the conductor does that.

- Real time: it streams from start-up on the wall clock, whether or not a controller
  answers, as a real platform does, until the conductor's STOP.
- Lockstep (as PX4 SITL): it waits for the conductor's START, then sends the sensor
  frame of step k and advances only when the command for step k arrives; its clock is
  the simulated one. After the START's number of steps it holds until STOP.

The loop itself is hilrig.core.PlantLoop, the one `hilrig sim` runs; this module is its
CAN link and the node around it.
"""

from __future__ import annotations

from pathlib import Path

import can

from hilrig.bus import BusConfig
from hilrig.core import Clock, PlantLoop, Reply, SimulatedClock, WallClock
from hilrig.errors import EXIT_ESTOP, EXIT_OK, ConfigError, PeerLostError
from hilrig.faults.inject import DelayFaults, FaultBook, FrameFaults, PlatformFaults, faulted_steps
from hilrig.faults.spec import Owner, check_targets
from hilrig.model.emulator import PlantEmulator, SensorSample
from hilrig.nodes.bounded import keep
from hilrig.nodes.common import Heartbeat, HeartbeatState, ReportingNode, bus_lost, realtime_setup, run_node
from hilrig.nodes.port import Port
from hilrig.nodes.responses import clock_offset, host_time
from hilrig.nodes.sentinel import STALL_S
from hilrig.observe.trace import SHARE_FILES, PlantRow, ShareWriter
from hilrig.protocol import Codec, Frame
from hilrig.protocol.binding import Binding, BoundMessage, frame_key, hilrig_binding
from hilrig.protocol.e2e import E2EStatus
from hilrig.protocol.health import FrameHealth
from hilrig.protocol.steps import RunStart, nearest
from hilrig.protocol.vocabulary import MessageId, RunControlCommand, ServoFeedbackStatus
from hilrig.safety import CommandWatchdog, DeadlineAction, DeadlinePolicy
from hilrig.scenario import Scenario
from hilrig.verdict.evidence import event_file
from hilrig.verdict.reports import LATE_WAKES, DeadlineMiss, LateWake, Outcome, PlantReport, Stats

#: What the emulator hears besides the binding's command and E-stop; the rest is dropped in the kernel on SocketCAN.
LISTENS = (
    MessageId.LockstepSkip,
    MessageId.FaultSchedule,
    MessageId.RunControl,
)
#: Real time: a command this many steps late still lands on the servo (older ones are dropped).
LATE_STEPS = 3
#: Real time, a controller on its own timer: the share of each period the platform listens
#: for its commands before the next step (the rest is the step's own work).
TIMER_LISTEN = 0.8
#: LockstepSkip's Skipped: the low byte of the broken message's ID.
SKIPPED_SENSOR, SKIPPED_COMMAND = MessageId.Sensor & 0xFF, MessageId.ServoCommand & 0xFF


class CanLink:
    """The PlantLoop's link over CAN: send the Sensor frame of step k, wait for the command of step k."""

    def __init__(self, node: PlantEmulatorNode, clock: Clock, realtime: bool) -> None:
        self.node = node
        self.clock = clock
        self.realtime = realtime
        tm = node.sc.timing
        self.wait = tm.deadline_s if realtime else tm.lockstep_timeout_s
        self.spin = tm.spin_s if realtime else 0.0
        self.judging = False
        self.wake_late = 0.0  # how late the node's loop woke for the step in flight
        self.delay = 0.0 if realtime else tm.transport_delay_s
        self.deadline = DeadlinePolicy(tm.deadline_s, tm.policy)
        self.unanswered = 0
        #: Real time: latency and deadlines are judged from the run's first step (named by the
        #: conductor's START) on. Before it the platform streams to no one in particular, and
        #: silence is no miss.
        self.judge_from: int | None = None if realtime else 0
        self._sent_at: dict[int, float] = {}
        self.last_sent = (-1, 0.0)  # the last step whose sensor frame went out, and when

    def exchange(self, step: int, sample: SensorSample) -> Reply:
        node, now = self.node, self.node.now
        raw = step & 0xFF
        self.judging = self.judge_from is not None and step >= self.judge_from
        t_before = now()
        intact = node.send_sensor(step, sample)
        t_sent = now()
        self._sent_at[raw] = t_sent
        self.last_sent = (step, t_sent)
        node.send_held()  # lockstep: the last step's feedback and truth, while the controller computes
        if self.realtime and node.binding.timer:
            return self._timer_commands(t_sent)
        command: float | None = None
        latency: float | None = None
        spin_until = t_sent + self.spin
        wait = self.wait
        skipped = False
        late: tuple[float, float] | None = None  # (command, when it landed) of a late answer
        # Asked without judging: the watchdog judges the step at its decision point (PlantLoop),
        # once this step's command has had its chance; asking at t_sent would latch it
        # before the command that keeps a short loss short could arrive.
        if self.realtime and node.loop.watchdog.latched:
            # No controller commanding (none yet, or it went silent): waiting out the whole
            # deadline every period would leave the platform no time of its own when the
            # deadline is most of the period. Half a period is enough to catch the first answer.
            wait = min(wait, 0.5 * node.sc.sample_time)
        while command is None and not node.stopping:
            # Poll while the answer is expected soon: a sleeping process wakes up late.
            t = now()
            remaining = t_sent + wait - t
            spinning = t < spin_until and remaining > 0
            f = node.recv(0.0 if spinning else remaining)
            if f is None:
                if spinning:
                    continue
                break
            if f.name == "LockstepSkip":
                if not self.realtime and int(f["Skipped"]) == SKIPPED_COMMAND and int(f["Step"]) == raw:
                    skipped = True  # the controller broke its command of this step on purpose: a missed cycle
                    break
                continue
            if f.name != node.command_message:
                continue
            if not f.status.valid:
                # Lockstep only (pass_invalid): a command came but fails E2E (the first one
                # after a long loss, say); it is not used, and the cycle is missed. A repeated
                # counter is a copy of one already taken.
                if f.status is E2EStatus.REPEATED:
                    continue
                if f.status is E2EStatus.WRONGSEQUENCE and node.command_step and int(f[node.command_step]) != raw:
                    # Out of sequence and answering another step (its CRC held): a reordered
                    # or held-up command, stale, not this cycle's.
                    if self.judging:
                        node.report.frames.stale += 1
                    continue
                skipped = True
                break
            answered = int(f[node.command_step]) if node.command_step else self._stepless(f, raw, t_before)
            sent = self._sent_at.pop(answered, None)
            value = node.binding.servo_command.read(f.signals)
            if answered == raw:
                command = value
                latency = now() - t_sent
                if self.judging:
                    node.latency.add(latency)
            else:
                if self.realtime and 0 < step - nearest(answered, step) <= LATE_STEPS:
                    # A late answer to a recent step lands now: the servo takes it, as the
                    # platform's would, unless this step's own answer comes too.
                    late = (value, now() - t_sent)
                if self.judging:
                    # It counts in the latency figures too, or they would describe only the
                    # commands that made their deadline.
                    node.report.frames.stale += 1
                    if sent is not None:
                        node.latency.add(now() - sent)
        landed = latency
        if command is None and late is not None:
            command, landed = late
        self.unanswered = 0 if command is not None else self.unanswered + 1
        if not self.realtime:
            if command is None and not node.stopping and not skipped:
                node.report.outcome = Outcome.CONTROLLER_LOST
                raise PeerLostError(
                    f"controller lost: no servo command for step {step} within {self.wait:g} s (lockstep)"
                )
            return Reply(command, self.delay + node.lockstep_delays.delay(step))
        if self.judging and node.rig_broke(step - (self.judge_from or 0), intact):
            node.report.fault_cycles += 1  # the fault's record tells this cycle's story, not a miss
            return Reply(command, landed or 0.0)
        if not self.judging or (command is None and node.stopping):
            # Outside the run: before its first step, or the step in flight when STOP came.
            return Reply(command, landed or 0.0)
        missed_before = self.deadline.misses
        action = self.deadline.judge(latency)
        if self.deadline.misses > missed_before:
            keep(
                node.report.misses,
                DeadlineMiss(step=step, t_sent=t_sent, latency_s=latency, wake_late_s=self.wake_late),
            )
        if action is DeadlineAction.ABORT:
            node.events.append(f"deadline missed at step {step}: abort (policy)")
            node.report.outcome = Outcome.ABORTED
            node.stopping = True
        if action is DeadlineAction.FAILSAFE:
            return Reply(None, failsafe=True)
        # The servo holds the previous command until this one lands: the physics sees the latency.
        return Reply(command, landed or 0.0)

    def _stepless(self, f: Frame, raw: int, t_before: float) -> int:
        """The step a command whose message carries none answers: the last sensor frame sent before it came.

        One that came before this step's sensor frames went out cannot answer them: it is a
        late answer to an earlier step, left in the socket while the platform had stopped
        waiting. Taken as this step's, as it once was, every stall of the controller put its
        commands one more step behind the sensor frames they answered, for the rest of the
        run: with the controller stopped 3 to 15 ms every 0.2 s, the rig binding's enhanced
        MFAC diverged in 2 of 4 runs (RMS after 10 s 4.9 and 4.4 deg; 0.02 deg unstalled).
        A frame without a kernel stamp counts from when it was read, so it answers this step.
        """
        node = self.node
        arrived = host_time(f, node.clock_offset, node.now())
        return raw if arrived >= t_before else (raw - 1) & 0xFF

    def _timer_commands(self, t_sent: float) -> Reply:
        """A controller on its own timer: its commands answer no frame; the servo takes the last of the period.

        They come at the controller's rate and phase, so a response time from the sensor
        frame means nothing, and the deadline is judged on the controller's own ticks. The
        platform listens until shortly before its next step (TIMER_LISTEN of the period) and
        applies the last command that came, from when it came; with none, the servo holds,
        under its watchdog.
        """
        node, now = self.node, self.node.now
        until = t_sent + TIMER_LISTEN * node.sc.sample_time
        command: float | None = None
        landed = 0.0
        while not node.stopping and (remaining := until - now()) > 0:
            f = node.recv(remaining)
            if f is None:
                break
            if f.name == node.command_message and f.status.valid:
                command = node.binding.servo_command.read(f.signals)
                landed = now() - t_sent
        self.unanswered = 0 if command is not None else self.unanswered + 1
        return Reply(command, landed)


class PlantEmulatorNode(ReportingNode[PlantReport]):
    def __init__(
        self, scenario: Scenario, bus_cfg: BusConfig, mode: str, out: Path, binding: Binding | None = None
    ) -> None:
        self.sc = scenario
        #: The frames it plays the platform's sensors and servo in (rest-bus emulation of a rig's own DBC).
        self.binding = b = binding or hilrig_binding()
        self.trigger = b.stream
        self.command_message = b.servo_command.message.name
        self.command_step = b.servo_command.message.step
        #: Each sensor message every how many steps (the trigger every one): its period over the trigger's.
        self.every = {m.name: sensor_every(b, m) for m in b.sensor_messages}
        self.every_feedback = sensor_every(b, b.servo_feedback.message) if b.servo_feedback else 1
        self.start = RunStart(self.trigger.step is None)
        if not self.realtime_capable(mode):
            raise ConfigError(
                f"{b.source}: lockstep pairs each command with its sensor frame by step, and"
                f" {self.trigger.name} or {self.command_message} carries none (give `step:`): run it in real time"
            )
        self.mode = mode
        self.out = out
        self.realtime = mode == "realtime"
        # Everything slow is prepared before the bus opens: frames that queue up meanwhile
        # are stale by the time they are read (see discard_backlog).
        self.emu = PlantEmulator(scenario)
        self.codec = Codec(binding=b)
        self.report = PlantReport(mode=mode, outcome=Outcome.RUNNING)
        # Real time, every late wake, past the report's first MAX_EVENTS too: attribution's evidence.
        self.late_file = event_file(out if self.realtime else None, "plant", LATE_WAKES)
        self.events = self.report.events
        self.latency, self.period, self.jitter = Stats(), Stats(), Stats()
        self.trace = ShareWriter(out / SHARE_FILES[PlantRow], PlantRow)
        # Large, as the controller's (see there): a babbling node must not cost it a command.
        self.port = Port(
            bus_cfg, self.codec, [*LISTENS, b.estop_key, frame_key(b.servo_command.message)], large_buffer=True
        )
        self.report.frames, self.report.sent = self.port.health, self.port.sent
        self.hb = Heartbeat(self.port, "PlantHeartbeat", scenario.timing.heartbeat_s)
        self.clock_offset = clock_offset()
        self.clock: Clock = WallClock() if self.realtime else SimulatedClock(scenario.sample_time)
        self._wall = WallClock()
        self.stopping = False
        self.estopped = False
        #: Frames of the last step not yet sent (see _tick).
        self._held: list[tuple[str, dict[str, float]]] = []
        self._t0 = 0.0  # real time: the wall-clock time of platform step 0
        self.steps_to_run: int | None = None  # lockstep: from the conductor's START
        self.link = CanLink(self, self.clock, self.realtime)
        check_targets(scenario.faults, b, mode, f"scenario {scenario.name!r}")
        self.faults = FaultBook(Owner.PLANT, scenario.faults)
        self.frame_faults = FrameFaults(self.faults, self.codec)
        # Lockstep: a late command is the lockstep clock's to apply to the physics (real time:
        # the controller really holds the frame), so the emulator schedules those too.
        self.lockstep_book = FaultBook(Owner.CONTROLLER, scenario.faults)
        self.lockstep_delays = DelayFaults(self.lockstep_book, "ServoCommand")
        self.command_faulted = faulted_steps(scenario.faults, scenario.sample_time, "ServoCommand")
        self.loop = PlantLoop(
            self.emu,
            self.link,
            CommandWatchdog(scenario.timing.watchdog_s),
            scenario.failsafe_position,
            self.trace,
            faults=PlatformFaults(self.faults, self.emu.servo, self.codec),
        )
        if not self.realtime:
            self.port.pass_invalid = frozenset({self.command_message})
        # Real time: no fault before the conductor's START names the run's first step.
        self.loop.run_origin = None if self.realtime else 0

    def now(self) -> float:
        return self._wall.now()

    def send(self, name: str, signals: dict[str, float]) -> None:
        self.port.send(name, signals)

    def realtime_capable(self, mode: str) -> bool:
        return mode == "realtime" or self.binding.lockstep_capable

    def send_sensor(self, k: int, sample: SensorSample) -> bool:
        """The sensor frames of platform step *k*, each through its frame faults; whether the trigger's went out intact.

        The trigger's message goes out every step; another sensor message (a gyro at half
        the rate, say) every as many steps as its period is of the trigger's. A fault names
        the trigger's as Sensor, another by its own name (hilrig.faults.spec.check_targets).
        """
        raw = k & 0xFF
        values = {"yaw_angle": sample.angle, "yaw_rate": sample.rate}
        origin = self.loop.run_origin
        faulting = bool(self.faults) and origin is not None
        for m in self.binding.sensor_messages[1:]:
            if k % self.every[m.name] == 0:
                other = self.codec.encode(m.name, self._fill(m, values, raw))
                frames = self.frame_faults.outgoing(k - (origin or 0), m.name, other).frames if faulting else (other,)
                self.port.transmit(m.name, frames)
        name = self.trigger.name
        msg = self.codec.encode(name, self._fill(self.trigger, values, raw))
        if not faulting:
            self.port.transmit(name, (msg,))
            return True
        out = self.frame_faults.outgoing(k - (origin or 0), "Sensor", msg)  # the target: the step's sensor frame
        self.port.transmit(name, out.frames)
        if not out.intact and not self.realtime:
            self.send("LockstepSkip", {"Step": raw, "Skipped": SKIPPED_SENSOR})
        return out.intact

    def _fill(self, m: BoundMessage, values: dict[str, float], raw: int) -> dict[str, float]:
        """*m*'s signals for the roles it carries, in its own units."""
        own = {s.signal: s.from_hilrig(values[s.role]) for s in self.binding.sensors if s.message.name == m.name}
        return m.fill(own, raw)

    def rig_broke(self, j: int, sensor_intact: bool) -> bool:
        """Whether the rig's own faults broke the exchange of run step *j*: no deadline to judge there."""
        return not sensor_intact or self.command_faulted(j)

    @property
    def frames(self) -> FrameHealth:
        return self.report.frames

    def recv(self, timeout: float) -> Frame | None:
        """The next valid frame, within *timeout*; control frames are acted on here."""
        f = self.port.recv(timeout)
        if f is None:
            return None
        if f.name == "EmergencyStop":
            self.events.append(f"emergency stop at step {self.report.steps} (source {int(f['Source'])})")
            self.estopped = self.stopping = True
        elif f.name == "RunControl":
            cmd = int(f["Command"])
            if cmd == RunControlCommand.STOP:
                self.stopping = True
            elif cmd == RunControlCommand.START:
                self._start(int(f["Arg"]), host_time(f, self.clock_offset, self.now()))
        elif f.name == "FaultSchedule":
            index, first, steps = int(f["Index"]), int(f["FirstStep"]), int(f["Steps"]) or None
            self.faults.schedule(index, first, steps)
            if not self.realtime:
                self.lockstep_book.schedule(index, first, steps)
        return f

    def _start(self, arg: int, arrived: float) -> None:
        if self.realtime:
            # The run's time zero is the platform step the conductor names (mod 256): the
            # one nearest the step this platform is at. Of a stream with no step numbers,
            # it is a count of frames after START: from the first one sent after it arrived.
            self.start.started(arg)
            last, sent_at = self.link.last_sent
            k0 = self.start.place(last if arrived < sent_at else last + 1)
            assert k0 is not None
            self.report.first_step = self.link.judge_from = self.loop.run_origin = k0
            # From step 0's tick, or START's arrival if this loop runs behind: never a tick long past.
            self.loop.arm(max(k0 * self.sc.sample_time + self._t0, arrived))
            self.emu.set_time_origin(k0 * self.sc.sample_time)
            self.events.append(f"run started at platform step {k0}")
        else:
            self.steps_to_run = arg
            self.loop.arm(self.clock.now())
            self.events.append(f"started for {arg} steps")

    def close(self) -> None:
        self.hb.stop()
        self.port.shutdown()
        self.trace.close()
        if self.late_file is not None:
            self.late_file.close()
        r = self.report
        r.latency_us, r.period_us, r.jitter_us = (
            self.latency.summary(1e6),
            self.period.summary(1e6),
            self.jitter.summary(1e6),
        )
        r.deadline_misses = self.link.deadline.misses
        r.failsafe_steps = self.loop.failsafe_steps
        r.watchdog_latches = self.loop.watchdog.latches
        r.first_watchdog_latch = self.loop.first_latch
        lockstep = [i for i in self.lockstep_book.injected.values() if i.count]
        r.faults = list(self.faults.injected.values()) + lockstep
        r.write(self.out / "plant.json")

    def _tick(self, k: int) -> None:
        """One platform period: the loop's step, then the feedback and truth frames.

        Lockstep holds those until the next step's Sensor frame is out (send_held): the
        controller's next step waits for no frame of this one. Measured in 6 paired 30 s
        runs, the step's p50 was 3-5 % shorter (at best 816 against 680 us): less than the
        two sends (about 77 us each, tools/bench/send_cpu.py) it moves, since on 2 CPUs the
        frames still take the cores the next step needs.
        """
        row = self.loop.step(k, self.clock.now())
        p = self.emu.plant
        held = self._held
        if self.sc.timing.telemetry_due(k - (self.loop.run_origin or 0)):
            held.append(("PlantTelemetry", {"TrueAngle": p.phi, "TrueRate": p.r, "Disturbance": row.disturbance}))
        # The feedback is the step's last frame: the conductor ends a lockstep run on it, so
        # every frame of the step is on the bus before its STOP.
        failsafe = ServoFeedbackStatus.FAILSAFE if row.failsafe else ServoFeedbackStatus.NORMAL
        position = self.emu.servo.position
        fb = self.binding.servo_feedback
        if fb is not None and fb.message.name != "ServoFeedback" and k % self.every_feedback == 0:
            # The rig's own feedback frame, beside hilrig's (whose status and step the conductor and monitor read).
            held.append((fb.message.name, fb.message.fill({fb.signal: fb.from_hilrig(position)}, k & 0xFF)))
        held.append(("ServoFeedback", {"Status": failsafe, "Step": k & 0xFF, "Position": position}))
        self.report.steps = k + 1
        if self.realtime:
            self.send_held()

    def send_held(self) -> None:
        """The frames a step holds back (see _tick), in their order."""
        held, self._held = self._held, []
        for name, signals in held:
            self.send(name, signals)

    def run(self) -> int:
        try:
            return self._run()
        except can.CanError as exc:
            # The bus failed under it: its servo goes to failsafe, as with no command at all.
            self.emu.servo.position = self.sc.failsafe_position
            self.outcome = Outcome.BUS_LOST
            self.events.append(f"the bus failed at step {self.report.steps}: servo to failsafe")
            raise bus_lost("plant", exc) from None

    def _run(self) -> int:
        self.report.scheduling = realtime_setup(cpu=0 if self.realtime and self.sc.timing.pin_cpus else None)
        self.port.discard_backlog()
        self.hb.state = HeartbeatState.OPERATIONAL
        if self.realtime:
            self._run_realtime()
        else:
            self._run_lockstep()
        if self.estopped:
            self.emu.servo.position = self.sc.failsafe_position
            self.outcome = Outcome.EMERGENCY_STOP
            return EXIT_ESTOP
        if self.outcome is Outcome.RUNNING:
            self.outcome = Outcome.COMPLETED
        return EXIT_OK

    def _run_realtime(self) -> None:
        dt = self.sc.sample_time
        t0 = self._t0 = self.now()
        last = None
        progress = max(1, round(5.0 / dt))
        k = 0
        while not self.stopping:
            tick = t0 + k * dt
            self.clock.wait_until(tick)
            t = self.now()
            if last is not None:
                self.period.add(t - last)
                self.jitter.add(abs(t - last - dt))
            last = t
            self.link.wake_late = t - tick
            self._tick(k)
            step, sent = self.link.last_sent  # its Sensor frame went out (then it waited for the command)
            if step == k and sent - tick > STALL_S:
                wake = LateWake(step=k, t=tick, woke_s=t - tick, late_s=sent - tick)
                keep(self.report.late_wakes, wake, file=self.late_file)
            self.hb.poll(self.now())
            k += 1
            if k % progress == 0:
                print(f"hilrig plant: streaming, t = {k * dt:6.1f} s", flush=True)

    def _run_lockstep(self) -> None:
        tm = self.sc.timing
        deadline = self.now() + tm.startup_timeout_s
        while self.steps_to_run is None and not self.stopping:
            t = self.now()
            if t > deadline:
                self.outcome = Outcome.CONDUCTOR_LOST
                raise PeerLostError(
                    f"lockstep: no START from the conductor within {tm.startup_timeout_s:g} s:"
                    " is `hilrig conductor` running on the same bus?"
                )
            self.hb.poll(t)
            self.recv(min(tm.heartbeat_s, deadline - t))
        n = self.steps_to_run or 0
        dt = self.sc.sample_time
        progress = max(1, round(5.0 / dt))
        for k in range(n):
            if self.stopping:
                self.send_held()
                return
            self._tick(k)
            self.clock.wait_until((k + 1) * dt)
            self.hb.poll(self.now())
            if (k + 1) % progress == 0:
                print(
                    f"hilrig plant: t = {(k + 1) * self.sc.sample_time:6.1f} s of {n * self.sc.sample_time:g} s",
                    flush=True,
                )
        self.send_held()  # the last step's: no Sensor frame follows it
        # Done: hold, with the servo where it is, until the conductor ends the run.
        while not self.stopping:
            self.hb.poll(self.now())
            self.recv(tm.heartbeat_s)


def sensor_every(b: Binding, m: BoundMessage) -> int:
    """Every how many platform steps the emulator sends *m*: its period over the trigger's, a whole number."""
    ratio = m.period_s / b.stream.period_s
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6:
        raise ConfigError(
            f"{b.source}: {m.name} every {m.period_s * 1000:g} ms is not a whole multiple of"
            f" {b.stream.name}'s {b.stream.period_s * 1000:g} ms: the emulator sends on its steps"
        )
    return n


def run_plant(scenario: Scenario, bus_cfg: BusConfig, mode: str, out: Path, binding: Binding | None = None) -> int:
    return run_node(PlantEmulatorNode(scenario, bus_cfg, mode, out, binding), "plant")
