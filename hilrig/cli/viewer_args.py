"""The viewer options shared by `hilrig monitor`, `hilrig run` and `hilrig view`."""

from __future__ import annotations

import argparse
import os

from hilrig.observe.viewer import ViewerSpec


def add_viewer_args(p: argparse.ArgumentParser, default: str = "none") -> None:
    g = p.add_argument_group("viewer (the recording is always saved as recording.rrd)")
    g.add_argument(
        "--viewer",
        choices=["none", "auto", "spawn", "web"],
        default=default,
        help="spawn: native viewer; web: web viewer on localhost; auto: spawn when a display exists",
    )
    g.add_argument(
        "--connect",
        metavar="URL",
        help="stream to a viewer already running at URL (e.g. rerun+http://127.0.0.1:9876/proxy)",
    )
    g.add_argument("--grpc-port", type=int, default=9876)
    g.add_argument("--web-port", type=int, default=9090)


def viewer_spec(args: argparse.Namespace) -> ViewerSpec:
    if args.connect:
        return ViewerSpec("connect", args.connect, args.grpc_port, args.web_port)
    kind = args.viewer
    if kind == "auto":
        kind = "spawn" if (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) else "none"
    return ViewerSpec(kind, None, args.grpc_port, args.web_port)
