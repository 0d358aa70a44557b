"""Benchmark: attributing every miss of an hour at 1 kHz from its evidence files.

Makes an hour's evidence of a bad 1 kHz run: misses on 13.5 % of the steps, the controller's
slow steps on a third, a stall a second to each of two sentinels, and measures, in one process:

  write     one record added to its file (EventFile.add), against appending it to a list (the baseline);
  read      RunEvidence.read of the whole hour;
  attribute every miss (hilrig.verdict.attribution.attribute), per miss, and the peak memory growth.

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

from hilrig.paths import PROJECT_DIR
from hilrig.perf import median_time_s
from hilrig.verdict.attribution import RunEvidence, attribute
from hilrig.verdict.evidence import EventFile, event_file
from hilrig.verdict.reports import MISSES, STEPS, ControllerReport, DeadlineMiss, Outcome, StepTiming
from hilrig.verdict.sentinel_report import STALLS, SentinelReport

DEADLINE_S = 0.0005
PERIOD_S = 0.001


def write_hour(run_dir: Path, minutes: float, seed: int = 1) -> tuple[int, int, list[SentinelReport]]:
    """An hour's evidence files in *run_dir*: the misses and slow steps written, and the sentinels."""
    rnd = random.Random(seed)
    misses = event_file(run_dir, "conductor", MISSES)
    slow = event_file(run_dir, "controller", STEPS)
    sentinels = [EventFile(STALLS.path(run_dir, f"sentinel-cpu{c}"), STALLS, tuple) for c in (0, 1)]
    assert misses is not None and slow is not None
    for k in range(int(minutes * 60 / PERIOD_S)):
        t = 100.0 + k * PERIOD_S
        if rnd.random() < 0.34:
            took = rnd.uniform(0.0003, 0.0009)
            slow.add(StepTiming(step=k & 0xFF, arrived=t, law_begin=t, law_end=t + took, sent=t + took, runq_s=0.0))
        if rnd.random() < 0.135:  # 487 267 of 3.6 million
            misses.add(DeadlineMiss(step=k, t_sent=t, latency_s=0.0007, wake_late_s=0.0))
        if k % 1000 == 0:
            sentinels[k // 1000 % 2].add((t + rnd.uniform(0, 0.001), rnd.choice((0.0012, 0.003, 0.02))))
    for f in (misses, slow, *sentinels):
        f.close()
    reports = [SentinelReport(period_s=PERIOD_S, cpu=c, stall_threshold_s=0.001, fifo=True) for c in (0, 1)]
    return misses.count, slow.count, reports


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=PROJECT_DIR / "docs" / "generated" / "bench_evidence.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        event = StepTiming(step=3, arrived=1.0, law_begin=1.0, law_end=1.0007, sent=1.0007, runq_s=0.0)
        f = event_file(d / "cost", "controller", STEPS)
        assert f is not None
        n = 100_000

        def keeping() -> None:
            kept: list[StepTiming] = []
            for _ in range(n):
                kept.append(event)

        def adding() -> None:
            for _ in range(n):
                f.add(event)

        keep_us = median_time_s(keeping, args.repeats) / n * 1e6
        add_us = median_time_s(adding, args.repeats) / n * 1e6
        f.close()
        t0 = time.perf_counter()
        n_misses, n_steps, sentinels = write_hour(d / "run", args.minutes)
        made_s = time.perf_counter() - t0
        disk = sum(p.stat().st_size for p in (d / "run" / "evidence").iterdir())
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t0 = time.perf_counter()
        ctl = ControllerReport(outcome=Outcome.COMPLETED, cpu=1, slow_steps=n_steps)
        ev = RunEvidence.read(d / "run", "conductor", n_misses, ctl, sentinels)
        read_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        att = attribute(ev.misses, ev.steps, ev.host, DEADLINE_S, PERIOD_S)
        attribute_s = time.perf_counter() - t0
        rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        if len(att.causes) != len(ev.misses):
            raise SystemExit(f"{len(att.causes)} of {len(ev.misses)} misses attributed")
        row = {
            "minutes": args.minutes,
            "misses": len(ev.misses),
            "attributed": len(att.causes),
            "by_cause": att.as_dict(),
            "slow_steps": len(ev.steps),
            "stall_spans_on_the_controllers_cpu": len(ev.host),
            "evidence_bytes": disk,
            "evidence_bytes_per_hour": disk / args.minutes * 60,
            "write_us": add_us,
            "keep_us": keep_us,
            "write_over_keep": add_us / keep_us,
            "made_s": made_s,
            "read_s": read_s,
            "attribute_s": attribute_s,
            "attribute_us_per_miss": attribute_s / len(att.causes) * 1e6,
            "peak_rss_growth_mib": (rss1 - rss0) / 1024,
        }
    print(
        f"{row['minutes']:g} min at 1 kHz: {row['attributed']} of {row['misses']} misses attributed from the files;"
        f" evidence {disk / 1e6:.0f} MB"
        f" ({row['evidence_bytes_per_hour'] / 1e6:.0f} MB/h); write {add_us:.2f} us an event against keep"
        f" {keep_us:.2f} us ({row['write_over_keep']:.1f}x); read {read_s:.1f} s; attribute {attribute_s:.1f} s,"
        f" {row['attribute_us_per_miss']:.1f} us a miss; peak memory +{row['peak_rss_growth_mib']:.0f} MiB",
        flush=True,
    )
    args.out.write_text(json.dumps({"repeats": args.repeats, **row}, indent=2) + "\n")
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
