"""`hilrig run`: plant, controller and logger as separate processes, and the run's report.

The nodes talk only through CAN frames. This process starts them, waits for each to say
its bus is open (a READY line, so nothing waits on a sleep), relays the plant's progress,
and at the end merges what the nodes wrote into metrics.json. Whatever happens, no child
outlives it: Ctrl-C, SIGTERM, a dead node and a crash all end in the same clean-up.
"""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from hilrig.bus import BusChoice
from hilrig.errors import (
    EXIT_ESTOP,
    EXIT_FAILED,
    EXIT_INCONCLUSIVE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EvidenceError,
    HilrigError,
)
from hilrig.faults.inject import faulted_steps
from hilrig.faults.spec import check_targets
from hilrig.nodes.common import PEER_DIED_SIGNALS, pinned_cpu
from hilrig.observe.frame_log import audit_frame_log, plant_share_from_log
from hilrig.observe.metrics import rmse_after_10s_before, tracking_metrics
from hilrig.observe.trace import SHARE_FILES, ControllerRow, PlantRow, ReferenceRow, Trace, assemble, read_share
from hilrig.observe.viewer import ViewerSpec
from hilrig.protocol import Codec
from hilrig.protocol.binding import Binding, hilrig_binding, load_binding
from hilrig.protocol.busload import bus_load, run_frames
from hilrig.rig.arming import Consent, Plan, authorize
from hilrig.run import rundir
from hilrig.run.provenance import provenance
from hilrig.run.summary import print_summary
from hilrig.safety import WatchdogLatch
from hilrig.scenario import Scenario, build_controller, load_scenario, resolve_controller_path
from hilrig.verdict.attribution import (
    RunEvidence,
    Spans,
    attribute,
    cpu_busy,
    host_latch,
    host_watchdog_latch,
    platform_spans,
    read_sentinels,
)
from hilrig.verdict.checks import (
    LatchWindow,
    RunFacts,
    Verdict,
    host_latch_reason,
    platform_latch_reason,
    run_checks,
    run_verdict,
)
from hilrig.verdict.fault_checks import fault_checks, fault_records
from hilrig.verdict.reports import ConductorReport, ControllerReport, GuardChange, Outcome, PlantReport
from hilrig.verdict.results import BusSummary, FrameTotals, Roles, RunMetrics, RunPhases, TimingSummary
from hilrig.verdict.sentinel_report import node_name

EXTERNAL = Outcome.EXTERNAL

FRAME_LOG = "frames.log"  # candump -L format: python-can, can-utils and cantools all read it
LISTENER_BATCH_MS = 20
#: Exits that are no crash: done, an emergency stop, a Ctrl-C or SIGTERM that reached the node too.
ORDERLY_EXITS = (EXIT_OK, EXIT_ESTOP, EXIT_INTERRUPTED)
#: How often the supervisor looks at its children while the run goes on.
WATCH_S = 0.02
#: A restarted monitor records from this long before its predecessor died was seen.
MONITOR_OVERLAP_S = 1.0
#: The nodes that read or write the frames a binding maps.
BOUND_NODES = ("plant", "controller", "conductor", "monitor")


@dataclass
class RunOptions:
    scenario: Path
    bus: BusChoice
    mode: str = "lockstep"
    duration: float | None = None
    controller: str | None = None
    out: Path = Path("runs/run")
    junit: Path | None = None
    slow_ms: float = 0.0
    quiet: bool = False
    viewer: ViewerSpec = field(default_factory=ViewerSpec)
    monitor: bool = True
    #: "emulator": start the plant emulator; "external": an outside platform is on the bus.
    plant: str = "emulator"
    #: "internal": start the controller node; "external": a controller ECU is on the bus.
    controller_node: str = "internal"
    #: The controller computes and logs its commands and sends none (real time only).
    dry_run: bool = False
    #: A rig's own DBC bound to hilrig's roles (a YAML path); None: hilrig's own DBC.
    binding: Path | None = None
    #: The operator's say before a real bus is armed (hilrig.rig.arming); none by default: it refuses.
    consent: Consent = field(default_factory=Consent)


