"""`hilrig decode [FILE]`: decode a frame log, or listen to a bus, with the DBC and the E2E checks."""

from __future__ import annotations

import argparse
import json
import sys

from hilrig.cli.busargs import add_binding_arg, add_bus_args, resolve_binding, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("decode", help="decode frames (a log file, or live and listen-only) to JSON lines")
    p.add_argument("file", nargs="?", help="frame log (.log candump -L, .asc, .blf); without it, listen to the bus")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--out", help="JSON-lines output (default: stdout)")
    p.add_argument("--forever", action="store_true", help="live: do not stop at the end-of-run frame")
    p.add_argument("--idle-timeout", type=float, help="live: stop after this many seconds without a frame")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:

    from hilrig.bus import enlarge_receive_buffer, open_bus
    from hilrig.nodes.process import announce_ready, install_signal_handlers
    from hilrig.observe.frame_log import read_frame_log
    from hilrig.protocol.decoding import FrameDecoder, live_messages

    install_signal_handlers()
    dec = FrameDecoder(resolve_binding(args))
    out = open(args.out, "w") if args.out else sys.stdout  # noqa: SIM115 - closed below
    try:
        if args.file:
            for rec in dec.records(read_frame_log(args.file)):
                out.write(json.dumps(rec) + "\n")
        else:
            with open_bus(resolve_bus(args).config) as bus:
                enlarge_receive_buffer(bus)
                announce_ready("decode")
                for rec in dec.records(live_messages(bus, not args.forever, args.idle_timeout)):
                    out.write(json.dumps(rec) + "\n")
    finally:
        if out is not sys.stdout:
            out.close()
    print(json.dumps(dec.tally.as_dict()), file=sys.stderr)
    return 0 if dec.tally.undecodable == 0 else 1
