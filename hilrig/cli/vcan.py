"""`hilrig vcan`: load vcan, create and raise a vcan interface (idempotent)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("vcan", help="bring up a SocketCAN vcan interface (needs root)")
    p.add_argument("--channel", default="vcan0")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.vcan import ensure_vcan

    print(f"hilrig vcan: {ensure_vcan(args.channel)}")
    return 0
