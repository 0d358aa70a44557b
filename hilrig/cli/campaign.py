"""`hilrig campaign CAMPAIGN.yaml`: many runs over controllers and drawn inputs, into one Parquet table.

Offline by default; over CAN in lockstep with --rig.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

#: Width of the progress bar, characters.
BAR = 30


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "campaign", help="run a campaign of cases (offline, or over CAN with --rig) into a Parquet table (resumes)"
    )
    p.add_argument("campaign", help="campaign YAML")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--out", help="campaign directory (default: runs/campaign-<name>)")
    p.add_argument(
        "--scheduler",
        help="run on Dask: 'local' (a LocalCluster of --workers processes) or a scheduler address, tcp://HOST:8786"
        " (needs hilrig[cluster])",
    )
    p.add_argument(
        "--rig",
        action="store_true",
        help="run each case over CAN in lockstep (hilrig run, a bus of its own per case): seconds a case where"
        " offline takes tens of milliseconds, so for small campaigns",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.campaign.runner import run_campaign
    from hilrig.campaign.spec import load_campaign
    from hilrig.errors import ConfigError

    if args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: give 1 or more")
    c = load_campaign(args.campaign)
    out = Path(args.out or Path("runs") / f"campaign-{c.name}")
    last = [0.0]

    def progress(done: int, total: int, elapsed: float) -> None:
        if elapsed - last[0] < 1.0 and done < total:
            return
        last[0] = elapsed
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("nan")
        filled = round(BAR * done / total) if total else BAR
        bar = "#" * filled + "." * (BAR - filled)
        print(
            f"hilrig campaign: [{bar}] {done}/{total} cases, {rate:.1f}/s, ETA {eta:.0f} s", file=sys.stderr, flush=True
        )

    def on_cluster(dashboard: str) -> None:
        print(f"hilrig campaign: Dask dashboard at {dashboard}", file=sys.stderr, flush=True)

    engine = "rig" if args.rig else "offline"
    r = run_campaign(c, out, args.workers, progress, scheduler=args.scheduler, on_cluster=on_cluster, engine=engine)
    print(
        f"hilrig campaign: {c.name}: {r.cases} cases ({r.ran} run, {r.resumed} already done), {r.failed} failed;"
        f" table {r.table}"
    )
    return 1 if r.failed else 0
