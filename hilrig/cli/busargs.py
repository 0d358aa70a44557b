"""The --bus option every bus-facing subcommand takes."""

from __future__ import annotations

import argparse
import json
import sys

from hilrig.bus import BusChoice, BusConfig, lan_warning, load_bus_config, pick_bus


def add_bus_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bus", help="bus YAML (configs/buses/); default: the best bus this machine has")
    p.add_argument("--bus-json", help=argparse.SUPPRESS)  # a resolved config, passed from `hilrig run` to its nodes


def add_background_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--background", action="store_true", help="run at lower priority (real-time runs)")


#: A background listener reads in batches this far apart (its kernel buffer holds the frames).
BACKGROUND_BATCH_S = float(__import__("os").environ.get("XB", "0.02"))


def apply_background(args: argparse.Namespace) -> float:
    """A listen-only node of a real-time run yields the CPU to the control loop.

    Returns the batch period it should read with: 0 (block on each frame) unless in the background.
    """
    if not args.background:
        return 0.0
    from hilrig.nodes.common import background_setup

    background_setup()
    return BACKGROUND_BATCH_S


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
