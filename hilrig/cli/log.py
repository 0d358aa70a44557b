"""`hilrig log FILE`: a listen-only frame logger (.log candump format, .asc, .blf, ...)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hilrig.cli.busargs import add_background_arg, add_bus_args, apply_background, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("log", help="log every frame on the bus to a file")
    p.add_argument("file", help="frame log; the suffix picks the format (.log, .asc, .blf)")
    add_bus_args(p)
    p.add_argument("--forever", action="store_true", help="do not stop at the plant's end-of-run frame")
    p.add_argument("--append", action="store_true", help="add to an existing log instead of replacing it")
    add_background_arg(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.logger import run_logger
    from hilrig.nodes.process import install_signal_handlers

    install_signal_handlers()
    batch_s = apply_background(args)
    return run_logger(
        resolve_bus(args).config,
        Path(args.file),
        stop_on_rig_stop=not args.forever,
        batch_s=batch_s,
        append=args.append,
    )
