"""Benchmark: campaign throughput on the local process pool and on a Dask LocalCluster, 1 and 2 workers.

The same cases (the first draws of configs/campaigns/robustness.yaml, every controller)
run in a fresh directory each time, so nothing resumes. Each setting runs --repeats
times; the figures are medians, and the ratios are against the 1-worker pool of this
same run, because the machine is shared and noisy. Wall time includes starting the
pool or the cluster: what a user waits for.

From the measured per-case cost c (1-worker pool) and the Dask overhead per case o (its
1-worker time over the pool's, per case), a cluster of W workers gives about
W / (c + o) cases per second while its scheduler keeps up; the figure for W = 16 is that
arithmetic, not a measurement (there is no 16-worker cluster here).

    .venv/bin/python tools/bench/campaign_scaling.py [--samples 10] [--repeats 3] [--smoke]
Writes docs/generated/bench_campaign_scaling.json and .md.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import yaml

from hilrig.campaign.runner import run_campaign
from hilrig.campaign.spec import load_campaign
from hilrig.paths import CONFIG_DIR, PROJECT_DIR
from hilrig.scenario import resolve_scenario_path

CAMPAIGN = CONFIG_DIR / "campaigns" / "robustness.yaml"
SETTINGS = (("pool", 1), ("pool", 2), ("dask", 1), ("dask", 2))
PROJECTED_WORKERS = 16


def measure(samples: int, repeats: int, duration: float | None) -> dict:
    c = load_campaign(CAMPAIGN).model_copy(update={"samples": samples})
    cases = samples * len(c.controllers)
    walls: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        if duration is not None:
            # The smoke run: the same draws on the base scenario cut short.
            data = yaml.safe_load(resolve_scenario_path(c.scenario).read_text())
            data["duration"] = duration
            (base / "short.yaml").write_text(yaml.safe_dump(data))
            c = c.model_copy(update={"scenario": "short.yaml", "base_dir": str(base)})
        for r in range(repeats):
            for engine, workers in SETTINGS:
                name = f"{engine}-{workers}"
                t0 = time.perf_counter()
                res = run_campaign(
                    c, base / f"{name}-{r}", workers=workers, scheduler="local" if engine == "dask" else None
                )
                walls.setdefault(name, []).append(time.perf_counter() - t0)
                if res.failed or res.ran != cases:
                    raise SystemExit(f"{name}: {res.failed} failed, {res.ran} of {cases} ran")
                print(f"  {name}: {cases} cases in {walls[name][-1]:.1f} s", flush=True)
    median = {k: statistics.median(v) for k, v in walls.items()}
    per_case = median["pool-1"] / cases
    overhead = max(median["dask-1"] - median["pool-1"], 0.0) / cases
    return {
        "campaign": str(CAMPAIGN.relative_to(PROJECT_DIR)),
        "cases": cases,
        "repeats": repeats,
        "scenario_duration_s": duration or 60.0,
        "wall_s": {k: {"median": median[k], "all": v} for k, v in walls.items()},
        "cases_per_s": {k: cases / median[k] for k in median},
        "speedup_over_pool_1": {k: median["pool-1"] / median[k] for k in median},
        "per_case_s": per_case,
        "dask_overhead_per_case_s": overhead,
        "projected": {
            "workers": PROJECTED_WORKERS,
            "cases_per_s": PROJECTED_WORKERS / (per_case + overhead),
            "note": "W / (c + o) from the figures above, assuming the scheduler keeps up; not measured",
        },
    }


def to_markdown(b: dict) -> str:
    lines = [
        f"Campaign throughput: {b['cases']} cases of `{b['campaign']}` ({b['scenario_duration_s']:g} s scenario),"
        f" median of {b['repeats']} runs, wall time including the pool's or the cluster's start.",
        "",
        "| setting | wall (s) | cases/s | speed-up over the 1-worker pool |",
        "| --- | --- | --- | --- |",
    ]
    for k in b["wall_s"]:
        lines.append(
            f"| {k} | {b['wall_s'][k]['median']:.1f} | {b['cases_per_s'][k]:.2f} | {b['speedup_over_pool_1'][k]:.2f} |"
        )
    p = b["projected"]
    lines += [
        "",
        f"Per case {b['per_case_s'] * 1000:.0f} ms on one worker;"
        f" Dask adds {b['dask_overhead_per_case_s'] * 1000:.0f} ms a case (its 1-worker wall over the pool's)."
        f" A {p['workers']}-worker cluster would give about"
        f" {p['cases_per_s']:.0f} cases/s ({p['note']}).",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=10, help="draws; every controller runs each (default 10)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--smoke", action="store_true", help="2 draws of a 1 s scenario, once: that it runs")
    ap.add_argument("--out", default=str(PROJECT_DIR / "docs" / "generated" / "bench_campaign_scaling.json"))
    args = ap.parse_args()
    b = measure(2, 1, 1.0) if args.smoke else measure(args.samples, args.repeats, None)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(b, indent=2) + "\n")
    md = to_markdown(b)
    out.with_suffix(".md").write_text(md)
    print(md)
    print(f"written to {out} and {out.with_suffix('.md')}")


if __name__ == "__main__":
    main()
