"""`hilrig binding FILE`: check a frame map against its DBC and print what it binds."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("binding", help="check a binding (a rig's DBC mapped to hilrig's roles) and print it")
    p.add_argument("binding", help="binding YAML, or a name in configs/bindings/ (hilrig, rig_example)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.protocol import Codec
    from hilrig.protocol.binding import describe, load_binding

    b = load_binding(args.binding)
    Codec(binding=b)  # its DBC beside hilrig's own: a name or an ID both use is an error here
    print("\n".join(describe(b)))
    print(
        "  lockstep: possible"
        if b.lockstep_capable
        else "  lockstep: no (needs a step signal on the trigger, the command and the reference); real time only"
    )
    return 0
