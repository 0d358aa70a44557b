"""The bench's targets are judged on its figures: met, not met, or not judged (never met on a saturated run's stalls).

The figures here are made up (a bench run takes minutes and its figures are the host's);
what is tested is the judgement the generated docs/performance.md prints.
"""

from __future__ import annotations

import math

from hilrig.perf import BenchResult, targets, targets_table


def realtime(
    rate: float, every: int, causes: dict[str, int], busy: float, p99_ratio: float, outcome="completed", failed=()
):
    return {
        "rate_hz": rate,
        "deadline_us": 2000.0 if rate == 100.0 else 500.0,
        "controller": "pid",
        "telemetry_every": every,
        "cycles": 1000,
        "cycles_planned": 1000,
        "outcome": outcome,
        "latency_us": {"p50": 100.0, "p99": 300.0 * p99_ratio, "max": 1000.0},
        "response_us": {"p50": 100.0, "p99": 300.0, "max": 1000.0},
        "jitter_p99_us": 100.0,
        "deadline_misses": sum(causes.values()),
        "misses_by_cause": causes,
        "verdict": "fail" if failed else "pass",
        "failed_checks": list(failed),
        "p99_over_floor_p99": p99_ratio,
        "cpu_share": {"plant": 0.1, "controller": 0.1, "conductor": 0.1},
        "cpu_busy": busy,
        "superseded": 0,
    }


def bench(lockstep_ratio: float, *rt: dict) -> BenchResult:
    res = BenchResult("quick", {"host": "h", "cpus": 2, "python": "3.11", "platform": "p", "date": "d"}, {})
    res.lockstep = [
        {
            "monitor": True,
            "telemetry_every": 1,
            "step_p50_us": 300.0 * lockstep_ratio,
            "step_over_floor_rtt": lockstep_ratio,
            "cpu_share": {"plant": 0.3, "controller": 0.3, "conductor": 0.2},
        }
    ]
    res.realtime = list(rt)
    res.step_us = {"enhanced_mfac": 8.0, "pid": 2.0, "encode_with_e2e": 20.0}
    return res


def judged(res: BenchResult) -> dict[str, bool | None]:
    return {t.what: t.met for t in targets(res)}


def test_each_target_is_met_or_not_by_its_own_figure():
    none = {"controller": 0, "transport": 0, "host_stall": 0}
    res = bench(1.9, realtime(100.0, 1, none, 0.3, 1.2), realtime(1000.0, 1, {**none, "transport": 2}, 0.5, 1.6))
    met = judged(res)
    assert met["lockstep, monitor and logger running: step p50 / floor round trip p50"] is True
    assert met["100 Hz, 2000 us deadline, telemetry every 1: misses the rig caused (controller + transport)"] is True
    assert met["1000 Hz, 500 us deadline, telemetry every 1: misses the rig caused (controller + transport)"] is False
    assert met["1000 Hz, 500 us deadline, telemetry every 1: latency p99 / floor round trip p99"] is False
    # The slowest controller's step is judged, not the codec's.
    assert met["each controller's step, median"] is True
    assert judged(bench(2.1))["lockstep, monitor and logger running: step p50 / floor round trip p50"] is False


def test_a_saturated_runs_host_stalls_do_not_meet_the_no_rig_misses_target():
    stalled = {"controller": 0, "transport": 0, "host_stall": 300}
    name = "1000 Hz, 500 us deadline, telemetry every 1: misses the rig caused (controller + transport)"
    assert judged(bench(1.0, realtime(1000.0, 1, stalled, 0.99, 1.0)))[name] is None
    assert judged(bench(1.0, realtime(1000.0, 1, stalled, 0.5, 1.0)))[name] is True  # the CPUs had room: the host's
    cut = realtime(1000.0, 1, {"controller": 0, "transport": 0, "host_stall": 0}, 0.5, math.nan, "controller_lost")
    met = judged(bench(1.0, cut))
    assert met[name] is None
    assert met["1000 Hz, 500 us deadline, telemetry every 1: latency p99 / floor round trip p99"] is None


def test_the_doc_shows_each_target_with_its_verdict_and_what_is_beside_it():
    stalled = {"controller": 0, "transport": 0, "host_stall": 300}
    text = "\n".join(targets_table(bench(3.9, realtime(1000.0, 10, stalled, 1.0, 24.7, failed=["frame_log"]))))
    assert "| 3.90 | **not met** |" in text
    assert (
        "| 0 | not judged | 300 put on host stalls, which at this load can be the rig's own; verdict fail (frame_log);"
        in text
    )
    assert "| 24.70 | **not met** | p99 7410 us; CPUs 100% busy;" in text
