"""`hilrig estop`: emergency stop. Every node puts the servo in its failsafe and stops."""

from __future__ import annotations

import argparse

from hilrig.cli.busargs import add_bus_args, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("estop", help="emergency stop: servo to failsafe, all nodes stop")
    add_bus_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.operator import send_emergency_stop

    choice = resolve_bus(args)
    send_emergency_stop(choice.config)
    print(f"hilrig estop: emergency stop sent on {choice.config.interface} {choice.config.channel or ''}")
    return 0
