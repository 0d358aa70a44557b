"""Pass/fail checks of a rig run, from its metrics and the scenario's thresholds."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hilrig.scenario import Scenario


@dataclass(frozen=True)
class Check:
    name: str
    passed: bool
    detail: str

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "passed": self.passed, "detail": self.detail}


def run_checks(sc: Scenario, metrics: dict[str, Any]) -> list[Check]:
    tm = sc.timing
    plant, timing, frames = metrics["plant"], metrics["timing"], metrics["frames"]
    checks = [
        Check(
            "run_completed",
            plant["outcome"] == "completed" and plant["steps"] == plant["steps_planned"],
            f"plant {plant['outcome']} after {plant['steps']} of {plant['steps_planned']} steps",
        ),
        Check(
            "controller_completed",
            metrics["controller"]["outcome"] == "completed",
            f"controller {metrics['controller']['outcome']}",
        ),
        Check(
            "deadline_misses",
            timing["deadline_misses"] <= tm.max_deadline_misses,
            f"{timing['deadline_misses']} misses (limit {tm.max_deadline_misses})",
        ),
        Check(
            "frames_lost", frames["lost"] <= tm.max_lost_frames, f"{frames['lost']} lost (limit {tm.max_lost_frames})"
        ),
        Check(
            "crc_errors",
            frames["crc_errors"] <= tm.max_crc_errors,
            f"{frames['crc_errors']} CRC errors (limit {tm.max_crc_errors})",
        ),
        Check(
            "sequence",
            frames["repeated"] == 0 and frames["wrong_sequence"] == 0,
            f"{frames['repeated']} repeated, {frames['wrong_sequence']} out of sequence"
            + "".join(f"; {k} x{v}" for k, v in frames.get("anomalies", {}).items()),
        ),
        Check(
            "frame_log",
            frames.get("logged", 0) > 0 and frames.get("log_gaps", 0) == 0 and frames.get("log_errors", 0) == 0,
            f"{frames.get('logged', 0)} frames logged, {frames.get('log_gaps', 0)} counter gaps, "
            f"{frames.get('log_errors', 0)} undecodable",
        ),
    ]
    if tm.max_latency_p99_us is not None:
        p99 = timing["latency_us"]["p99"]
        checks.append(
            Check(
                "latency_p99",
                p99 is not None and p99 <= tm.max_latency_p99_us,
                f"p99 {p99 if p99 is None else round(p99)} us (limit {tm.max_latency_p99_us:g} us)",
            )
        )
    limit = sc.acceptance.max_rmse_after_10s_deg
    if limit is not None:
        e = metrics["tracking"].get("rmse_after_10s_deg")
        ok = e is not None and e == e and e <= limit
        checks.append(
            Check(
                "tracking",
                ok,
                f"RMS after 10 s {e:.4f} deg (limit {limit:g})"
                if e is not None
                else "no tracking figure: the run produced no trace",
            )
        )
    return checks
