"""Timing configuration and statistics: latency, period jitter, deadline misses."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from firmware_model.config import StrictModel


class TimingConfig(StrictModel):
    deadline_s: float = Field(default=0.002, gt=0.0, description="sensor frame -> command, real time")
    watchdog_s: float = Field(default=0.03, gt=0.0, description="no valid command this long: servo to failsafe")
    peer_timeout_periods: float = Field(default=3.0, gt=0.0, description="peer declared lost after this many periods")
    lockstep_timeout_s: float = Field(default=2.0, gt=0.0, description="peer declared lost in lockstep")
    startup_timeout_s: float = Field(default=20.0, gt=0.0, description="wait this long for the peer at start")
    heartbeat_s: float = Field(default=0.1, gt=0.0, description="heartbeat period")
    spin_s: float = Field(
        default=0.0006,
        ge=0.0,
        le=0.01,
        description="real time: poll without sleeping this long around an expected frame (CPU for jitter)",
    )
    policy: Literal["warn", "failsafe", "abort"] = Field(default="warn", description="on a deadline miss")
    max_deadline_misses: int = Field(default=0, ge=0)
    max_latency_p99_us: float | None = Field(default=None, gt=0.0)
    max_lost_frames: int = Field(default=0, ge=0)
    max_crc_errors: int = Field(default=0, ge=0)


class Stats:
    """Samples of one quantity, summarised as p50/p99/max."""

    def __init__(self) -> None:
        self.values: list[float] = []

    def add(self, v: float) -> None:
        self.values.append(v)

    def summary(self, scale: float = 1.0) -> dict[str, Any]:
        if not self.values:
            return {"p50": None, "p99": None, "max": None, "count": 0}
        a = np.asarray(self.values) * scale
        return {
            "p50": float(np.percentile(a, 50)),
            "p99": float(np.percentile(a, 99)),
            "max": float(a.max()),
            "count": int(a.size),
        }
