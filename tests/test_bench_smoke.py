"""`hilrig bench --smoke`: every figure of the bench is there and finite.

About a second a figure, on udp_loopback only (never inside the VM: the vcan group does
not collect this module). It checks that the bench measures everything it reports; it
checks no timing threshold, since the figures are the bench's to print, not a test's.
"""

import json
import math

import pytest
from helpers import run_hilrig

pytestmark = [pytest.mark.slow, pytest.mark.serial]  # its figures want the machine to itself


def finite(x) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


def test_every_figure_of_the_bench_is_present_and_finite(tmp_path):
    out, md = tmp_path / "bench.json", tmp_path / "performance.md"
    r = run_hilrig("bench", "--smoke", "--out", str(out), "--markdown", str(md), timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    b = json.loads(out.read_text())
    assert b["bus"]["interface"] == "udp_loopback"
    rtt, idle = b["floor"]["round_trip_us"], b["floor"]["idle_loop_late_us"]
    assert all(finite(rtt[k]) for k in ("p50", "p99", "max")) and rtt["count"] == 200
    assert all(finite(idle[k]) for k in ("p50", "p99", "max", "late_over_2ms_per_min"))
    assert [(ls["monitor"], ls["telemetry_every"]) for ls in b["lockstep"]] == [(True, 1), (False, 1), (True, 10)]
    for ls in b["lockstep"]:
        assert ls["cycles"] == 100
        assert all(finite(ls[k]) for k in ("steps_per_s", "times_real_time", "step_p50_us", "step_over_floor_rtt"))
        assert all(finite(v) for v in ls["cpu_share"].values())
    assert [(rt["rate_hz"], rt["telemetry_every"]) for rt in b["realtime"]] == [
        (100, 1),
        (500, 1),
        (500, 5),
        (1000, 1),
        (1000, 10),
    ]
    for rt in b["realtime"]:
        assert set(rt) >= {
            "latency_us",
            "response_us",
            "jitter_p99_us",
            "deadline_misses",
            "p99_over_floor_p99",
            "cpu_share",
            "cpu_busy",
            "superseded",
            "responses_timed",
            "failed_checks",
        }, rt
        assert (rt["verdict"] == "fail") == bool(rt["failed_checks"]), rt
        assert finite(rt["jitter_p99_us"]), rt
        assert 0.0 < rt["cpu_busy"] <= 1.0 and rt["superseded"] >= 0, rt
        if rt["rate_hz"] == 100:
            # The paper's rate completes; at 500 Hz and 1 kHz a run can die of a host stall in
            # its first steps (the open issue on attribution), and then it has no latency to
            # report: its outcome says why, and the markdown shows "-".
            assert rt["outcome"] == "completed" and rt["responses_timed"] > 0, rt
        if rt["outcome"] == "completed":
            assert all(finite(rt["latency_us"][k]) for k in ("p50", "p99", "max")), rt
            assert finite(rt["p99_over_floor_p99"]), rt
        if rt["responses_timed"] > 0:
            # A controller far behind has every step judged missed before its answer comes:
            # then the bus timed no response, and none can be given (a 1 s run at 1 kHz, 0.3 s behind).
            assert all(finite(rt["response_us"][k]) for k in ("p50", "p99", "max")), rt
        else:
            # No response timed: the run was lost, or it ran to its end with every judged
            # step missed before its answer came (a loaded 1 kHz run, seen in CI): then
            # every one of its cycles that was judged is a miss.
            lost = rt["outcome"] in ("controller_lost", "plant_lost")
            assert lost or (rt["outcome"] == "completed" and rt["deadline_misses"] > 0), rt
    laws = ("enhanced_mfac", "baseline_mfac", "cfdl_mfac", "pid")
    assert set(b["step_us"]) == {
        *laws,
        *(f"{n}_law" for n in laws),
        "enhanced_mfac_without_detectors",
        "encode_with_e2e",
        "decode_with_e2e",
    }
    assert all(finite(v) and v > 0 for v in b["step_us"].values())
    rows = b["bus_load"]["rows"]
    assert all(finite(r["load"]) for r in rows)
    load = {(r["rate_hz"], r["telemetry_every"], r["bitrate"]): r["load"] for r in rows}
    assert set(load) == {
        (rate, every, bitrate)
        for rate, every in ((100, 1), (500, 1), (500, 5), (1000, 1), (1000, 10))
        for bitrate in (500_000, 1_000_000)
    }
    # Telemetry at 100 Hz spares the bus, so a classic bus carries a faster loop.
    assert load[(1000, 10, 1_000_000)] < load[(1000, 1, 1_000_000)]
    limit, lean = b["bus_load"]["max_rate_hz"], b["bus_load"]["max_rate_hz_telemetry_at_100_hz"]
    assert lean["500000"]["at_70_percent"] > limit["500000"]["at_70_percent"]
    [scale] = b["scale"]  # the full plan's 1- and 10-minute runs at 500 Hz, here one of 3 s
    assert scale["seconds"] == 3.0 and scale["cycles_planned"] == 1500
    assert (scale["rate_hz"], scale["telemetry_every"]) == (500, 1)
    # A long run's misses are put to their causes and judged, as a short one's are.
    assert scale["verdict"] in ("pass", "fail", "inconclusive"), scale
    assert sum(scale["misses_by_cause"].values()) == scale["deadline_misses"], scale
    assert all(finite(scale["controller_step_us"][k]) for k in ("p50", "p99", "max")), scale
    memory = scale["rss_kib"]
    for when in ("early", "late"):
        assert set(memory[when]) == {"plant", "controller", "conductor", "log", "monitor"}, memory
        assert all(kib > 0 for kib in memory[when].values())
    assert scale["bytes_per_minute"]["frames.log"] > 0 and finite(scale["frames_log_bytes_per_hour"])
    assert finite(scale["evidence_bytes_per_hour"]) and scale["evidence_bytes_per_hour"] >= 0  # none missed: empty
    # The frame log's formats, measured on the lockstep run's own frames: each written and read
    # back whole, and the candump text the rig logs survives a kill -9 up to its last flush.
    logs = {r["format"]: r for r in b["frame_log"]}
    assert list(logs) == [".log", ".blf", ".asc"]
    for r in logs.values():
        assert r["frames"] > 0 and r["read_back"] == r["frames"], r
        assert finite(r["write_us_per_frame"]) and finite(r["bytes_per_frame"]), r
        assert set(r["mb_per_hour"]) == {"100", "500", "1000"} and all(map(finite, r["mb_per_hour"].values()))
    assert logs[".log"]["killed_readable"] == logs[".log"]["frames"]
    # Each target judged on the figures above: met, not met, or not judged (None) with why beside it.
    goals = ["at most 2", "0", "0", "at most 1.5", "0", "at most 1.5", "under 10 us"]
    assert [t["goal"] for t in b["targets"]] == goals
    assert all(t["met"] in (True, False, None) and t["figure"] for t in b["targets"]), b["targets"]
    text = md.read_text()
    for heading in (
        "## Targets",
        "## The floor",
        "## Lockstep",
        "## Real time",
        "## Scale",
        "## One step",
        "## Bus load",
        "## The frame log's format",
    ):
        assert heading in text


def test_the_campaign_scaling_bench_measures_every_setting(tmp_path):
    import subprocess
    import sys

    from hilrig.paths import PROJECT_DIR

    out = tmp_path / "scaling.json"
    script = PROJECT_DIR / "tools" / "bench" / "campaign_scaling.py"
    r = subprocess.run(
        [sys.executable, str(script), "--smoke", "--out", str(out)], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    b = json.loads(out.read_text())
    assert set(b["cases_per_s"]) == {"pool-1", "pool-2", "dask-1", "dask-2"}
    assert all(finite(v) and v > 0 for v in b["cases_per_s"].values()), b
    assert b["speedup_over_pool_1"]["pool-1"] == 1.0
    assert finite(b["projected"]["cases_per_s"]) and b["projected"]["workers"] == 16
    assert "| dask-2 |" in out.with_suffix(".md").read_text()
