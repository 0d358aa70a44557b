"""`hilrig monitor`: a listen-only node that streams every frame to Rerun."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from hilrig.cli.busargs import (
    add_background_arg,
    add_binding_arg,
    add_bus_args,
    apply_background,
    resolve_binding,
    resolve_bus,
)
from hilrig.cli.viewer_args import add_viewer_args, viewer_spec


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("monitor", help="listen-only: decode every frame and stream it to Rerun")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--out", default=".", help="directory for the recording")
    p.add_argument("--recording", default="recording.rrd", help="its file name in --out (default: recording.rrd)")
    p.add_argument(
        "--recording-id",
        help="Rerun's recording id: files written under one id open as one recording (a restarted monitor's)",
    )
    p.add_argument("--scenario", help="scenario YAML, for the sample time and deadline")
    p.add_argument("--sample-time", type=float, default=0.01, help="without --scenario")
    p.add_argument("--forever", action="store_true", help="do not stop at the end-of-run frame")
    p.add_argument(
        "--resume-from",
        metavar="FRAME_LOG",
        help="joining a run mid-way: read the frames so far from the log the run's logger writes, then go on live",
    )
    p.add_argument(
        "--record-from",
        type=float,
        default=None,
        metavar="UNIX_TIME",
        help="with --resume-from: record the logged frames from this wall time on (default: all of them)",
    )
    add_viewer_args(p, default="auto")
    add_background_arg(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.nodes.monitor import run_monitor
    from hilrig.nodes.process import install_signal_handlers

    install_signal_handlers()
    batch_s = apply_background(args)
    dt, deadline = args.sample_time, None
    if args.scenario:
        from hilrig.scenario import load_scenario

        sc = load_scenario(args.scenario)
        dt, deadline = sc.sample_time, sc.timing.deadline_s
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bus, binding = resolve_bus(args).config, resolve_binding(args)
    rrd = out / args.recording
    resume = None
    if args.resume_from:
        from hilrig.nodes.monitor import Resume

        resume = Resume(Path(args.resume_from), -math.inf if args.record_from is None else args.record_from)
    return run_monitor(
        bus, rrd, viewer_spec(args), dt, deadline, args.forever, batch_s, binding, args.recording_id, resume
    )
