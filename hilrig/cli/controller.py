"""`hilrig controller SCENARIO.yaml`: the controller node."""

from __future__ import annotations

import argparse
from pathlib import Path

from hilrig.cli.busargs import add_binding_arg, add_bus_args, resolve_binding, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("controller", help="run a firmware_model controller as a CAN node")
    p.add_argument("scenario")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--controller", help="controller name or YAML path (default: the scenario's)")
    p.add_argument("--out", help="directory for controller.json")
    p.add_argument("--slow-ms", type=float, default=0.0, help="fault injection: add this much CPU time to each step")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="compute and log every command, send none: each goes out as DryRunCommand, which no servo reads",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.controller import ControllerNode, run_controller
    from hilrig.nodes.process import install_signal_handlers
    from hilrig.scenario import build_controller, load_scenario

    install_signal_handlers()
    sc = load_scenario(args.scenario)
    ctl = build_controller(sc, args.controller)
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    bus = resolve_bus(args).config
    node = ControllerNode(sc, ctl, bus, out, args.slow_ms / 1000.0, dry_run=args.dry_run, binding=resolve_binding(args))
    return run_controller(node)
