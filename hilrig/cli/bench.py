"""`hilrig bench`: the rig's speed and steadiness against the floor of the bus and the host."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="measure the rig against the bare bus and the host, in one run")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="10 s real-time runs, not 60 s; no scale runs")
    size.add_argument("--smoke", action="store_true", help="about a second a figure: to check the bench, not the rig")
    p.add_argument("--out", default="runs/bench.json", help="JSON of every figure (default: runs/bench.json)")
    p.add_argument("--markdown", help="also write the markdown tables here (docs/performance.md)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.perf import run_bench, to_json, to_markdown

    plan = "smoke" if args.smoke else "quick" if args.quick else "full"
    res = run_bench(plan, progress=lambda what: print(f"hilrig bench: {what}", flush=True))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(to_json(res))
    md = to_markdown(res)
    if args.markdown:
        Path(args.markdown).write_text(md)
    print(md)
    print(f"hilrig bench: written to {out}" + (f" and {args.markdown}" if args.markdown else ""))
    return 0
