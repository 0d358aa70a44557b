"""Benchmark: what attributing a run's misses costs as the run grows, with the stalls indexed against scanned.

Each miss looks for the stalls in its window (hilrig.run.attribution.StallIndex). A scan of
every stall for every miss, as attribution did before the index, grows as the product of
the two: a long run at 1 kHz keeps up to 10 000 misses, and each sentinel up to 100 000
stalls. This times, on made-up misses and stalls of a host that stalls often (one a
7 ms miss's window, 1.2 to 30 ms long, and one of 0.5 s):

  scan      every stall looked at for every miss's window (the baseline of this run);
  index     StallIndex.overlapping, the lookup attribute() makes;
  attribute the whole of attribute() with the index, what a run's report waits for.

The scan and the index must find the same stalls for every window, or the bench stops.
Medians of --repeats; the ratios are scan over index, measured in the same run.

    .venv/bin/python tools/bench/attribution_scale.py [--repeats 3]
Writes docs/generated/bench_attribution.json.
"""

from __future__ import annotations

import argparse
import json
import random
from pathlib import Path

from hilrig.nodes.reports import DeadlineMiss
from hilrig.paths import PROJECT_DIR
from hilrig.perf import median_time_s
from hilrig.run.attribution import WAKE_LATE_S, Stall, StallIndex, attribute

DEADLINE_S = 0.0005
#: (misses, stalls): a short run's, then up to what a long one keeps.
SIZES = ((1000, 10_000), (2000, 20_000), (4000, 40_000))


def made_up(misses: int, stalls: int, seed: int = 1) -> tuple[list[DeadlineMiss], list[Stall]]:
    rnd = random.Random(seed)
    span = misses * 0.007
    ms = [DeadlineMiss(step=i, t_sent=i * 0.007, latency_s=0.001, wake_late_s=0.0) for i in range(misses)]
    ss = [Stall(rnd.uniform(0.0, span), rnd.choice((0.0012, 0.002, 0.004, 0.03))) for _ in range(stalls)]
    return ms, [*ss, Stall(span / 2, 0.5)]


def scan(stalls: list[Stall], start: float, end: float) -> list[Stall]:
    return [s for s in stalls if s.t < end and s.t + s.late > start]


def measure(misses: int, stalls: int, repeats: int) -> dict[str, float]:
    ms, ss = made_up(misses, stalls)
    index = StallIndex(ss)
    windows = [(m.t_sent - WAKE_LATE_S, m.t_sent + DEADLINE_S) for m in ms]
    for w in windows:
        if sorted(scan(ss, *w), key=lambda s: s.t) != sorted(index.overlapping(*w), key=lambda s: s.t):
            raise SystemExit(f"the index and the scan differ in the window {w}")
    scan_s = median_time_s(lambda: [scan(ss, *w) for w in windows], repeats)
    index_s = median_time_s(lambda: [index.overlapping(*w) for w in windows], repeats)
    whole_s = median_time_s(lambda: attribute(ms, [], ss, DEADLINE_S), repeats)
    return {
        "misses": misses,
        "stalls": stalls + 1,
        "scan_s": scan_s,
        "index_s": index_s,
        "attribute_s": whole_s,
        "scan_over_index": scan_s / index_s,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=PROJECT_DIR / "docs" / "generated" / "bench_attribution.json")
    args = ap.parse_args()
    rows = []
    for misses, stalls in SIZES:
        row = measure(misses, stalls, args.repeats)
        rows.append(row)
        print(
            f"{misses:6d} misses x {row['stalls']:6d} stalls: scan {row['scan_s']:8.3f} s,"
            f" index {row['index_s']:7.4f} s ({row['scan_over_index']:6.0f}x), attribute {row['attribute_s']:7.3f} s",
            flush=True,
        )
    args.out.write_text(json.dumps({"repeats": args.repeats, "rows": rows}, indent=2) + "\n")
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
