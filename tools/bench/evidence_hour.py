"""Benchmark: attributing every miss of an hour at 1 kHz from its evidence files, against the reports' lists.

The hour at 1 kHz (2026-12-20) had 487 267 misses; its reports kept the first 10 000 of
each list, and 4 804 misses were attributed. The nodes now stream every event to the
run's `evidence/` (hilrig.nodes.evidence) and attribution reads them in batches
(hilrig.run.attribution.attribute_evidence). This makes an hour of that size: misses on a
third of the steps, slow steps on a third (a 1 kHz run here had 3797 in 10 000), a stall a
second to each of two sentinels, and measures, in one process, the same run:

  write     one event's record added to its file (EventFile.add), against keeping it in a
            report's list (bounded.keep), the baseline: the node's cost of streaming;
  read      Evidence.read of the whole hour;
  attribute every miss, per miss, against attribute() on the lists' first 10 000 (the
            baseline: what each miss cost before), and the process's peak memory growth.

    .venv/bin/python tools/bench/evidence_hour.py [--minutes 60] [--repeats 3]
Writes docs/generated/bench_evidence.json. Not a CI step.
"""

from __future__ import annotations

import argparse
import json
import random
import resource
import tempfile
import time
from pathlib import Path

from hilrig.nodes.bounded import MAX_EVENTS, keep
from hilrig.nodes.evidence import EventFile, event_file
from hilrig.nodes.reports import MISSES, SLOW_STEPS, DeadlineMiss, SlowStep
from hilrig.nodes.sentinel import STALLS
from hilrig.paths import PROJECT_DIR
from hilrig.perf import median_time_s
from hilrig.run.attribution import Evidence, Stall, attribute, attribute_evidence

DEADLINE_S = 0.0005
PERIOD_S = 0.001


def write_hour(run_dir: Path, minutes: float, seed: int = 1) -> tuple[list[DeadlineMiss], list[SlowStep], list[Stall]]:
    """An hour's evidence files in *run_dir*; returns the lists' first MAX_EVENTS, as the reports keep them."""
    rnd = random.Random(seed)
    misses = event_file(run_dir, "conductor", MISSES)
    slow = event_file(run_dir, "controller", SLOW_STEPS)
    sentinels = [EventFile(STALLS.path(run_dir, f"sentinel-cpu{c}"), STALLS, tuple) for c in (0, 1)]
    kept_m: list[DeadlineMiss] = []
    kept_s: list[SlowStep] = []
    kept_t: list[Stall] = []
    assert misses is not None and slow is not None
    for k in range(int(minutes * 60 / PERIOD_S)):
        t = 100.0 + k * PERIOD_S
        if rnd.random() < 0.34:
            s = SlowStep(step=k & 0xFF, t_rx=t + 0.0002, compute_s=rnd.uniform(0.0002, 0.0009), cpu_s=0.0002)
            keep(kept_s, s, file=slow)
        if rnd.random() < 0.135:  # 487 267 of 3.6 million
            keep(kept_m, DeadlineMiss(step=k, t_sent=t, latency_s=0.0007, wake_late_s=0.0), file=misses)
        if k % 1000 == 0:
            stall = (t + rnd.uniform(0, 0.001), rnd.choice((0.0012, 0.003, 0.02)))
            sentinels[k // 1000 % 2].add(stall)
            keep(kept_t, Stall(*stall))
    for f in (misses, slow, *sentinels):
        f.close()
    return kept_m, kept_s, kept_t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=PROJECT_DIR / "docs" / "generated" / "bench_evidence.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        event = SlowStep(step=3, t_rx=1.0, compute_s=0.0007, cpu_s=0.0002)
        f = event_file(d / "cost", "controller", SLOW_STEPS)
        assert f is not None
        n = 100_000

        def keeping() -> None:
            for _ in range(n):
                keep([], event)

        def adding() -> None:
            for _ in range(n):
                f.add(event)

        keep_us = median_time_s(keeping, args.repeats) / n * 1e6
        add_us = median_time_s(adding, args.repeats) / n * 1e6
        f.close()
        t0 = time.perf_counter()
        kept_m, kept_s, kept_t = write_hour(d / "run", args.minutes)
        made_s = time.perf_counter() - t0
        disk = sum(p.stat().st_size for p in (d / "run" / "evidence").iterdir())
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t0 = time.perf_counter()
        ev = Evidence.read(d / "run", "conductor")
        assert ev is not None
        read_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        att = attribute_evidence(ev, DEADLINE_S)
        attribute_s = time.perf_counter() - t0
        rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        lists_s = median_time_s(lambda: attribute(kept_m, kept_s, kept_t, DEADLINE_S), args.repeats)
        if len(att.causes) != len(ev.misses):
            raise SystemExit(f"{len(att.causes)} of {len(ev.misses)} misses attributed")
        row = {
            "minutes": args.minutes,
            "misses": len(ev.misses),
            "attributed": len(att.causes),
            "by_cause": att.as_dict(),
            "slow_steps": len(ev.slow),
            "stalls": len(ev.stalls),
            "evidence_bytes": disk,
            "evidence_bytes_per_hour": disk / args.minutes * 60,
            "write_us": add_us,
            "keep_us": keep_us,
            "write_over_keep": add_us / keep_us,
            "made_s": made_s,
            "read_s": read_s,
            "attribute_s": attribute_s,
            "attribute_us_per_miss": attribute_s / len(att.causes) * 1e6,
            "lists_us_per_miss": lists_s / len(kept_m) * 1e6,
            "files_over_lists_per_miss": (attribute_s / len(att.causes)) / (lists_s / len(kept_m)),
            "peak_rss_growth_mib": (rss1 - rss0) / 1024,
            "reports_would_attribute": len(kept_m),
        }
    print(
        f"{row['minutes']:g} min at 1 kHz: {row['attributed']} of {row['misses']} misses attributed from the files"
        f" (the reports' lists: {row['reports_would_attribute']}); evidence {disk / 1e6:.0f} MB"
        f" ({row['evidence_bytes_per_hour'] / 1e6:.0f} MB/h); write {add_us:.2f} us an event against keep"
        f" {keep_us:.2f} us ({row['write_over_keep']:.1f}x); read {read_s:.1f} s; attribute {attribute_s:.1f} s,"
        f" {row['attribute_us_per_miss']:.1f} us a miss against {row['lists_us_per_miss']:.1f} us from the lists"
        f" ({row['files_over_lists_per_miss']:.2f}x); peak memory +{row['peak_rss_growth_mib']:.0f} MiB",
        flush=True,
    )
    args.out.write_text(json.dumps({"repeats": args.repeats, "max_events": MAX_EVENTS, **row}, indent=2) + "\n")
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
