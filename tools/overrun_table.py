#!/usr/bin/env python3
"""The slow-law table of issue 30, measured: a controller slow on some steps only, one real-time run each.

    .venv/bin/python tools/overrun_table.py [--duration 30] [--out DIR]

Each row is `hilrig run paper_fig4 --mode realtime` at 100 Hz with a 2 ms deadline and one
`overrun` fault (hilrig.faults.spec.Overrun) for the whole run, or none (the control). It
prints a markdown table (misses, whose they are, the evidence that excused the host's,
the verdict) and saves it with the rows as overrun.json in --out. Not a CI step: its
figures go in the issue notes. A slow law must fail with at least 90 % of its misses on
the controller; the control must not fail.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from hilrig.perf import paper_scenario

CASES: list[tuple[str, dict | None]] = [
    ("unchanged (control)", None),
    ("blocks 5 ms, every 100th", {"every": 100, "extra_ms": 5.0, "how": "block"}),
    ("burns 5 ms of CPU, every 100th", {"every": 100, "extra_ms": 5.0, "how": "burn"}),
    ("blocks 3 ms, every 37th", {"every": 37, "extra_ms": 3.0, "how": "block"}),
    ("burns 3 ms, bursts of 5 every 200", {"every": 200, "burst": 5, "extra_ms": 3.0, "how": "burn"}),
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--out", type=Path, default=Path("runs/overrun-table"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (label, fault) in enumerate(CASES):
            path = paper_scenario(
                Path(tmp) / f"case{i}.yaml",
                0.01,
                "enhanced_mfac",
                duration=args.duration,
                judge_tracking=False,
                deadline_s=0.002,
                max_deadline_misses=0,
                peer_timeout_periods=1000,
            )
            if fault is not None:
                sc = yaml.safe_load(path.read_text())
                sc["faults"] = [{"kind": "overrun", "start": 0.0, **fault}]
                path.write_text(yaml.safe_dump(sc, sort_keys=False))
            out = args.out / f"case{i}"
            cmd = [sys.executable, "-m", "hilrig", "run", str(path), "--mode", "realtime", "--out", str(out)]
            r = subprocess.run([*cmd, "--quiet", "--no-monitor"], capture_output=True, text=True, timeout=900)
            if not (out / "metrics.json").exists():
                print(f"{label}: no metrics.json (exit {r.returncode}): {r.stderr[-500:]}", flush=True)
                continue
            m = json.loads((out / "metrics.json").read_text())
            t = m["timing"]
            by = t.get("misses_by_cause") or {}
            misses = t["deadline_misses"]
            rows.append(
                {
                    "law": label,
                    "fault": fault,
                    "misses": misses,
                    "controller": by.get("controller", 0),
                    "transport": by.get("transport", 0),
                    "host_stall": by.get("host_stall", 0),
                    "excused_by": t.get("misses_excused_by") or {},
                    "controller_share": by.get("controller", 0) / misses if misses else None,
                    "verdict": m["verdict"],
                    "host_stalls_seen": t.get("host_stalls"),
                    "cycles": t["cycles"],
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    lines = [
        "| the law | misses | controller | transport | host stall (run queue / sentinel) | verdict |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        ex = row["excused_by"]
        host = f"{row['host_stall']} ({ex.get('run_queue', 0)} / {ex.get('sentinel', 0)})"
        lines.append(
            f"| {row['law']} | {row['misses']} | {row['controller']} | {row['transport']} | {host} | {row['verdict']} |"
        )
    table = "\n".join(lines)
    print(table)
    (args.out / "overrun.json").write_text(json.dumps({"rows": rows, "table": table}, indent=2) + "\n")
    slow_ok = all(
        row["verdict"] == "fail" and (row["controller_share"] or 0) >= 0.9 for row in rows if row["fault"] is not None
    )
    control_ok = all(row["verdict"] != "fail" for row in rows if row["fault"] is None)
    return 0 if slow_ok and control_ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
