"""`hilrig report DIR [DIR ...]`: a figure per run and a markdown table that compares them."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="figures and a comparison table for run directories, or a campaign's report")
    p.add_argument("runs", nargs="+", help="run directories (from hilrig run or hilrig sim), or one campaign directory")
    p.add_argument("--out", default="runs/report", help="directory for report.md and the figures")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.run.report import write_report

    if len(args.runs) == 1 and (Path(args.runs[0]) / "results.parquet").is_file():
        from hilrig.campaign.report import write_campaign_report

        path = write_campaign_report(Path(args.runs[0]), Path(args.out))
        print("\n".join(path.read_text().splitlines()[4 : 4 + 2 + 8]))
        print(f"hilrig report: written to {path}")
        return 0

    path = write_report([Path(r) for r in args.runs], Path(args.out))
    print(path.read_text().split("\n\n")[1])
    print(f"hilrig report: written to {path}")
    return 0
