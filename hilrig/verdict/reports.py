"""What each node reports at the end of its run: typed, written as JSON, read back by the supervisor.

Pydantic models, so that the file a node writes and the object the supervisor reads are
the same type, and a report that is missing (a node killed before it wrote one) is a
default report with outcome MISSING, not a dict of fallback values.
"""

from __future__ import annotations

import enum
import math
import time
from pathlib import Path
from typing import Self

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from hilrig.faults.inject import Injected
from hilrig.protocol.health import FrameHealth
from hilrig.safety import ArmEvent, WatchdogLatch
from hilrig.verdict.evidence import FLOAT, INT, Layout


class Outcome(enum.StrEnum):
    RUNNING = "running"
    COMPLETED = "completed"
    INTERRUPTED = "interrupted"
    CONTROLLER_LOST = "controller_lost"
    PLANT_LOST = "plant_lost"
    CONDUCTOR_LOST = "conductor_lost"
    EMERGENCY_STOP = "emergency_stop"
    BUS_LOST = "bus_lost"  # the bus failed under it: the same safe state as an emergency stop
    ABORTED = "aborted"
    MISSING = "missing"  # the node wrote no report: killed, or never started
    DIED = "died"  # the process ended with an error before it could say more
    EXTERNAL = "external"  # not ours: an outside platform or controller ECU


class Summary(BaseModel):
    """p50/p99/max of one quantity; None where there were no samples."""

    p50: float | None = None
    p99: float | None = None
    max: float | None = None
    count: int = 0


class Stats:
    """Samples of one quantity, summarised as p50/p99/max, in memory that does not grow with the run.

    Values go into log-spaced bins 0.5 % wide (as HdrHistogram does), so an hour at 1 kHz
    (3.6 million samples) costs a few hundred bins, not a list of every sample. The
    percentiles are then good to 0.5 %; the maximum and the count are exact.
    """

    #: Relative width of a bin.
    RESOLUTION = 0.005
    _LOG = math.log1p(RESOLUTION)

    def __init__(self) -> None:
        self.bins: dict[int, int] = {}
        self.count = 0
        self.max = -math.inf

    def add(self, v: float) -> None:
        # Values <= 0 (a latency of zero) share one bin below every positive one.
        key = math.floor(math.log(v) / self._LOG) if v > 0.0 else -(1 << 30)
        self.bins[key] = self.bins.get(key, 0) + 1
        self.count += 1
        if v > self.max:
            self.max = v

    def quantile(self, q: float) -> float:
        """The value below which a fraction *q* of the samples lie (the centre of its bin)."""
        rank = q * (self.count - 1)
        seen = 0
        for key in sorted(self.bins):
            seen += self.bins[key]
            if seen > rank:
                if key == -(1 << 30):
                    return 0.0
                return min(math.exp((key + 0.5) * self._LOG), self.max)
        return self.max

    def summary(self, scale: float = 1.0) -> Summary:
        if not self.count:
            return Summary()
        return Summary(
            p50=self.quantile(0.5) * scale, p99=self.quantile(0.99) * scale, max=self.max * scale, count=self.count
        )


class NodeReport(BaseModel):
    model_config = ConfigDict(extra="forbid")

    outcome: Outcome = Outcome.MISSING
    scheduling: str = ""
    frames: FrameHealth = Field(default_factory=FrameHealth)
    #: What the node sent, by message: its transmit log, checked against the DBC's transmitters.
    sent: dict[str, int] = Field(default_factory=dict)
    #: CPU time the process used, user and system, seconds.
    cpu_s: float = 0.0
    events: list[str] = Field(default_factory=list)

    def write(self, path: Path) -> None:
        """Written to a temporary file and renamed, so a reader never sees half a report.

        The process's CPU time is taken here, at the end of its run.
        """
        self.cpu_s = time.process_time()
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(self.model_dump_json(indent=2) + "\n")
        tmp.replace(path)

    @classmethod
    def read(cls, path: Path) -> Self:
        """The report in *path*, or a MISSING one when there is none (or it cannot be read)."""
        try:
            return cls.model_validate_json(path.read_text())
        except (OSError, ValidationError):
            return cls()


class DeadlineMiss(BaseModel):
    """One step whose command was late or missing, as the platform saw it."""

    step: int
    t_sent: float  # host monotonic clock (time.perf_counter), the Sensor frame's send
    latency_s: float | None  # None: no command at all within the deadline
    wake_late_s: float  # how late the emulator's own loop woke for this step


#: A step whose own span (its frame's arrival to its command's send) took more than this share
#: of the deadline is recorded (StepTiming); a miss whose step took less is not the controller's.
SLOW_SHARE = 0.5