def _nice(pid: int) -> int | None:
    """The nice value of process *pid* (None off Unix, or once it is gone)."""
    try:
        return os.getpriority(os.PRIO_PROCESS, pid)
    except (AttributeError, OSError):
        return None


@dataclass
class ChildProcess:
    name: str
    proc: subprocess.Popen[str]
    lines: queue.Queue[str | None] = field(default_factory=queue.Queue)
    #: When it said READY (time.monotonic()): its bus open, its start-up over.
    ready_at: float | None = None
    #: Its nice value when it said READY (its priority set by then); None where it cannot be read.
    nice: int | None = None

    def pump(self, echo: IO[str] | None) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith(f"READY {self.name}"):
                self.ready_at = time.monotonic()
                self.nice = _nice(self.proc.pid)
            if echo is not None and not line.startswith("READY"):
                echo.write(line)
                echo.flush()
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def wait_ready(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self.lines.get(timeout=max(deadline - time.monotonic(), 0.0))
            except queue.Empty:
                raise HilrigError(f"{self.name} node did not open its bus within {timeout:g} s") from None
            if line is None:
                raise HilrigError(f"{self.name} node exited at start-up (exit code {self.proc.wait()})")
            if line == f"READY {self.name}":
                return


def bus_load_figures(sc: Scenario, bitrate: int, binding: Binding | None = None) -> dict[str, Any]:
    frames = run_frames(sc.sample_time, sc.timing.heartbeat_s, binding, sc.timing.telemetry_every)
    load = bus_load(frames, bitrate)
    return {"bitrate": bitrate, "frames_per_s": sum(f.rate_hz for f in frames), "worst_case_load": load}


class Orchestrator:
    def __init__(self, opts: RunOptions) -> None:
        self.opts = opts
        self.sc = load_scenario(opts.scenario)
        self.controller_path = resolve_controller_path(opts.controller or self.sc.controller, self.sc.base_dir)
        self.controller = build_controller(self.sc, opts.controller)  # fail fast on a bad controller
        if opts.plant == "external" and opts.mode == "lockstep":
            raise HilrigError(
                "--plant external needs --mode realtime: an outside platform streams at its own rate"
                " and does not wait for commands, so it cannot be held in lockstep"
            )
        if opts.dry_run and (opts.mode == "lockstep" or opts.controller_node == "external"):
            raise HilrigError(
                "--dry-run needs --mode realtime and hilrig's controller: in lockstep the platform waits for"
                " commands a dry run never sends, and an outside controller is not hilrig's to hold back"
            )
        self.binding = load_binding(opts.binding) if opts.binding is not None else hilrig_binding()
        if opts.mode == "lockstep" and self.binding.timer:
            raise HilrigError(
                f"--binding {opts.binding}: trigger: timer runs the controller on its own clock, and lockstep"
                " runs it on the platform's frames: use --mode realtime, or name the sensor message that"
                f" triggers a step ({self.binding.yaw_angle.message.name}, say)"
            )
        if opts.mode == "lockstep" and not self.binding.lockstep_capable:
            raise HilrigError(
                f"--binding {opts.binding}: lockstep pairs each command with its sensor frame, and each step"
                f" with its reference, by step, and {self.binding.stream.name},"
                f" {self.binding.servo_command.message.name} or {self.binding.reference.message.name} carries none:"
                " use --mode realtime (or bind a step signal with `step:`)"
            )
        if opts.binding is not None:
            Codec(binding=self.binding)  # a clash with hilrig's own DBC is found here, before any node starts
        check_targets(self.sc.faults, self.binding, opts.mode, f"scenario {self.sc.name!r}")
        self.plan = Plan.of(
            self.sc,
            opts.bus.config,
            self.binding,
            str(opts.binding) if opts.binding is not None else None,
            self.controller if opts.controller_node == "internal" else None,
            plant=opts.plant,
            dry_run=opts.dry_run,
        )
        self.out = opts.out  # cleared and made by run(), once the bus may be armed
        self.nodes: list[ChildProcess] = []
        self.events: list[str] = []  # what the supervisor saw and did: dead nodes, restarts
        self.t0 = time.monotonic()
        self.crashed_at: float | None = None
        self.recording_id = f"hilrig-{uuid.uuid4()}"  # every monitor of the run records under it
        self.monitor_restarts = 0
        self.ended_at = 0.0
        self.conductor_spawned_at: float | None = None
        self.conductor_exit_at: float | None = None

    def _spawn(self, name: str, args: list[str], on_bus: bool = True) -> ChildProcess:
        cmd = [sys.executable, "-m", "hilrig", *args]
        if on_bus:
            cmd += ["--bus-json", self.opts.bus.config.model_dump_json()]
        if name in BOUND_NODES and self.opts.binding is not None:
            cmd += ["--binding", str(self.binding.source)]
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env)
        node = ChildProcess(name, proc)
        echo = None if self.opts.quiet else sys.stdout
        threading.Thread(target=node.pump, args=(echo,), daemon=True).start()
        self.nodes.append(node)
        return node

    def watch(self, conductor: ChildProcess) -> int:
        """Until the conductor ends the run; a node that dies meanwhile is dealt with at once.

        The plant or the controller: the conductor is told (PEER_DIED_SIGNALS) and ends the
        run within a poll, where its silence timeout would take up to lockstep_timeout_s.
        The logger: restarted, appending to the frame log; the gap is the audit's to find.
        The monitor: its recording is kept as it is, and it is restarted into a recording file
        of its own under the same recording id, so the viewer shows one recording.
        """
        seen: set[int] = set()
        while (code := conductor.proc.poll()) is None:
            for n in list(self.nodes):
                rc = n.proc.poll()
                if n is conductor or rc is None or id(n) in seen or rc in ORDERLY_EXITS:
                    continue
                seen.add(id(n))
                self.events.append(f"{n.name} died (exit code {rc}) {time.monotonic() - self.t0:.2f} s into the run")
                self.crashed_at = self.crashed_at or time.monotonic()
                if n.name in PEER_DIED_SIGNALS:
                    conductor.proc.send_signal(PEER_DIED_SIGNALS[n.name])
                elif n.name == "logger":
                    self._restart_logger()
                elif n.name == "monitor":
                    self._restart_monitor()
            time.sleep(WATCH_S)
        return code

    def _restart_logger(self) -> None:
        log = self._spawn("logger", ["log", str(self.out / FRAME_LOG), "--append", *self._listener_args()])
        try:
            log.wait_ready(self.sc.timing.startup_timeout_s)
        except HilrigError as exc:
            # A logger that cannot start again (the bus itself failed, say) must not cost the
            # run its report: the log so far is kept, and the event says why it ends early.
            self.events.append(f"logger could not be restarted ({exc}): the frame log ends here")
            return
        self.events.append("logger restarted, appending to the frame log: frames meanwhile are missing from it")

    def _monitor_args(self, recording: str, viewer: ViewerSpec, *extra: str) -> list[str]:
        scen = str(self.opts.scenario)
        return [
            "monitor",
            *("--out", str(self.out), "--scenario", scen, "--recording", recording),
            *("--recording-id", self.recording_id),
            *viewer.argv(),
            *self._listener_args(),
            *extra,
        ]

    def _restart_monitor(self) -> None:
        self.monitor_restarts += 1
        name = f"recording.{self.monitor_restarts + 1}.rrd"
        v = self.opts.viewer
        # The viewer the first monitor spawned or served outlives it: the new one streams to it.
        viewer = v if v.kind == "none" else ViewerSpec("connect", v.url, v.grpc_port, v.web_port)
        # It takes up the run from the frame log, and records the last second before the death
        # from there: the dead monitor flushed its recording every 0.25 s at most.
        since = time.time() - MONITOR_OVERLAP_S  # the death was seen within WATCH_S
        resume = ("--resume-from", str(self.out / FRAME_LOG), "--record-from", f"{since:.6f}")
        mon = self._spawn("monitor", self._monitor_args(name, viewer, *resume))
        try:
            mon.wait_ready(self.sc.timing.startup_timeout_s)
        except HilrigError as exc:
            self.events.append(f"monitor could not be restarted ({exc}): the recording ends here")
            return
        self.events.append(f"monitor restarted, recording to {name} under the same recording id")

    def _listener_args(self) -> list[str]:
        """Listeners read in 20 ms batches (their kernel buffers hold the frames), so they do
        not wake at each of the rig's frames on the cores the loop needs; in real time they
        also run at lower priority, the logger too.

        At nice 10 the logger falls behind at 1 kHz with the CPUs 100 % busy, until its 16 MB
        receive buffer (20 000 frames, 5 s there) overflows: 3 of 6 runs of 10 s logged 6 to
        15 counter gaps, which the audit reports and fails. At the loop's priority, 0 of 3 did
        (for about 8 % more deadline misses, all the host's). Tried twice, it was taken back
        twice: first for the VM's rate test, which failed with the logger niced too and no
        longer judges the emulator's throughput; then (12-21) because the full CI with it
        failed two real-time tests here, 9 transport misses in the controller-stall test
        (limit 4) and a timer run a tick short, which the CIs with it niced did not. One run
        each way: not settled, so the logger yields as before.
        """
        low = self.opts.mode == "realtime"
        return ["--batch-ms", str(LISTENER_BATCH_MS), *(["--background"] if low else [])]

    def stop_all(self, grace: float = 5.0) -> None:
        for n in self.nodes:
            if n.proc.poll() is None:
                n.proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + grace
        for n in self.nodes:
            try:
                n.proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                n.proc.kill()
                n.proc.wait()

    def _open(self) -> None:
        """Before any node joins the bus, and before the run directory is cleared: on a real
        bus, the probe and the operator's consent (a refused run keeps the last one's results)."""
        o, sc = self.opts, self.sc
        load = bus_load_figures(sc, o.bus.config.bitrate, self.binding)
        if not o.quiet:
            print(f"hilrig run: bus {o.bus.config.interface} {o.bus.config.channel or ''} ({o.bus.reason})")
        reach = authorize(self.plan, o.consent)
        self.out = rundir.prepare(o.out, fresh=True)
        if reach.real and not o.quiet:
            said = "a dry run: nothing is commanded" if o.dry_run else "armed with the operator's consent"
            print(f"hilrig run: a real bus ({reach.why}): {said}")
        if not o.quiet:
            print(
                f"hilrig run: {load['frames_per_s']:.0f} frames/s, worst-case bus load "
                f"{load['worst_case_load']:.1%} at {load['bitrate'] / 1000:g} kbit/s"
            )
        config = rundir.resolved_config(
            sc, self.controller, mode=o.mode, bus=o.bus.config.model_dump(mode="json"), bus_reason=o.bus.reason
        )
        rundir.write_config(self.out, config)

    def run(self) -> int:
        o, sc = self.opts, self.sc
        scen = str(o.scenario)
        self._open()
        t0 = self.t0 = time.monotonic()
        codes: dict[str, int | None] = {}
        try:
            # Listen-only nodes and the controller first, then (real time) the stall sentinels,
            # then the platform (which streams at once in real time: the frame log has its
            # first frame), then the conductor, which waits for both and runs the timeline.
            background = self._listener_args()
            starting = [self._spawn("logger", ["log", str(self.out / FRAME_LOG), *background])]
            if o.monitor:
                starting.append(self._spawn("monitor", self._monitor_args("recording.rrd", o.viewer)))
            if o.controller_node == "internal":
                ctl_args = ["controller", scen, "--out", str(self.out)]
                if o.controller:
                    ctl_args += ["--controller", o.controller]
                if o.slow_ms:
                    ctl_args += ["--slow-ms", str(o.slow_ms)]
                if o.dry_run:
                    ctl_args += ["--dry-run"]
                starting.append(self._spawn("controller", ctl_args))
            for node in starting:
                node.wait_ready(sc.timing.startup_timeout_s)
            if o.mode == "realtime":
                # Watches the host for stalls, so that a miss it caused is not blamed on the
                # controller: beside each pinned loop, where they are pinned (hilrig.nodes.sentinel).
                # Once the listeners and the controller are up, and before the platform and the
                # conductor, so that it sees the whole run: its 1 kHz wakes cost little here,
                # but under the VM's emulation the logger and the controller took 48-60 s to
                # start beside two of them, against 15-23 s in a lockstep run, which has none.
                sentinels = [
                    self._spawn(sentinel.name, ["sentinel", "--out", str(self.out), *sentinel.args], on_bus=False)
                    for sentinel in _sentinels(sc.timing.pin_cpus and sc.timing.pinned_sentinels)
                ]
                for node in sentinels:
                    node.wait_ready(sc.timing.startup_timeout_s)
            if o.plant == "emulator":
                # Before the conductor is spawned, not with it: started together, the run began
                # within a few steps of the platform's first frame, and in one CI run of three
                # the controller's input guard latched on a host stall at run step 35, before
                # the platform's loop had run for long. (Together, they saved about 1 s a run.)
                plant_args = ["plant", scen, "--mode", o.mode, "--out", str(self.out)]
                if o.consent.emulator_on_real_bus:
                    plant_args += ["--emulator-on-real-bus"]
                self._spawn("plant", plant_args).wait_ready(sc.timing.startup_timeout_s)
            cond_args = ["conductor", scen, "--mode", o.mode, "--out", str(self.out), "--supervised", "--authorized"]
            if o.duration is not None:
                cond_args += ["--duration", str(o.duration)]
            if o.controller_node == "internal":
                cond_args += ["--controller-watched"]  # its death is signalled: a silence may be a stall
            conductor = self._spawn("conductor", cond_args)
            self.conductor_spawned_at = time.monotonic()
            codes["conductor"] = self.watch(conductor)
            self.conductor_exit_at = time.monotonic()
            # The conductor's STOP ends every other node; give them a moment to flush. The
            # sentinel is not on the bus: it is told to stop, and writes what it saw.
            for n in self.nodes:
                if n.name.startswith("sentinel"):
                    n.proc.send_signal(signal.SIGTERM)
            for n in self.nodes:
                if n.name != "conductor":
                    try:
                        codes[n.name] = n.proc.wait(timeout=5.0)
                    except subprocess.TimeoutExpired:
                        codes[n.name] = None
        except KeyboardInterrupt:
            print("hilrig run: interrupted: stopping the nodes", file=sys.stderr)
            self.stop_all()
            self.ended_at = time.monotonic()
            self.report(time.monotonic() - t0, codes, interrupted=True)
            return EXIT_INTERRUPTED
        finally:
            self.stop_all()
            self.ended_at = time.monotonic()
        return self.report(time.monotonic() - t0, codes)

    def _reports(self, codes: dict[str, int | None]) -> tuple[ConductorReport, PlantReport, ControllerReport]:
        o = self.opts
        cond = ConductorReport.read(self.out / "conductor.json")
        plant = PlantReport.read(self.out / "plant.json") if o.plant == "emulator" else PlantReport(outcome=EXTERNAL)
        ctl = (
            ControllerReport.read(self.out / "controller.json")
            if o.controller_node == "internal"
            else ControllerReport(outcome=EXTERNAL)
        )
        for name, rep in (("conductor", cond), ("plant", plant), ("controller", ctl)):
            code = codes.get(name)
            if code not in (0, None) and rep.outcome in (Outcome.RUNNING, Outcome.MISSING):
                rep.outcome = Outcome.DIED
                rep.events.append(f"exit code {code}")
        return cond, plant, ctl

    def trace(self, cond: ConductorReport, plant: PlantReport) -> Trace:
        """The run's trace, from the nodes' shares (a share cut short by a crash is read up to its end)."""
        o, out = self.opts, self.out
        if o.plant == "emulator":
            plant_rows = _share(out, PlantRow)
            first = plant.first_step
            if o.mode == "realtime" and plant.outcome in (Outcome.MISSING, Outcome.DIED):
                # The emulator died before it could say where the run began: the frame log
                # says it (its steps count from the emulator's first frame, as the share's do).
                first = plant_share_from_log(out / FRAME_LOG, cond.first_step, self.binding)[1]
        else:
            plant_rows, first = plant_share_from_log(out / FRAME_LOG, cond.first_step, self.binding)
        return assemble(
            plant_rows,
            _share(out, ReferenceRow),
            _share(out, ControllerRow),
            self.sc.sample_time,
            first,
            cond.steps_planned,
        )

    def phases(self, cond: ConductorReport) -> RunPhases:
        """Where the run's wall time went, up to now (hilrig.verdict.results.RunPhases)."""
        t0 = self.t0

        def since(t: float | None) -> float | None:
            return None if t is None else round(t - t0, 3)

        ready = sorted((n.ready_at, n.name) for n in self.nodes if n.ready_at is not None)
        return RunPhases(
            ready_s={name: round(t - t0, 3) for t, name in ready},
            nice={n.name: n.nice for n in self.nodes if n.nice is not None},
            conductor_spawned_s=since(self.conductor_spawned_at),
            started_s=since(cond.started_at),  # the conductor's clock is CLOCK_MONOTONIC too
            conductor_exit_s=since(self.conductor_exit_at),
            stopped_s=since(self.ended_at or None),
            report_s=round(time.monotonic() - self.ended_at, 3) if self.ended_at else None,
        )

    def report(self, elapsed: float, codes: dict[str, int | None], interrupted: bool = False) -> int:
        o, sc = self.opts, self.sc
        cond, plant, ctl = self._reports(codes)
        trace = self.trace(cond, plant)
        tracking: dict[str, Any] = {}
        if len(trace):
            trace.write_csv(self.out / "trace.csv")
            tracking = tracking_metrics(trace)
            from hilrig.observe.figure import plot_run

            plot_run(trace, self.out / "figure.png", f"{sc.name}: {self.controller.type_name}, {o.mode} over CAN")
        bus = o.bus.config
        # The deadline's misses: as the bus's response times showed them, or, for a controller
        # on its own timer (whose commands answer no frame), as its ticks did.
        timer = o.mode == "realtime" and cond.controller_timer
        miss_count = ctl.tick_miss_count if timer else cond.responses.deadline_misses
        metrics = RunMetrics(
            scenario=sc.name,
            mode=o.mode,
            controller=self.controller.type_name,
            roles=Roles(plant=o.plant, controller=o.controller_node),
            dry_run=o.dry_run,
            binding=str(o.binding) if o.binding is not None else "hilrig",
            bus=BusSummary(
                interface=bus.interface,
                channel=bus.channel,
                reason=o.bus.reason,
                **bus_load_figures(sc, bus.bitrate, self.binding),
            ),
            provenance=provenance(self.opts.scenario, self.controller_path, bus),
            tracking=tracking,
            timing=TimingSummary(
                cycles=cond.steps,
                cycles_planned=cond.steps_planned,
                latency_us=plant.latency_us,
                period_us=plant.period_us,
                jitter_us=plant.jitter_us,
                deadline_misses=miss_count if o.mode == "realtime" else plant.deadline_misses,
                response_us=cond.responses.response_us,
                platform_deadline_misses=plant.deadline_misses if o.plant == "emulator" else None,
                controller_compute_us=ctl.compute_us,
                failsafe_steps=plant.failsafe_steps,
                max_unanswered=cond.max_unanswered,
            ),
            frames=FrameTotals.of(
                {"plant": plant.frames, "controller": ctl.frames, "conductor": cond.frames},
                audit_frame_log(self.out / FRAME_LOG, self.binding),
            ),
            conductor=cond,
            plant=plant,
            controller_node=ctl,
            exit_codes=codes,
            wall_time_s=elapsed,
            interrupted=interrupted,
            events=self.events,
            crash_to_end_s=None if self.crashed_at is None else self.ended_at - self.crashed_at,
        )
        attribution = host = platform = before_latch = None
        evidence_error: str | None = None
        if o.mode == "realtime":
            sentinels = read_sentinels(self.out)
            external = o.controller_node == "external"
            try:
                evidence = RunEvidence.read(
                    self.out, "controller" if timer else "conductor", miss_count, None if external else ctl, sentinels
                )
            except EvidenceError as exc:
                evidence_error, evidence = str(exc), None
                metrics.events.append(evidence_error)
            if evidence is not None:
                attribution = attribute(
                    evidence.misses,
                    evidence.steps,
                    evidence.host,
                    sc.timing.deadline_s,
                    sc.sample_time,
                    external=external,
                    timer=timer,
                )
                metrics.timing.misses_by_cause = attribution.as_dict()
                metrics.timing.misses_excused_by = attribution.excused_by
            metrics.timing.host_stalls = sum(len(r.stalls) for r in sentinels) if sentinels else None
            if cond.started_at is not None:
                metrics.timing.cpu_busy = cpu_busy(sentinels, cond.started_at, cond.ended_at or cond.started_at)
            sensor_faulted = faulted_steps(sc.faults, sc.sample_time, "Sensor")
            try:
                platform_side = platform_spans(self.out, sentinels)
            except EvidenceError as exc:
                metrics.events.append(f"{exc}: no latch is excused")
                platform_side = Spans()
            host = host_latch(ctl.guard, platform_side, sc.guard.hold_s, sensor_faulted, sc.sample_time)
            if host is not None:
                metrics.events.append(host_latch_reason(host, sc.sample_time))  # metrics holds its own copy
            command_faulted = faulted_steps(sc.faults, sc.sample_time, "ServoCommand")
            platform = host_watchdog_latch(
                plant.first_watchdog_latch,
                evidence.host if evidence is not None else Spans(),
                sc.timing.watchdog_s,
                lambda j: sensor_faulted(j) or command_faulted(j),  # no sensor frame, no command
                sc.sample_time,
            )
            if platform is not None:
                metrics.events.append(platform_latch_reason(platform, sc.sample_time))
            before_latch = _before_latch(trace, host, platform, sc.sample_time)
        checks = run_checks(
            sc,
            RunFacts(
                cond,
                plant,
                ctl,
                metrics.frames,
                metrics.timing,
                tracking,
                attribution,
                o.dry_run,
                host,
                platform,
                evidence_error,
                before_latch,
            ),
        )
        if sc.faults:
            metrics.faults = fault_records(sc, cond, plant, ctl, trace)
            checks += fault_checks(sc, metrics.faults, host)
        metrics.checks = [c.result() for c in checks]
        verdict = Verdict.FAIL if interrupted else run_verdict(checks)
        metrics.verdict = verdict.value
        metrics.verdict_reasons = [
            f"{c.name}: {c.detail}" for c in checks if c.verdict in (Verdict.FAIL, Verdict.INCONCLUSIVE)
        ]
        if interrupted:
            metrics.verdict_reasons.append("interrupted")
        metrics.passed = verdict is Verdict.PASS
        metrics.phases = self.phases(cond)
        rundir.write_metrics(self.out, metrics.model_dump(mode="json"))
        if o.junit is not None:
            from hilrig.run.junit import write_junit

            write_junit(o.junit, f"hilrig.{sc.name}.{o.mode}", checks, elapsed)
        print_summary(metrics, checks, self.out)
        return {Verdict.PASS: EXIT_OK, Verdict.INCONCLUSIVE: EXIT_INCONCLUSIVE}.get(verdict, EXIT_FAILED)


