"""`hilrig doctor`: what this machine offers (SocketCAN, vcan0, udp_multicast, viewer, display)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("doctor", help="report what this machine offers the rig, and how to fix what it lacks")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.doctor import best_bus_summary, findings

    for f in findings():
        mark = "ok " if f.ok else "-- "
        line = f"  {mark}{f.name:14s} {f.detail}"
        if f.fix:
            line += f"\n  {'':17s}-> {f.fix}"
        print(line)
    print(f"  best bus: {best_bus_summary()}")
    return 0
