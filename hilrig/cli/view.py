"""`hilrig view DIR-or-FRAMELOG`: replay a recorded frame log into Rerun, as the live view shows it."""

from __future__ import annotations

import argparse
from pathlib import Path

from hilrig.cli.busargs import add_binding_arg, resolve_binding
from hilrig.cli.viewer_args import add_viewer_args, viewer_spec


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="replay a frame log (BLF/ASC/candump) into Rerun")
    p.add_argument("source", help="a run directory (its frames.log) or a frame log file")
    p.add_argument("--out", help="recording to write (default: DIR/replay.rrd, or FRAMELOG.rrd)")
    p.add_argument("--sample-time", type=float, help="override the run's sample time")
    add_binding_arg(p)
    add_viewer_args(p, default="none")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:

    from hilrig.errors import HilrigError
    from hilrig.nodes.process import install_signal_handlers
    from hilrig.observe.channels import ChannelMapper
    from hilrig.observe.frame_log import read_frame_log
    from hilrig.observe.recorder import Recorder, start_web_viewer, stop_web_viewer
    from hilrig.observe.replay import pump, run_settings
    from hilrig.observe.viewer import ViewerSpec, web_url

    src = Path(args.source)
    if src.is_dir():
        log, run_dir, out = src / "frames.log", src, Path(args.out or src / "replay.rrd")
    else:
        log, run_dir, out = src, src.parent, Path(args.out or src.with_suffix(".rrd"))
    if not log.exists():
        raise HilrigError(f"{log}: no frame log here (give a run directory or a .log/.asc/.blf file)")
    st = run_settings(run_dir)
    spec = viewer_spec(args)
    live = spec if spec.kind in ("spawn", "connect") else ViewerSpec()
    with Recorder(out, live) as rec:
        tally = pump(
            read_frame_log(log),
            ChannelMapper(
                args.sample_time or st["sample_time"], st["deadline_s"], st["bitrate"], binding=resolve_binding(args)
            ),
            rec,
        )
    print(f"hilrig view: {sum(tally['by_name'].values())} frames from {log} -> {out}")
    if spec.kind == "web":
        install_signal_handlers()
        server = start_web_viewer(spec.grpc_port, spec.web_port, out)
        print(f"hilrig view: serving {out} at {web_url(spec)} (Ctrl-C to stop)", flush=True)
        try:
            return server.wait()
        finally:
            stop_web_viewer(server)
    return 0