def _before_latch(
    trace: Trace, host: GuardChange | None, platform: WatchdogLatch | None, dt: float
) -> LatchWindow | None:
    """Tracking before the first latch the host's stalls explain (the controller's or the platform's), if any."""
    latches = [(g.step * dt, host_latch_reason(g, dt)) for g in (host,) if g is not None]
    latches += [(w.step * dt, platform_latch_reason(w, dt)) for w in (platform,) if w is not None]
    if not latches or not len(trace):
        return None
    at, reason = min(latches)
    rmse, seconds = rmse_after_10s_before(trace, at)
    return LatchWindow(at_s=at, rmse_deg=rmse, seconds=seconds, reason=reason)


@dataclass(frozen=True)
class SentinelNode:
    name: str
    args: list[str]


def _sentinels(pinned: bool) -> list[SentinelNode]:
    """The sentinels of a real-time run: one per CPU a loop is pinned to, else one, unpinned."""
    cpus = sorted({c for c in (pinned_cpu(0), pinned_cpu(1)) if c is not None}) if pinned else []
    return [SentinelNode(node_name(c), ["--cpu", str(c)]) for c in cpus] or [SentinelNode(node_name(None), [])]


def _share(out: Path, row_type: type) -> dict[str, Any]:
    path = out / SHARE_FILES[row_type]
    return read_share(path) if path.exists() else {}
