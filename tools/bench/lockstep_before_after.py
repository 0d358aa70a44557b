"""Benchmark: lockstep step time of this tree against an earlier commit, in the same run.

The two trees run the paper scenario in lockstep in turn (ABAB..., so that a noisy
spell of the shared machine hits both), on one udp_loopback bus each time, and the
step time is read from each run's frame log: the median gap between consecutive Sensor
frames, which leaves out process start-up. The floor, a raw python-can round trip
between two processes, is measured in the same run.

    .venv/bin/python tools/bench/lockstep_before_after.py --before a7dacc1 [--repeats 3] [--duration 20]
Writes docs/generated/bench_lockstep_before_after.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rig_timing import step_time_us

from hilrig.bus import BusConfig, free_udp_port
from hilrig.paths import PROJECT_DIR
from hilrig.perf import round_trip_floor


def free_udp_bus(tmp: Path) -> tuple[BusConfig, Path]:
    cfg = BusConfig(interface="udp_loopback", channel="239.74.163.7", options={"port": free_udp_port()})
    path = tmp / f"bus-{cfg.options['port']}.yaml"
    path.write_text(yaml.safe_dump(cfg.model_dump(mode="json")))
    return cfg, path


def lockstep_run(tree: Path, tmp: Path, duration: float, tag: str) -> dict[str, float]:
    _, bus = free_udp_bus(tmp)
    out = tmp / f"{tag}-{time.monotonic_ns()}"
    scenario = tree / "configs" / "scenarios" / "paper_fig4.yaml"
    env = {**os.environ, "PYTHONPATH": str(tree)}
    argv = [sys.executable, "-m", "hilrig", "run", str(scenario), "--mode", "lockstep", "--bus", str(bus)]
    argv += ["--duration", str(duration), "--out", str(out), "--quiet"]
    r = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=tree, check=False)
    st = step_time_us(out / "frames.log")
    if st is None:
        raise SystemExit(f"{tag}: no step time (exit {r.returncode}): {r.stdout[-2000:]}{r.stderr[-2000:]}")
    return st


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the commit to compare with")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--out", default=str(PROJECT_DIR / "docs" / "generated" / "bench_lockstep_before_after.json"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        before = tmp / "before"
        subprocess.run(
            ["git", "-C", str(PROJECT_DIR), "worktree", "add", "-q", "--detach", str(before), args.before], check=True
        )
        try:
            floor_cfg, _ = free_udp_bus(tmp)
            f = round_trip_floor(floor_cfg, 2000)
            floor = {"p50_us": f["p50"], "p99_us": f["p99"], "max_us": f["max"], "count": f["count"]}
            runs: dict[str, list[float]] = {"before": [], "after": []}
            for _ in range(args.repeats):
                for tag, tree in (("before", before), ("after", PROJECT_DIR)):
                    runs[tag].append(lockstep_run(tree, tmp, args.duration, tag)["p50"])
        finally:
            subprocess.run(["git", "-C", str(PROJECT_DIR), "worktree", "remove", "--force", str(before)], check=False)
    b, a = statistics.median(runs["before"]), statistics.median(runs["after"])
    res = {
        "before_commit": args.before,
        "after_commit": subprocess.run(
            ["git", "-C", str(PROJECT_DIR), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
        ).stdout.strip(),
        "duration_s": args.duration,
        "repeats": args.repeats,
        "floor_round_trip_us": floor,
        "step_time_p50_us": {"before": b, "after": a, "runs": runs},
        "after_over_before": a / b,
        "before_over_floor": b / floor["p50_us"],
        "after_over_floor": a / floor["p50_us"],
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    print(f"floor: raw round trip p50 {floor['p50_us']:.0f} us, p99 {floor['p99_us']:.0f} us")
    print(f"lockstep step time p50: before ({args.before}) {b:.0f} us, after {a:.0f} us: after/before {a / b:.3f}")
    print(f"  over the floor's p50: before {b / floor['p50_us']:.2f}x, after {a / floor['p50_us']:.2f}x")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
