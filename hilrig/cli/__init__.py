"""The `hilrig` command. Each subcommand is a module of its own under hilrig.cli."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from hilrig.errors import (
    BUS_FIX,
    EXIT_BUS_LOST,
    EXIT_CONFIG,
    EXIT_INTERRUPTED,
    EXIT_PEER_LOST,
    BusLostError,
    ConfigError,
    HilrigError,
    PeerLostError,
)

#: Subcommand name -> module; each module has `register(subparsers)` and `run(args) -> int`.
SUBCOMMANDS: dict[str, str] = {
    "sim": "hilrig.cli.sim",
    "campaign": "hilrig.cli.campaign",
    "tune": "hilrig.cli.tune",
    "run": "hilrig.cli.run",
    "plant": "hilrig.cli.plant",
    "controller": "hilrig.cli.controller",
    "conductor": "hilrig.cli.conductor",
    "log": "hilrig.cli.log",
    "arm": "hilrig.cli.arm",
    "estop": "hilrig.cli.estop",
    "vcan": "hilrig.cli.vcan",
    "decode": "hilrig.cli.decode",
    "doctor": "hilrig.cli.doctor",
    "probe": "hilrig.cli.probe",
    "binding": "hilrig.cli.binding",
    "monitor": "hilrig.cli.monitor",
    "view": "hilrig.cli.view",
    "report": "hilrig.cli.report",
    "bench": "hilrig.cli.bench",
    "sentinel": "hilrig.cli.sentinel",
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of *command* alone, where it names one, or of every command.

    Only the named command's module is imported: a node's start is mostly its imports, and
    the stall sentinel, which needs none of the heavy ones, started in 0.1 s rather than
    1.1 s here (under the VM's emulation, seconds rather than half a minute).
    """
    parser = argparse.ArgumentParser(prog="hilrig", description="Hardware-in-the-loop yaw-control rig over CAN.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in [command] if command in SUBCOMMANDS else SUBCOMMANDS:
        importlib.import_module(SUBCOMMANDS[name]).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(next((w for w in words if not w.startswith("-")), None))
    args = parser.parse_args(words)
    try:
        code: int = args.func(args)
        return code
    except PeerLostError as exc:
        print(f"hilrig {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_PEER_LOST
    except BusLostError as exc:
        print(f"hilrig {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BUS_LOST
    except (ConfigError, HilrigError) as exc:
        print(f"hilrig {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print(f"hilrig {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        import can  # the listen-only commands meet a failed bus here, as python-can raised it

        if not isinstance(exc, can.CanError):
            raise
        print(f"hilrig {args.command}: error: the bus failed ({exc}): {BUS_FIX}", file=sys.stderr)
        return EXIT_BUS_LOST


if __name__ == "__main__":
    sys.exit(main())
