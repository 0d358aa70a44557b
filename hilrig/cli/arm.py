"""`hilrig arm` / the explicit arm step on a real rig: the controller commands nothing before it."""

from __future__ import annotations

import argparse

from hilrig.cli.busargs import add_bus_args, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("arm", help="arm the controller by hand (a rig run's conductor arms it by itself)")
    add_bus_args(p)
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="realtime")
    p.add_argument("--disarm", action="store_true", help="disarm instead: the controller stops commanding")
    p.add_argument("--yes", action="store_true", help="confirm: the servo may move once armed")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.errors import HilrigError
    from hilrig.nodes.operator import send_operator_command
    from hilrig.protocol.vocabulary import OperatorControlCommand

    choice = resolve_bus(args)
    if not args.disarm and not args.yes:
        raise HilrigError("arming lets the controller move the servo: repeat with --yes to confirm")
    command = OperatorControlCommand.DISARM if args.disarm else OperatorControlCommand.ARM
    send_operator_command(choice.config, command, args.mode)
    print(f"hilrig arm: {'disarm' if args.disarm else 'arm'} sent on {choice.config.interface}")
    return 0