class StepTiming(BaseModel):
    """One step the controller took long over, timed once: arrival, law begin and end, send.

    Written when its span passed SLOW_SHARE of the deadline. *runq_s* is the kernel's count
    of the time its thread waited, runnable, for a CPU, from the read that returned its
    frame to its send (hilrig.nodes.runqueue); None where the kernel does not count it.
    """

    step: int  # 8-bit, as the frame carried it
    arrived: float  # host monotonic clock: its frame in the controller's socket, or its tick when due
    law_begin: float
    law_end: float
    sent: float | None  # None: its command was not sent (superseded: the next sample was queued)
    runq_s: float | None
    #: Its thread ran at SCHED_OTHER when it was recorded: below the sentinel, whose late wakes
    #: are then not of its making. A controller at a real-time priority gets no sentinel evidence.
    sched_other: bool = True


class GuardChange(BaseModel):
    """The controller's input guard changed state at run step *step*."""

    step: int
    state: str  # ok, hold, latched
    cause: str | None  # missing, implausible; None on recovery
    command: float
    held: float
    silence_ms: float = 0.0  # since the stalest value the step needs came (the trigger's, or a gyro's own)
    late_ms: float = 0.0  # how long after it was due its step ran (real time; 0 in lockstep)
    t: float | None = None  # when its step ran, host monotonic clock (real time: to set beside the host's stalls)


class LateWake(BaseModel):
    """A step of a node's own loop whose frame went out late: a stall of its host.

    The platform emulator's step is due at its tick; it wakes, steps its physics and sends
    its Sensor frame (a send costs 77 us median here, tools/bench/send_cpu.py). Sent more
    than 1 ms after the tick, it woke late or was held up in its step (in the send, the
    frame delivered to some sockets and not yet to the others): the host did not run it.
    """

    step: int  # the node's own step (the platform's from its start, not the run's)
    t: float  # when the step was due, host monotonic clock (the sentinel's and the controller's)
    #: How long after that its loop woke, and its Sensor frame was sent: the frame went onto
    #: the bus between the two (a capture's stamp on the tick's grid falls in this window).
    woke_s: float
    late_s: float


def layout_of(model: type[BaseModel], kind: str) -> Layout:
    """The record of one event model in its evidence file (hilrig.verdict.evidence): its fields, in order.

    Each int or bool field an integer, each float one (optional or not) a float; a field of
    any other type cannot be a record's.
    """
    fields = []
    for name, f in model.model_fields.items():
        if f.annotation in (int, bool):
            fields.append((name, INT))
        elif f.annotation in (float, float | None):
            fields.append((name, FLOAT))
        else:
            raise TypeError(f"{model.__name__}.{name}: a {f.annotation} cannot go in an evidence record")
    return Layout(kind, tuple(fields))


#: The evidence files' records of the events attribution reads (hilrig.verdict.attribution).
MISSES = layout_of(DeadlineMiss, "misses")
STEPS = layout_of(StepTiming, "steps")
LATE_WAKES = layout_of(LateWake, "late_wakes")


class PlantReport(NodeReport):
    mode: str = ""
    steps: int = 0
    #: The platform step at which the conductor started the run (real time; 0 in lockstep).
    first_step: int = 0
    latency_us: Summary = Field(default_factory=Summary)
    period_us: Summary = Field(default_factory=Summary)
    jitter_us: Summary = Field(default_factory=Summary)
    deadline_misses: int = 0
    misses: list[DeadlineMiss] = Field(default_factory=list)
    failsafe_steps: int = 0
    #: Run cycles not judged against the deadline because the rig's own fault broke them.
    fault_cycles: int = 0
    #: Times a loss of commands latched the platform's failsafe after the run began.
    watchdog_latches: int = 0
    #: The first of them in the run: where, when and after how long a silence.
    first_watchdog_latch: WatchdogLatch | None = None
    faults: list[Injected] = Field(default_factory=list)
    #: Real time: its steps that woke later than the sentinel's stall threshold. The sentinel
    #: alone does not see a stall of this process: with the platform stopped, its frames stop.
    late_wakes: list[LateWake] = Field(default_factory=list)


class ControllerReport(NodeReport):
    controller: str = ""
    commands: int = 0
    compute_us: Summary = Field(default_factory=Summary)
    sensor_interval_us: Summary = Field(default_factory=Summary)
    missing_reference: int = 0
    #: A rig's reference with no step: steps that took one older than its max age (held).
    stale_reference: int = 0
    #: The CPU its real-time loop was pinned to (None: not pinned), where a stall sentinel watched it.
    cpu: int | None = None
    #: Steps it recorded as slow (StepTiming, all in its evidence file).
    slow_steps: int = 0
    #: It started a process of its own (the law's helper, a flush): what that ran on its CPU
    #: cannot be told from the host's, so no host evidence excuses any of its misses.
    own_processes: bool = False
    #: Control frames (RunControl, OperatorControl) ignored for a value outside their DBC table, by message.
    ignored_control: dict[str, int] = Field(default_factory=dict)
    #: Every change of its arming state: `{"t": ..., "state": "estopped", "source": "operator"}`.
    arming: list[ArmEvent] = Field(default_factory=list)
    #: Samples the guard did not feed to the law: missing, stale, corrupt or implausible.
    bad_samples: int = 0
    guard: list[GuardChange] = Field(default_factory=list)
    #: Real time: periods whose frame never came, seen from the gap in the stream's steps
    #: when the next frame came before the timer gave up on them (this process woke late).
    gap_periods: int = 0
    #: Real time: steps whose command was not sent, being late with the next sample already
    #: queued (the law took their sample; ControllerNode._superseded).
    superseded: int = 0
    faults: list[Injected] = Field(default_factory=list)
    #: `trigger: timer`: the steps its own timer ran, and those that missed the deadline (how
    #: late the tick fired plus the step's compute), as the platform's misses are recorded.
    ticks: int = 0
    #: When its first tick of them was due (host monotonic clock): ticks + tick_regrid_s /
    #: period span from there to its disarm, whenever its first frame came.
    first_tick_due: float | None = None
    tick_misses: list[DeadlineMiss] = Field(default_factory=list)
    tick_miss_count: int = 0
    #: The time ticks late by a period or more lost: the grid starts again from the late one,
    #: and the ticks it passed are not run (ticks + tick_regrid_s / period is the periods armed).
    tick_regrid_s: float = 0.0
    #: How many times the grid started again so: each puts the count of its ticks up to a
    #: period off the time it took (the new grid's phase is the late tick's).
    tick_regrids: int = 0


