"""`hilrig controller SCENARIO.yaml`: the controller node."""

from __future__ import annotations

import argparse
from pathlib import Path

from hilrig.cli.busargs import add_bus_args, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("controller", help="run a firmware_model controller as a CAN node")
    p.add_argument("scenario")
    add_bus_args(p)
    p.add_argument("--controller", help="controller name or YAML path (default: the scenario's)")
    p.add_argument("--out", help="directory for controller.json")
    p.add_argument("--slow-ms", type=float, default=0.0, help="fault injection: add this much compute time per step")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.common import install_signal_handlers
    from hilrig.nodes.controller import run_controller
    from hilrig.scenario import build_controller, load_scenario

    install_signal_handlers()
    sc = load_scenario(args.scenario)
    ctl = build_controller(sc, args.controller)
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    return run_controller(sc, ctl, resolve_bus(args).config, out, args.slow_ms / 1000.0)
