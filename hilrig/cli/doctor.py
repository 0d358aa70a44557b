"""`hilrig doctor [--bus FILE]`: what this machine offers the rig; with --bus, what a real adapter shows."""

from __future__ import annotations

import argparse

from hilrig.doctor import Finding


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("doctor", help="report what this machine offers the rig, and how to fix what it lacks")
    p.add_argument(
        "--bus",
        help="a bus YAML (configs/buses/real-rig.example.yaml): open its adapter, listen sending nothing,"
        " and report its driver, bus state, error frames and the frames seen",
    )
    p.add_argument("--seconds", type=float, default=2.0, help="with --bus: how long to listen (default 2)")
    p.set_defaults(func=run)


def _print(findings: list[Finding]) -> None:
    for f in findings:
        mark = "ok " if f.ok else "-- "
        line = f"  {mark}{f.name:14s} {f.detail}"
        if f.fix:
            line += f"\n  {'':17s}-> {f.fix}"
        print(line)


def run(args: argparse.Namespace) -> int:
    if args.bus is not None:
        from hilrig.bus import load_bus_config
        from hilrig.errors import ConfigError
        from hilrig.rig.adapter import bus_findings

        if not args.seconds > 0:
            raise ConfigError(f"--seconds {args.seconds:g}: give a positive time")
        cfg = load_bus_config(args.bus)
        print(f"hilrig doctor: {args.bus}, listening {args.seconds:g} s, sending nothing")
        found = bus_findings(cfg, args.seconds)
        _print(found)
        ok = all(f.ok for f in found)
        print("  the adapter and the bus look sound" if ok else "  fix the findings above, then run it again")
        return 0 if ok else 1
    from hilrig.doctor import best_bus_summary, findings

    _print(findings())
    print(f"  best bus: {best_bus_summary()}")
    return 0
