"""`hilrig arm` / the explicit arm step on a real rig: the controller commands nothing before it."""

from __future__ import annotations

import argparse

from hilrig.cli.busargs import add_binding_arg, add_bus_args, add_consent_args, consent_of, resolve_binding, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("arm", help="arm the controller by hand (a rig run's conductor arms it by itself)")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="realtime")
    p.add_argument("--disarm", action="store_true", help="disarm instead: the controller stops commanding")
    add_consent_args(p)
    p.add_argument("--scenario", default="paper_fig4", help="the run's scenario: the probe's period and limits")
    p.add_argument(
        "--no-probe", action="store_true", help="skip the listen-only probe that must pass before ARM is sent"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.operator import send_operator_command
    from hilrig.protocol.vocabulary import OperatorControlCommand
    from hilrig.rig.arming import ArmingRefused, Plan, bus_reach, confirm
    from hilrig.scenario import build_controller, load_scenario

    choice = resolve_bus(args)
    command = OperatorControlCommand.DISARM if args.disarm else OperatorControlCommand.ARM
    if command is OperatorControlCommand.ARM:
        # Arming by hand is always the operator's step, on any bus: consent, and the probe first.
        sc = load_scenario(args.scenario)
        plan = Plan.of(sc, choice.config, resolve_binding(args), args.binding, build_controller(sc))
        reach = bus_reach(choice.config)
        if args.no_probe and reach.real:
            raise ArmingRefused(
                f"--no-probe is refused on a real bus ({reach.why}): the probe must pass before it is armed."
                " To re-arm a latched controller there, disarm it first (hilrig arm --disarm), which"
                " stops its commands, then arm it with the probe"
            )
        confirm(plan, consent_of(args), reach, probe=not args.no_probe)
    send_operator_command(choice.config, command, args.mode)
    print(f"hilrig arm: {'disarm' if args.disarm else 'arm'} sent on {choice.config.interface}")
    return 0
