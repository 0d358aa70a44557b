"""Real-time runs: the timing checks pass, and fail when the controller is too slow for the deadline.

The scenario here uses a 4 ms deadline so that the test measures the mechanism, not how
noisy the shared CI machine is; the paper scenario's 2 ms figure is measured by
tools/bench/rig_timing.py and reported in its output.

These machines themselves stall a process for 1-10 ms a few times a minute (seen in an idle
100 Hz sleep loop, and as a single 10 ms miss in one CI run of 300 cycles). Each miss is
attributed (hilrig.verdict.attribution): the deadline is judged from the bus, on the
conductor's socket (hilrig.nodes.responses), and only the controller's and the transport's count
against the limit, 1 % of the cycles, and a run whose misses were the host's is
inconclusive, not failed. A controller that is too slow misses nearly every cycle, and
those misses are its own.
"""

import json

import pytest
from helpers import arming_log, check_responses_against_log, run_rig, short_scenario

from hilrig.verdict.attribution import read_events
from hilrig.verdict.reports import MISSES

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

CYCLES = 300  # 3 s at 100 Hz
MISS_LIMIT = CYCLES // 100


def realtime_run(tmp_path, udp_bus, slow_ms: float, **timing: float):
    sc = short_scenario(
        tmp_path,
        timing={"deadline_s": 0.004, "max_deadline_misses": MISS_LIMIT, **timing},
        acceptance={"max_rmse_after_10s_deg": None},
    )
    out = tmp_path / "run"
    r = run_rig(sc, "realtime", udp_bus, out, "--duration", "3", "--slow-ms", str(slow_ms), timeout=120)
    return r, json.loads((out / "metrics.json").read_text())


def test_realtime_checks_pass(tmp_path, udp_bus):
    r, m = realtime_run(tmp_path, udp_bus, 0.0)
    # Pass, or inconclusive when the host stalled where a deadline was judged (exit 5):
    # never fail for the host's stalls. The controller's and the transport's misses count.
    assert (r.returncode, m["verdict"]) in ((0, "pass"), (5, "inconclusive")), r.stdout + r.stderr
    by_cause = m["timing"]["misses_by_cause"]
    assert by_cause["controller"] + by_cause["transport"] <= MISS_LIMIT, by_cause
    assert sum(by_cause.values()) == m["timing"]["deadline_misses"], "every miss is attributed"
    assert m["timing"]["host_stalls"] is not None, "the sentinel reported"
    # Judged from the nodes' evidence files, which hold every miss.
    misses = read_events(MISSES.path(tmp_path / "run", "conductor"), MISSES)
    assert misses is not None and len(misses) == m["timing"]["deadline_misses"]
    assert not any("evidence is incomplete" in e for e in m["events"]), m["events"]
    assert 0.0 < m["timing"]["cpu_busy"] <= 1.0, "the sentinel sampled the machine's CPU time over the run"
    assert m["timing"]["cycles"] == CYCLES
    period = m["timing"]["period_us"]
    assert 9000 < period["p50"] < 11000
    # The verdict's figure is the conductor's, from the bus; the emulator's is the servo's.
    # They time the same exchanges, the bus view without the emulator's own wake-up to read
    # the answer, so it is not the larger (measured: p50 288 vs 309 us, p99 876 vs 1054 us).
    resp, lat = m["timing"]["response_us"], m["timing"]["latency_us"]
    seen = m["conductor"]["responses"]
    assert seen["judged"] + seen["sensor_late"] == CYCLES, "every step judged, or the platform's frame was late"
    assert resp["count"] == seen["judged"] - sum(x["latency_s"] is None for x in seen["misses"])
    assert 0 < resp["p50"] <= 1.2 * lat["p50"], (resp, lat)
    check_responses_against_log(tmp_path / "run", m)
    assert m["timing"]["platform_deadline_misses"] is not None
    # Where the wall time went: the logger and the controller were listening before the
    # platform streamed its first frame, the conductor after it, and the run started after
    # every node was up.
    ph = m["phases"]
    ready = ph["ready_s"]
    assert {"logger", "controller", "plant", "conductor"} <= set(ready), ready
    assert max(ready["logger"], ready["controller"]) <= ready["plant"] <= ph["conductor_spawned_s"], ph
    assert max(ready.values()) <= ph["started_s"] < ph["conductor_exit_s"] <= ph["stopped_s"], ph
    assert abs(ph["stopped_s"] - m["wall_time_s"]) < 0.01 and ph["report_s"] > 0, ph
    # The listen-only nodes yield the CPU to the loop's.
    nice = ph["nice"]
    assert nice["controller"] == nice["plant"] < min(nice["logger"], nice["monitor"]), nice


def test_a_slowed_controller_fails_the_deadline_check(tmp_path, udp_bus):
    # Late on every cycle; the plant would call it lost after 3 (peer_timeout_periods), so
    # that is raised here to let the run go on and count.
    r, m = realtime_run(tmp_path, udp_bus, 6.0, peer_timeout_periods=1000)
    assert r.returncode == 1 and m["verdict"] == "fail"
    assert m["timing"]["deadline_misses"] > CYCLES * 0.9
    # ...and the misses are the controller's: its own compute took the time. None is the
    # transport's, and a step is put to the host only where its CPU was taken from it for
    # more than the 4 ms its compute overran by (docs/verdict.md).
    by_cause = m["timing"]["misses_by_cause"]
    assert by_cause["transport"] == 0, by_cause
    assert by_cause["controller"] + by_cause["host_stall"] == m["timing"]["deadline_misses"], by_cause
    assert by_cause["controller"] > CYCLES * 0.5, by_cause
    # The bus shows the 6 ms the controller spends on each step.
    assert m["timing"]["response_us"]["p50"] > 6000, m["timing"]["response_us"]
    check = {c["name"]: c for c in m["checks"]}["deadline_misses"]
    assert check["passed"] is False
    assert "FAIL] deadline_misses" in r.stdout


def test_a_run_longer_than_its_scenario_keeps_its_controller_armed_to_the_end(tmp_path, udp_bus):
    # The controller disarms itself after the run's length and 5 s (an ARM no STOP ends);
    # the run's length is the conductor's --duration, here past the scenario's 0.5 s + 5 s.
    sc = short_scenario(
        tmp_path,
        duration=0.5,
        timing={"deadline_s": 0.004, "max_deadline_misses": 10**6},
        acceptance={"max_rmse_after_10s_deg": None},
    )
    r = run_rig(sc, "realtime", udp_bus, tmp_path / "run", "--duration", "7", "--no-monitor", timeout=120)
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["conductor"]["outcome"] == "completed", r.stdout + r.stderr
    assert m["timing"]["cycles"] == 700
    arming = arming_log(json.loads((tmp_path / "run" / "controller.json").read_text()))
    assert not any(source.startswith("max run time") for _, source in arming), arming
