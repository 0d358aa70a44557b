"""`hilrig arm` / the explicit arm step on a real rig: the controller commands nothing before it."""

from __future__ import annotations

import argparse

from hilrig.cli.busargs import add_binding_arg, add_bus_args, resolve_binding, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("arm", help="arm the controller by hand (a rig run's conductor arms it by itself)")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="realtime")
    p.add_argument("--disarm", action="store_true", help="disarm instead: the controller stops commanding")
    p.add_argument("--yes", action="store_true", help="confirm: the servo may move once armed")
    p.add_argument("--scenario", default="paper_fig4", help="the run's scenario: the probe's period and limits")
    p.add_argument(
        "--no-probe", action="store_true", help="skip the listen-only probe that must pass before ARM is sent"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.errors import HilrigError
    from hilrig.nodes.operator import send_operator_command
    from hilrig.protocol.vocabulary import OperatorControlCommand

    choice = resolve_bus(args)
    if not args.disarm and not args.yes:
        raise HilrigError("arming lets the controller move the servo: repeat with --yes to confirm")
    command = OperatorControlCommand.DISARM if args.disarm else OperatorControlCommand.ARM
    if command is OperatorControlCommand.ARM and not args.no_probe:
        # Nothing moves a servo by surprise: listen first, and arm only a bus that is as expected.
        from hilrig.rig.probe import probe_bus
        from hilrig.scenario import load_scenario

        sc = load_scenario(args.scenario)
        findings = probe_bus(choice.config, sc.sample_time, sc.guard, 2.0, resolve_binding(args))
        failed = [f for f in findings if not f.ok]
        if failed:
            lines = "; ".join(f"{f.name}: {f.detail} (fix: {f.fix})" for f in failed)
            raise HilrigError(f"not arming: the probe of the bus failed: {lines}")
    send_operator_command(choice.config, command, args.mode)
    print(f"hilrig arm: {'disarm' if args.disarm else 'arm'} sent on {choice.config.interface}")
    return 0