class BusResponses(BaseModel):
    """The run's response times as the conductor saw them on the bus (hilrig.nodes.responses)."""

    #: Sensor frame's arrival to its first ServoCommand's, both on the conductor's socket.
    response_us: Summary = Field(default_factory=Summary)
    judged: int = 0  # run steps judged against the deadline
    unjudged: int = 0  # run steps the rig's own faults broke: their fault records tell them
    #: Run steps commanded before their Sensor frame arrived: the platform sent it late, and
    #: the controller commanded on its own timer. Not judged: the platform's lateness.
    sensor_late: int = 0
    #: Run steps left unanswered once the controller said it had disarmed itself (its
    #: heartbeat): not misses of its compute or of the transport; the run's end says why.
    after_disarm: int = 0
    deadline_misses: int = 0
    misses: list[DeadlineMiss] = Field(default_factory=list)


class CheckResult(BaseModel):
    """One pass/fail check of a run, as written (hilrig.verdict.checks.Check)."""

    name: str
    verdict: str
    passed: bool
    detail: str


class BusTracking(BaseModel):
    """Tracking as the bus showed it: the platform's own angle sensor against the conductor's reference.

    What a test sequencer on the real rig can judge, where no one knows the true angle.
    None where the figure does not exist (no sample, or none after 10 s).
    """

    samples: int = 0
    rmse_deg: float | None = None
    rmse_after_10s_deg: float | None = None
    max_abs_error_after_10s_deg: float | None = None


class PlatformStatus(BaseModel):
    """The platform's failsafe status as its frames said it (the binding's servo_status), in run seconds."""

    #: The status message heard (empty: the binding names none).
    message: str = ""
    frames: int = 0
    #: [start, end] of each span it said failsafe; end None: still in failsafe at the run's end.
    failsafe_spans: list[tuple[float, float | None]] = Field(default_factory=list)
    #: [start, end] of each span it said nothing for longer than the platform's silence bound.
    silent_spans: list[tuple[float, float]] = Field(default_factory=list)


class ConductorReport(NodeReport):
    mode: str = ""
    #: The controller runs on its own timer (the binding's `trigger: timer`): its commands
    #: answer no frame, so the bus's response times judge no deadline; its own ticks do.
    controller_timer: bool = False
    #: The platform's step at which the run's time zero is (0 in lockstep).
    first_step: int = 0
    steps_planned: int = 0
    #: Run steps the platform completed: sensor frames of the run that the conductor heard.
    steps: int = 0
    #: Real time, the commands it heard; lockstep, the controller's telemetry frames (one
    #: each `timing.telemetry_every` steps), the last of its frames in a step.
    commands_seen: int = 0
    references_sent: int = 0
    #: Longest stretch of the run's sensor frames that no command answered.
    max_unanswered: int = 0
    #: Silences of a live controller held rather than lost (real time, hilrig run; timing.peer_stall_s).
    controller_silences: int = 0
    #: The bus faults it injected (error frames, a babbling ID).
    faults: list[Injected] = Field(default_factory=list)
    #: Real time: the loop's response times as the bus showed them, the deadline's verdict.
    responses: BusResponses = Field(default_factory=BusResponses)
    #: Real time: when it sent START and when the run ended, on the host's monotonic clock.
    started_at: float | None = None
    ended_at: float | None = None
    #: Tracking as the bus showed it, run step by run step.
    tracking: BusTracking = Field(default_factory=BusTracking)
    #: The platform's failsafe status, where the binding names one.
    platform_status: PlatformStatus = Field(default_factory=PlatformStatus)
    #: The conductor's own verdict, from what it saw on the bus: the run's end, the deadline
    #: (real time) and tracking. `hilrig run` keeps these and adds the rig's own checks.
    checks: list[CheckResult] = Field(default_factory=list)
    verdict: str = ""
