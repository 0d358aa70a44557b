"""`hilrig plant SCENARIO.yaml`: the plant-emulator node."""

from __future__ import annotations

import argparse
from pathlib import Path

from hilrig.cli.busargs import add_binding_arg, add_bus_args, resolve_binding, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plant", help="run the plant-emulator node on a CAN bus")
    p.add_argument("scenario")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    p.add_argument("--out", default=".", help="directory for its trace share and plant.json")
    p.add_argument(
        "--emulator-on-real-bus",
        action="store_true",
        help="let the emulator join a real bus: a bench with no platform on it",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.plant_emulator import run_plant
    from hilrig.nodes.process import install_signal_handlers
    from hilrig.scenario import load_scenario

    install_signal_handlers()
    sc = load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from hilrig.rig.arming import Consent, bus_reach, check_emulator

    bus = resolve_bus(args).config
    check_emulator(bus_reach(bus), Consent(emulator_on_real_bus=args.emulator_on_real_bus))
    return run_plant(sc, bus, args.mode, out, resolve_binding(args))
