"""`hilrig sentinel --out DIR [--cpu N]`: the host-stall sentinel (hilrig run starts it in real time)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sentinel", help="note the host's stalls until stopped (writes DIR/sentinel.json)")
    p.add_argument("--out", default=".", help="directory for sentinel.json")
    p.add_argument(
        "--cpu",
        type=int,
        default=None,
        help="pin it to this CPU, at SCHED_FIFO where allowed (sentinel-cpuN.json)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.process import install_signal_handlers
    from hilrig.nodes.sentinel import run_sentinel

    install_signal_handlers()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    return run_sentinel(out, cpu=args.cpu)
