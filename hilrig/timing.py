"""Timing configuration: deadlines, watchdogs, peer timeouts and the limits a run is judged by."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from firmware_model.config import StrictModel


class TimingConfig(StrictModel):
    deadline_s: float = Field(default=0.002, gt=0.0, description="sensor frame -> command, real time")
    watchdog_s: float = Field(default=0.03, gt=0.0, description="no valid command this long: servo to failsafe")
    peer_timeout_periods: float = Field(
        default=3.0,
        gt=0.0,
        description="peer declared lost after this many periods unanswered (a late answer: as far behind as it is)",
    )
    lockstep_timeout_s: float = Field(default=2.0, gt=0.0, description="peer declared lost in lockstep")
    startup_timeout_s: float = Field(default=20.0, gt=0.0, description="wait this long for the peer at start")
    heartbeat_s: float = Field(default=0.1, gt=0.0, description="heartbeat period")
    spin_s: float = Field(
        default=0.0006,
        ge=0.0,
        le=0.01,
        description="real time: poll without sleeping this long around an expected frame (CPU for jitter)",
    )
    transport_delay_s: float = Field(
        default=0.0,
        ge=0.0,
        description="lockstep and offline: the command lands this long after its sensor sample (real time: measured)",
    )
    # On by default, by measurement: 20 pairs of 30 s runs at 100 Hz here (2 vCPUs under a
    # hypervisor that deschedules them), pinned and unpinned alternately
    # (tools/realtime_series.py --pin-pairs, 2026-12-17). Pinned against unpinned, medians
    # over the runs: response p99 783 / 1144 us, response max 1361 / 2179 us, platform
    # latency p99 935 / 1842 us, deadline misses 2 / 17 in all. Pinning did more good than harm.
    pin_cpus: bool = Field(
        default=True,
        description="real time: pin the emulator and the controller each to a CPU of its own, when there are two",
    )
    pinned_sentinels: bool = Field(
        default=True,
        description="real time, pinned: a stall sentinel at SCHED_FIFO beside each pinned loop (hilrig.nodes.sentinel)"
        " instead of one unpinned; one that takes over 5% of its CPU (under emulation) drops to SCHED_OTHER",
    )
    telemetry_every: int = Field(
        default=1,
        ge=1,
        le=1000,
        description="the telemetry frames (those only the monitor reads, hilrig.protocol.busload.is_telemetry) every"
        " this many run steps: above the loop rate a classic CAN bus carries, or to spare the rig's CPU. The trace"
        " keeps every step",
    )
    policy: Literal["warn", "failsafe", "abort"] = Field(default="warn", description="on a deadline miss")
    peer_stall_s: float = Field(
        default=0.25,
        gt=0.0,
        description="real time, a controller process watched by hilrig run: a silence this long is held, not lost",
    )
    max_armed_s: float | None = Field(
        default=None,
        gt=0.0,
        description="real time: the controller disarms itself once armed this long (default: duration + 5 s;"
        " a conductor's run: its last step and 5 s more of steps)",
    )
    max_deadline_misses: int = Field(default=0, ge=0)
    max_latency_p99_us: float | None = Field(default=None, gt=0.0)
    max_lost_frames: int = Field(default=0, ge=0)
    max_crc_errors: int = Field(default=0, ge=0)

    def telemetry_due(self, run_step: int) -> bool:
        """Whether run step *run_step* sends its telemetry frames (every `telemetry_every` steps, from step 0)."""
        return run_step % self.telemetry_every == 0
