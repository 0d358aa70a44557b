"""Benchmark: the rig's timing against the bare bus it runs on, measured in the same run.

Figures (medians, p99, max):
  baseline  a raw python-can round trip between two processes on the same bus (echo);
  realtime  the paper scenario in real time at 100 Hz: sensor-to-command latency, jitter,
            deadline misses against the scenario's 2 ms deadline;
  lockstep  the paper scenario in lockstep: cycles per second;
  offline   `hilrig sim` of the same scenario: wall time.
Ratios are against the baseline of this run, because the machine is shared and noisy.

    .venv/bin/python tools/bench/rig_timing.py [--duration 60] [--bus configs/buses/...yaml]
Writes docs/generated/bench_rig_timing.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

from hilrig.bus import load_bus_config, pick_bus
from hilrig.observe.frame_log import sensor_gaps_s
from hilrig.paths import CONFIG_DIR, PROJECT_DIR
from hilrig.perf import round_trip_floor

SCENARIO = CONFIG_DIR / "scenarios" / "paper_fig4.yaml"


def rig(mode: str, bus_yaml: Path, duration: float, out: Path) -> dict:
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "hilrig",
            "run",
            str(SCENARIO),
            "--mode",
            mode,
            "--bus",
            str(bus_yaml),
            "--duration",
            str(duration),
            "--out",
            str(out),
            "--quiet",
        ],
        check=False,
        capture_output=True,
    )
    wall = time.perf_counter() - t0
    m = json.loads((out / "metrics.json").read_text())
    return {
        "wall_s": wall,
        "step_time_us": step_time_us(out / "frames.log"),
        "cycles": m["timing"]["cycles"],
        "latency_us": m["timing"]["latency_us"],
        "jitter_us": m["timing"]["jitter_us"],
        "deadline_misses": m["timing"]["deadline_misses"],
        "frames_lost": m["frames"]["lost"],
        "passed": m["passed"],
    }


def step_time_us(frames_log: Path) -> dict[str, float] | None:
    """Median and p99 of one lockstep step: the gap between Sensor frames in the frame log."""
    gaps = sorted(sensor_gaps_s(frames_log))
    if len(gaps) < 2:
        return None
    return {"p50": statistics.median(gaps) * 1e6, "p99": gaps[int(0.99 * len(gaps))] * 1e6}


def offline() -> dict:
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "hilrig", "sim", str(SCENARIO), "--no-figure", "--out", tempfile.mkdtemp()],
            check=True,
            capture_output=True,
        )
        times.append(time.perf_counter() - t0)
    from hilrig.offline.simulation import simulate
    from hilrig.scenario import build_controller, load_scenario

    sc = load_scenario(SCENARIO)
    inner = []
    for _ in range(5):
        t0 = time.perf_counter()
        simulate(sc, build_controller(sc))
        inner.append(time.perf_counter() - t0)
    return {"process_wall_s_median": statistics.median(times), "loop_s_median": statistics.median(inner)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--bus", help="bus YAML (default: the best bus here)")
    ap.add_argument("--out", default=str(PROJECT_DIR / "docs" / "generated" / "bench_rig_timing.json"))
    args = ap.parse_args()
    cfg = load_bus_config(args.bus) if args.bus else pick_bus().config
    with tempfile.TemporaryDirectory() as tmp:
        bus_yaml = Path(tmp) / "bus.yaml"
        bus_yaml.write_text(yaml.safe_dump(cfg.model_dump(mode="json")))
        floor = round_trip_floor(cfg, 2000)
        base = {"p50_us": floor["p50"], "p99_us": floor["p99"], "max_us": floor["max"], "count": floor["count"]}
        rt = rig("realtime", bus_yaml, args.duration, Path(tmp) / "rt")
        ls = rig("lockstep", bus_yaml, 60.0, Path(tmp) / "ls")
    off = offline()
    res: dict[str, Any] = {
        "bus": cfg.model_dump(mode="json"),
        "baseline_round_trip": base,
        "realtime": rt,
        "lockstep": ls,
        "offline": off,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    res["ratios"] = {
        "realtime_latency_p50_over_raw_rtt_p50": rt["latency_us"]["p50"] / base["p50_us"],
        "lockstep_speedup_over_real_time": 60.0 / ls["wall_s"],
    }
    print(f"bus: {cfg.interface} {cfg.channel}")
    print(
        f"baseline raw round trip      p50 {base['p50_us']:7.0f} us  p99 {base['p99_us']:7.0f} us  "
        f"max {base['max_us']:7.0f} us"
    )
    lat = rt["latency_us"]
    print(
        f"real time {args.duration:g} s at 100 Hz    p50 {lat['p50']:7.0f} us  p99 {lat['p99']:7.0f} us  "
        f"max {lat['max']:7.0f} us  deadline misses {rt['deadline_misses']}  jitter p99 {rt['jitter_us']['p99']:.0f} us"
    )
    print(f"  rig latency / raw round trip (p50): {res['ratios']['realtime_latency_p50_over_raw_rtt_p50']:.2f}")
    print(
        f"lockstep 60 s                {ls['wall_s']:.1f} s wall,"
        f" {res['ratios']['lockstep_speedup_over_real_time']:.1f}x faster than real time"
    )
    print(
        f"offline 60 s                 {off['loop_s_median'] * 1000:.0f} ms loop, "
        f"{off['process_wall_s_median']:.2f} s whole process (median of 5)"
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
