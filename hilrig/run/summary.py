"""Short text summaries printed at the end of a run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hilrig.verdict.checks import Check, Verdict
from hilrig.verdict.results import RunMetrics


def print_tracking(tr: dict[str, Any]) -> None:
    print(f"  yaw RMS error            {tr['rmse_deg']:10.4f} deg")
    print(f"  yaw RMS error after 10 s {tr['rmse_after_10s_deg']:10.4f} deg")
    print(f"  max |error| after 10 s   {tr['max_abs_error_after_10s_deg']:10.4f} deg")


CHECK_MARK = {
    Verdict.PASS: "PASS",
    Verdict.FAIL: "FAIL",
    Verdict.NOT_APPLICABLE: "N/A",
    Verdict.INCONCLUSIVE: "INCONCLUSIVE",
}


def print_summary(m: RunMetrics, checks: list[Check], out: Path) -> None:
    tr, tm, fr, lat = m.tracking, m.timing, m.frames, m.timing.latency_us

    def f(v: Any, spec: str = ".1f") -> str:
        return "-" if v is None else format(v, spec)

    print(f"\nhilrig run: {m.scenario}, {m.controller}, {m.mode}, {tm.cycles} cycles, {m.wall_time_s:.1f} s wall")
    print(
        "  tracking   RMS {} deg   RMS after 10 s {} deg   max after 10 s {} deg".format(
            f(tr.get("rmse_deg"), ".4f"),
            f(tr.get("rmse_after_10s_deg"), ".4f"),
            f(tr.get("max_abs_error_after_10s_deg"), ".4f"),
        )
    )
    print(f"  latency    p50 {f(lat.p50)} us   p99 {f(lat.p99)} us   max {f(lat.max)} us   (the platform's)")
    if m.mode == "realtime" and m.conductor.controller_timer:
        rsp = tm.response_us
        print(
            f"  ticks      {m.controller_node.ticks} on the controller's own timer,"
            f" deadline misses {tm.deadline_misses}"
            f"   (sensor frame to command on the bus: p50 {f(rsp.p50)} us, its phase, not a deadline)"
        )
    elif m.mode == "realtime":
        rsp = tm.response_us
        print(
            f"  response   p50 {f(rsp.p50)} us   p99 {f(rsp.p99)} us   max {f(rsp.max)} us   (on the bus)"
            f"   deadline misses {tm.deadline_misses}"
        )
    print(
        f"  frames     {fr.received} received, {fr.logged} logged, {fr.lost} lost, "
        f"{fr.crc_errors} CRC errors, {fr.repeated} repeated, {fr.stale} stale"
    )
    for c in checks:
        print(f"  [{CHECK_MARK[c.verdict]}] {c.name}: {c.detail}")
    word = {"pass": "PASSED", "fail": "FAILED", "inconclusive": "INCONCLUSIVE"}[m.verdict]
    print(f"  {word}; written to {out}/" + "".join(f"\n    because {r}" for r in m.verdict_reasons))
