"""The --bus option every bus-facing subcommand takes."""

from __future__ import annotations

import argparse
import json

from hilrig.bus import BusChoice, BusConfig, load_bus_config, pick_bus


def add_bus_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bus", help="bus YAML (configs/buses/); default: the best bus this machine has")
    p.add_argument("--bus-json", help=argparse.SUPPRESS)  # a resolved config, passed from `hilrig run` to its nodes


def add_background_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--background", action="store_true", help="run at lower priority (real-time runs)")


def apply_background(args: argparse.Namespace) -> None:
    """A listen-only node of a real-time run yields the CPU to the control loop."""
    if args.background:
        from hilrig.nodes.common import background_setup

        background_setup()


def resolve_bus(args: argparse.Namespace) -> BusChoice:
    if getattr(args, "bus_json", None):
        return BusChoice(BusConfig.model_validate(json.loads(args.bus_json)), "given by hilrig run")
    if args.bus:
        return BusChoice(load_bus_config(args.bus), f"from {args.bus}")
    return pick_bus()
