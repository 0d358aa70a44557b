#!/usr/bin/env python3
"""A soak: a long real-time run with random faults; no crash, flat memory, every fault accounted for.

    .venv/bin/python tools/soak.py [--minutes 10] [--faults 30] [--seed 1] [--out DIR]

The paper's plant at 100 Hz in real time, with faults drawn at random over the run (short
and long sensor losses, corruption, counter faults, implausible values, bias and noise
bursts, servo faults, lost commands). It samples every node's resident memory a minute
into the run and a minute before its end, and prints the run's verdict, each fault's
record, and the memory figures; soak.json in --out keeps them. Not a CI step: its
figures go in the issue notes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hilrig.perf import rss_kib

ROOT = Path(__file__).resolve().parents[1]
KINDS: list[dict[str, Any]] = [
    {"kind": "drop", "target": "Sensor", "duration": 0.02, "expect": {"reaction": "hold"}},
    {"kind": "corrupt", "target": "Sensor", "duration": 0.02, "expect": {"reaction": "hold"}},
    {"kind": "counter_skip", "target": "Sensor", "duration": 0.02, "expect": {"reaction": "hold"}},
    {"kind": "reorder", "target": "Sensor", "duration": 0.04, "expect": {"reaction": "hold"}},
    {"kind": "out_of_range", "target": "yaw_rate", "duration": 0.02, "expect": {"reaction": "hold"}},
    {
        "kind": "bias",
        "target": "yaw_angle",
        "duration": 1.0,
        "value": 1.0,
        "expect": {"detected": False, "reaction": "none"},
    },
    {
        "kind": "noise",
        "target": "yaw_rate",
        "duration": 1.0,
        "std": 2.0,
        "expect": {"detected": False, "reaction": "none"},
    },
    {"kind": "servo_slowed", "duration": 1.0, "rate_limit": 10.0, "expect": {"detected": False, "reaction": "none"}},
    {"kind": "drop", "target": "ServoCommand", "duration": 0.02, "expect": {"detected": False, "reaction": "none"}},
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--faults", type=int, default=30)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("runs/soak"))
    args = ap.parse_args()
    duration = args.minutes * 60.0
    rng = np.random.default_rng(args.seed)
    # Faults spread over the run, one at a time, 5 s apart at least, after the first 30 s.
    starts = np.sort(rng.choice(np.arange(30.0, duration - 10.0, 5.0), size=args.faults, replace=False))
    faults = []
    for t in starts:
        f = dict(KINDS[int(rng.integers(len(KINDS)))])
        f["start"] = float(t)
        f["expect"] = {"within_periods": 3, **f["expect"]}
        faults.append(f)
    scenario = yaml.safe_load((ROOT / "hilrig/configs/scenarios/paper_fig4.yaml").read_text())
    scenario.update(name="soak", duration=duration, faults=faults, acceptance={"max_rmse_after_10s_deg": None})
    scenario["timing"].update(max_deadline_misses=1_000_000)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "soak.yaml"
    path.write_text(yaml.safe_dump(scenario))
    run_dir = args.out / "run"
    samples: dict[str, dict[str, int]] = {}

    def sample(name: str, at: float) -> None:
        time.sleep(at)
        samples[name] = rss_kib(run_dir)

    for name, at in (("start", 60.0), ("end", duration - 60.0)):
        threading.Thread(target=sample, args=(name, at), daemon=True).start()
    t0 = time.monotonic()
    cmd = [sys.executable, "-m", "hilrig", "run", str(path), "--mode", "realtime", "--out", str(run_dir)]
    r = subprocess.run([*cmd, "--quiet", "--no-monitor"], capture_output=True, text=True)
    wall = time.monotonic() - t0
    m = json.loads((run_dir / "metrics.json").read_text())
    records = m["faults"]
    failed = [c for c in m["checks"] if c["name"].startswith("fault_") and not c["passed"]]
    result = {
        "exit": r.returncode,
        "verdict": m["verdict"],
        "cycles": [m["timing"]["cycles"], m["timing"]["cycles_planned"]],
        "wall_s": wall,
        "rss_kib": samples,
        "faults": len(records),
        "faults_injected": sum(f["injected"] > 0 for f in records),
        "faults_failing_their_check": [c["detail"] for c in failed],
        "deadline_misses": m["timing"]["deadline_misses"],
        "misses_by_cause": m["timing"]["misses_by_cause"],
        "events": m["events"],
    }
    print(json.dumps(result, indent=2))
    (args.out / "soak.json").write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
