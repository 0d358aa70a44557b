#!/usr/bin/env python3
"""A series of real-time rig runs: how often a run passes, fails or is inconclusive here, and why.

    .venv/bin/python tools/realtime_series.py [--runs 20] [--duration 20] [--rate-hz 100] [--out DIR]
    .venv/bin/python tools/realtime_series.py --pin-pairs --runs 40 ...   # the pinning study

Each run is `hilrig run paper_fig4 --mode realtime` on a bus of its own. With --pin-pairs,
runs alternate pinned (timing.pin_cpus true) and unpinned, so the host's mood over the
hour falls on both alike, and the summary is given for each arm.

The script prints
one line per run and a summary (verdicts, deadline misses by cause, host stalls, runs that
ended early), and saves them as series.json in --out. Not a CI step: its figures go in
the issue notes. Run it on an otherwise idle machine; the host's own stalls are part of
what it measures, and the sentinel tells them apart.
"""

from __future__ import annotations

import argparse
import collections
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from hilrig.perf import paper_scenario


def _us(v: float | None) -> str:
    return "-" if v is None else f"{v:.0f} us"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rate-hz", type=float, default=100.0, help="sample rate (the scenario's is 100 Hz)")
    ap.add_argument("--out", type=Path, default=Path("runs/realtime-series"))
    ap.add_argument(
        "--no-pin", action="store_true", help="timing.pin_cpus false: the emulator and the controller not pinned"
    )
    ap.add_argument("--pin-pairs", action="store_true", help="alternate pinned and unpinned runs, and summarise each")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        scenarios = {
            pin: paper_scenario(
                Path(tmp) / f"series-{'pinned' if pin else 'unpinned'}.yaml",
                1.0 / args.rate_hz,
                "enhanced_mfac",
                duration=args.duration,
                judge_tracking=False,
                deadline_s=0.002,
                watchdog_s=0.03,
                max_deadline_misses=0,
                pinned_sentinels=True,
                pin_cpus=pin,
            )
            for pin in (True, False)
        }
        for i in range(args.runs):
            pinned = (i % 2 == 0) if args.pin_pairs else not args.no_pin
            out = args.out / f"run-{i:02d}"
            cmd = [sys.executable, "-m", "hilrig", "run", str(scenarios[pinned]), "--mode", "realtime"]
            cmd += ["--out", str(out)]
            r = subprocess.run([*cmd, "--quiet", "--no-monitor"], capture_output=True, text=True, timeout=600)
            if not (out / "metrics.json").exists():
                print(f"run {i:2d}: no metrics.json (exit {r.returncode}): {r.stderr[-500:]}", flush=True)
                continue
            m = json.loads((out / "metrics.json").read_text())
            t = m["timing"]
            row = {
                "run": i,
                "pinned": pinned,
                "exit": r.returncode,
                "verdict": m["verdict"],
                "conductor": m["conductor"]["outcome"],
                "cycles": t["cycles"],
                "planned": t["cycles_planned"],
                "misses": t["deadline_misses"],
                "by_cause": t.get("misses_by_cause") or {},
                "excused_by": t.get("misses_excused_by") or {},
                "host_stalls": t.get("host_stalls"),
                "latency_p99_us": t["latency_us"]["p99"],
                "latency_max_us": t["latency_us"]["max"],
                # The verdict's figure: the response on the bus (the conductor's socket).
                "response_p99_us": t["response_us"]["p99"],
                "response_max_us": t["response_us"]["max"],
                "controller_silences": m["conductor"]["controller_silences"],
                "jitter_max_us": t["jitter_us"]["max"],
                "failsafe_steps": t["failsafe_steps"],
                "scheduling": m["controller_node"]["scheduling"],
            }
            rows.append(row)
            print(
                f"run {i:2d}: {row['verdict']:12s} {row['conductor']:15s} {row['cycles']}/{row['planned']} cycles,"
                f" {row['misses']} misses {row['by_cause']} (host's by {row['excused_by']}),"
                f" {row['host_stalls']} host stalls,"
                f" response p99 {_us(row['response_p99_us'])}, max {_us(row['response_max_us'])},"
                f" platform latency p99 {_us(row['latency_p99_us'])}, max {_us(row['latency_max_us'])},"
                f" {row['controller_silences']} silences held,"
                f" jitter max {_us(row['jitter_max_us'])}, {row['failsafe_steps']} failsafe steps",
                flush=True,
            )
    if args.pin_pairs:
        summary = {
            arm: _summary([r for r in rows if r["pinned"] == pin])
            for arm, pin in (("pinned", True), ("unpinned", False))
        }
        for arm, s in summary.items():
            print(f"summary, {arm}: {s}")
    else:
        summary = _summary(rows)
        print(f"summary: {summary}")
    (args.out / "series.json").write_text(json.dumps({"summary": summary, "runs": rows}, indent=2) + "\n")
    return 0


def _median(values: list[float]) -> float | None:
    v = sorted(values)
    return v[len(v) // 2] if v else None


def _summary(rows: list[dict]) -> dict:
    causes: collections.Counter[str] = collections.Counter()
    excused: collections.Counter[str] = collections.Counter()
    for r in rows:
        causes.update(r["by_cause"])
        excused.update(r["excused_by"])
    return {
        "runs": len(rows),
        "pinned": sorted({r["pinned"] for r in rows}),
        "verdicts": dict(collections.Counter(r["verdict"] for r in rows)),
        "misses_by_cause": dict(causes),
        "host_misses_by_evidence": dict(excused),
        "ended_early": sum(r["cycles"] < r["planned"] for r in rows),
        "host_stalls_median": _median([r["host_stalls"] for r in rows if r["host_stalls"] is not None]),
        "response_p99_us_median": _median([r["response_p99_us"] for r in rows if r["response_p99_us"] is not None]),
        "response_max_us_median": _median([r["response_max_us"] for r in rows if r["response_max_us"] is not None]),
        "jitter_max_us_median": _median([r["jitter_max_us"] for r in rows if r["jitter_max_us"] is not None]),
    }


if __name__ == "__main__":
    sys.exit(main())
