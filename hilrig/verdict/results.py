"""A rig run's results, as the supervisor merges them: the model behind metrics.json.

Each part is typed: the nodes' own reports (hilrig.verdict.reports), the frame totals and
the audit of the frame log, the timing summary and the checks' verdicts. What a reader of
metrics.json finds is this model dumped, NaN written as null.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from hilrig.faults.spec import Reaction
from hilrig.observe.frame_log import LogAudit
from hilrig.protocol.health import FrameHealth
from hilrig.verdict.reports import CheckResult, ConductorReport, ControllerReport, PlantReport, Summary


class Roles(BaseModel):
    plant: str  # "emulator" or "external"
    controller: str  # "internal" or "external"


class BusSummary(BaseModel):
    interface: str
    channel: str | None
    reason: str
    bitrate: int
    frames_per_s: float
    worst_case_load: float


class TimingSummary(BaseModel):
    cycles: int  # run steps the platform completed, as the conductor heard them
    cycles_planned: int
    #: The platform's view (the emulator's; empty for an outside platform): its sensor
    #: frame's send to the command's read, as the servo felt it.
    latency_us: Summary
    period_us: Summary
    jitter_us: Summary
    #: What the deadline check judges. Real time: the conductor's bus view (responses);
    #: lockstep has no deadline.
    deadline_misses: int
    #: Real time: the Sensor frame's arrival to its command's, on the conductor's socket.
    response_us: Summary = Field(default_factory=Summary)
    #: The emulator's own count, as the servo felt it (None for an outside platform).
    platform_deadline_misses: int | None = None
    controller_compute_us: Summary
    failsafe_steps: int
    max_unanswered: int
    #: Real time: each deadline miss put to its cause (controller, transport, host_stall).
    misses_by_cause: dict[str, int] = Field(default_factory=dict)
    #: Real time: of the host's misses, how many each evidence showed (run_queue, sentinel: docs/verdict.md).
    misses_excused_by: dict[str, int] = Field(default_factory=dict)
    #: Real time: the sentinel's count of host stalls (wake-ups more than 1 ms late), None if it wrote none.
    host_stalls: int | None = None
    #: Real time: how busy the machine's CPUs were during the run, 0 to 1 (/proc/stat, from the sentinel).
    cpu_busy: float | None = None


class FrameTotals(BaseModel):
    """Every node's receive-side counts added up, and the audit of the frame log."""

    received: int = 0
    lost: int = 0
    repeated: int = 0
    wrong_sequence: int = 0
    crc_errors: int = 0
    undecodable: int = 0
    stale: int = 0
    logged: int = 0
    log_gaps: int = 0
    log_errors: int = 0
    #: "node saw Message:STATUS" -> count
    anomalies: dict[str, int] = Field(default_factory=dict)

    @classmethod
    def of(cls, nodes: dict[str, FrameHealth], audit: LogAudit) -> FrameTotals:
        # The counts FrameHealth and this model share, by name: one list, the model's own fields.
        keys = [k for k in cls.model_fields if k in FrameHealth.__dataclass_fields__ and k != "anomalies"]
        totals = {k: sum(int(getattr(h, k)) for h in nodes.values()) for k in keys}
        anomalies = {f"{node} saw {key}": n for node, h in nodes.items() for key, n in h.anomalies.items()}
        anomalies.update({f"the frame log has {key}": n for key, n in audit.anomalies.items()})
        return cls(
            **totals, logged=audit.logged, log_gaps=audit.log_gaps, log_errors=audit.log_errors, anomalies=anomalies
        )


class FaultRecord(BaseModel):
    """One injected fault, as the run saw it (hilrig.verdict.fault_checks)."""

    index: int
    kind: str
    target: str
    owner: str
    start_s: float
    end_s: float | None  # None: to the end of the run
    injected: int  # steps at which the owner injected it
    detected: bool
    detected_by: str | None = None  # "controller" (input guard) or "platform" (servo watchdog)
    detection_s: float | None = None  # from the fault's start
    #: Of detection_s, how late the step that saw it ran past when it was due (real time):
    #: beyond half a period, the host not running the controller, not its logic.
    detection_late_s: float = 0.0
    reaction: Reaction = Reaction.NONE
    recovery_s: float | None = None  # from the fault's end to the guard's return to ok
    release_step_deg: float | None = None  # command step when a held loss ended
    worst_error_during_deg: float | None = None
    worst_error_after_deg: float | None = None  # from SETTLE_S after the end to the run's end
    #: Input-guard changes in the fault's window of a cause this fault cannot make (a sample
    #: the host delayed during a servo fault): not credited to it as its detection.
    coincident_guard_changes: int = 0
    #: The controller's guard already out of "ok" when the fault came, for another cause (a
    #: host stall's missing sample, an earlier fault): what it was, and since which run step.
    guard_at_start: str | None = None


class RunPhases(BaseModel):
    """Where a run's wall time went, in s after `hilrig run` spawned its first node.

    A node's start is mostly its imports: about 1 s here, and 25-30 s each under the VM's
    emulation, where the start of a 10 s run took minutes.
    """

    #: Each node's READY (it has opened its bus), in the order they came.
    ready_s: dict[str, float] = Field(default_factory=dict)
    #: Each node's nice value at its READY: in real time the listeners (logger, monitor) yield to the loop.
    nice: dict[str, int] = Field(default_factory=dict)
    conductor_spawned_s: float | None = None
    #: Real time: when the conductor armed the run and sent START (None in lockstep).
    started_s: float | None = None
    conductor_exit_s: float | None = None
    #: Every node stopped (the run's wall_time_s).
    stopped_s: float | None = None
    #: From every node stopped to this report (the trace, the figure, the frame log's audit).
    report_s: float | None = None


class RunMetrics(BaseModel):
    scenario: str
    mode: str
    controller: str
    roles: Roles
    #: The controller sent no command: each went out as DryRunCommand, which no servo reads.
    dry_run: bool = False
    #: The frame map the nodes spoke (hilrig.protocol.binding): hilrig's own DBC, or a rig's.
    binding: str = "hilrig"
    bus: BusSummary
    provenance: dict[str, Any]
    tracking: dict[str, Any]
    timing: TimingSummary
    frames: FrameTotals
    conductor: ConductorReport
    plant: PlantReport
    controller_node: ControllerReport
    exit_codes: dict[str, int | None]
    wall_time_s: float
    interrupted: bool
    phases: RunPhases = Field(default_factory=RunPhases)
    faults: list[FaultRecord] = Field(default_factory=list)
    #: What the supervisor saw and did during the run: nodes that died, restarts.
    events: list[str] = Field(default_factory=list)
    #: From the first node's death to the end of the run (every node stopped), s.
    crash_to_end_s: float | None = None
    checks: list[CheckResult] = Field(default_factory=list)
    #: pass, fail or inconclusive (the host stalled where the run was to be judged).
    verdict: str = "fail"
    verdict_reasons: list[str] = Field(default_factory=list)
    #: `--rerun-inconclusive`: every attempt's run directory, this one last.
    attempts: list[str] = Field(default_factory=list)
    passed: bool = False
