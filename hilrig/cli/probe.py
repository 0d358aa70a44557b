"""`hilrig probe [SCENARIO] --bus BUS`: listen, send nothing, and say whether the controller may arm here."""

from __future__ import annotations

import argparse

from hilrig.cli.busargs import add_binding_arg, add_bus_args, resolve_binding, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("probe", help="listen-only check of a bus before arming: sensors, servo, load, errors")
    p.add_argument("scenario", nargs="?", default="paper_fig4", help="scenario (its sample time and limits)")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--seconds", type=float, default=2.0, help="how long to listen (default 2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.errors import ConfigError
    from hilrig.rig.probe import probe_bus
    from hilrig.scenario import load_scenario

    if not args.seconds > 0:
        raise ConfigError(f"--seconds {args.seconds:g}: give a positive time")
    sc = load_scenario(args.scenario)
    choice = resolve_bus(args)
    findings = probe_bus(choice.config, sc.sample_time, sc.guard, args.seconds, resolve_binding(args))
    print(f"hilrig probe: {choice.config.interface} {choice.config.channel or ''}, {args.seconds:g} s, sent nothing")
    for f in findings:
        print(f"  [{'ok' if f.ok else 'NO'}] {f.name:14s} {f.detail}" + (f"\n        fix: {f.fix}" if f.fix else ""))
    ok = all(f.ok for f in findings)
    print("  the controller may arm on this bus" if ok else "  do not arm: fix the findings above first")
    return 0 if ok else 1
