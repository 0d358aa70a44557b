"""`hilrig estop`: emergency stop. Every node puts the servo in its failsafe and stops."""

from __future__ import annotations

import argparse

from hilrig.cli.busargs import add_binding_arg, add_bus_args, resolve_binding, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("estop", help="emergency stop: servo to failsafe, all nodes stop")
    add_bus_args(p)
    add_binding_arg(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.operator import send_emergency_stop

    choice = resolve_bus(args)
    frame_id = send_emergency_stop(choice.config, binding=resolve_binding(args))
    where = f"{choice.config.interface} {choice.config.channel or ''}".strip()
    print(f"hilrig estop: emergency stop sent on {where} (ID 0x{frame_id:03X})")
    return 0
