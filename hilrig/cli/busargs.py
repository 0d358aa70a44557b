"""The --bus option every bus-facing subcommand takes."""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

from hilrig.bus import BusChoice, BusConfig, lan_warning, load_bus_config, pick_bus

if TYPE_CHECKING:
    from hilrig.protocol.binding import Binding
    from hilrig.rig.arming import Consent


def add_bus_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bus", help="bus YAML (configs/buses/); default: the best bus this machine has")
    p.add_argument("--bus-json", help=argparse.SUPPRESS)  # a resolved config, passed from `hilrig run` to its nodes


def add_binding_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--binding",
        help="the frame map of a rig's own DBC: a YAML path or a name in configs/bindings/ (default: hilrig's DBC)",
    )


def resolve_binding(args: argparse.Namespace) -> Binding | None:
    """The binding of --binding, compiled and checked against its DBC; None for hilrig's own."""
    if not getattr(args, "binding", None):
        return None
    from hilrig.protocol.binding import load_binding

    return load_binding(args.binding)


def add_consent_args(p: argparse.ArgumentParser, emulator: bool = False) -> None:
    """The operator's say before a real bus is armed (hilrig.rig.arming); a virtual bus needs none."""
    p.add_argument(
        "--yes",
        action="store_true",
        help="on a real bus: consent to arming after the probe passes (else asked at the terminal, or refused)",
    )
    if emulator:
        p.add_argument(
            "--emulator-on-real-bus",
            action="store_true",
            help="let the plant emulator join a real bus: a bench with no platform on it (the probe checks)",
        )


def consent_of(args: argparse.Namespace) -> Consent:
    from hilrig.rig.arming import Consent, terminal_ask

    return Consent(yes=args.yes, emulator_on_real_bus=getattr(args, "emulator_on_real_bus", False), ask=terminal_ask())


def add_background_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--background", action="store_true", help="run at lower priority (real-time runs)")
    p.add_argument(
        "--batch-ms",
        type=float,
        default=0.0,
        help="read the bus in batches this far apart instead of waking at every frame (0: every frame)",
    )


def apply_background(args: argparse.Namespace) -> float:
    """A listen-only node yields the CPU to the control loop: lower priority (--background) and batched reads.

    Returns the batch period, in seconds, it should read with (0: block on each frame).
    """
    if args.background:
        from hilrig.nodes.common import background_setup

        background_setup()
    return float(args.batch_ms) / 1000.0


def resolve_bus(args: argparse.Namespace, isolated: bool = False) -> BusChoice:
    """The bus of --bus, or the best one here (*isolated*: on a port of its own, see pick_bus)."""
    if getattr(args, "bus_json", None):
        return BusChoice(BusConfig.model_validate(json.loads(args.bus_json)), "given by hilrig run")
    if args.bus:
        choice = BusChoice(load_bus_config(args.bus), f"from {args.bus}")
        warning = lan_warning(choice.config)
        if warning:
            print(f"hilrig: {warning}", file=sys.stderr)
        return choice
    return pick_bus(isolated)
