"""Benchmark: can the Rerun monitor keep up with the rig? Medians of repeated runs.

It replays the frames of one lockstep run of the paper scenario (about 42,000 frames)
through the monitor's pipeline, and times:
  decode        DBC decode with E2E checks only (the baseline of this run);
  decode+map    plus the mapping to channels;
  monitor       plus batched Rerun logging (send_columns) to an .rrd file: what runs live;
  per-sample    the same with one rr.log call per sample instead of batches (for contrast).
Throughput is compared with the frame rates the rig produces: 720 frames/s in real time
at 100 Hz, and what the lockstep run itself reached (its fastest loop).

    .venv/bin/python tools/bench/monitor_throughput.py [--repeats 5]
Writes docs/generated/bench_monitor.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import can
import rerun as rr

from hilrig.errors import ProtocolError
from hilrig.observe.channels import ChannelMapper
from hilrig.observe.recorder import Recorder
from hilrig.paths import CONFIG_DIR, PROJECT_DIR
from hilrig.perf import median_time_s
from hilrig.protocol.decoding import FrameDecoder

SCENARIO = CONFIG_DIR / "scenarios" / "paper_fig4.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(PROJECT_DIR / "docs" / "generated" / "bench_monitor.json"))
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    subprocess.run(
        [
            sys.executable,
            "-m",
            "hilrig",
            "run",
            str(SCENARIO),
            "--mode",
            "lockstep",
            "--no-monitor",
            "--out",
            str(tmp / "run"),
            "--quiet",
        ],
        check=True,
        capture_output=True,
    )
    msgs = list(can.LogReader(str(tmp / "run" / "frames.log")))
    metrics = json.loads((tmp / "run" / "metrics.json").read_text())
    lockstep_fps = len(msgs) / metrics["wall_time_s"]

    def decode() -> None:
        dec = FrameDecoder()
        for m in msgs:
            dec.decode(m)

    def decode_map() -> None:
        dec, mapper = FrameDecoder(), ChannelMapper(0.01)
        for m in msgs:
            f = dec.decode(m)
            if not isinstance(f, ProtocolError):
                mapper.feed(f, m.timestamp, len(m.data))

    def monitor() -> None:
        dec, mapper = FrameDecoder(), ChannelMapper(0.01)
        with Recorder(tmp / "bench.rrd") as rec:
            for m in msgs:
                f = dec.decode(m)
                if not isinstance(f, ProtocolError):
                    rec.add(mapper.feed(f, m.timestamp, len(m.data)))

    subset = msgs[: len(msgs) // 10]

    def per_sample() -> None:
        dec, mapper = FrameDecoder(), ChannelMapper(0.01)
        stream = rr.RecordingStream("hilrig-bench")
        stream.save(str(tmp / "per_sample.rrd"))
        for m in subset:
            f = dec.decode(m)
            if isinstance(f, ProtocolError):
                continue
            for s in mapper.feed(f, m.timestamp, len(m.data)):
                stream.set_time("sim_time", duration=s.sim_time)
                stream.set_time("wall_time", timestamp=s.wall_time)
                stream.log(s.path, rr.Scalars(s.value))
        stream.disconnect()

    n = len(msgs)
    res = {
        "frames": n,
        "decode_s": median_time_s(decode, args.repeats),
        "decode_map_s": median_time_s(decode_map, args.repeats),
        "monitor_s": median_time_s(monitor, args.repeats),
        "per_sample_s_extrapolated": median_time_s(per_sample, max(1, args.repeats // 2)) * n / len(subset),
        "rig_realtime_fps": 720.0,
        "rig_lockstep_fps": lockstep_fps,
    }
    fps = {k: n / res[k] for k in ("decode_s", "decode_map_s", "monitor_s", "per_sample_s_extrapolated")}
    res["fps"] = fps
    res["monitor_headroom_realtime"] = fps["monitor_s"] / 720.0
    res["monitor_headroom_lockstep"] = fps["monitor_s"] / lockstep_fps
    res["monitor_vs_decode_cost"] = res["monitor_s"] / res["decode_s"]
    print(f"{n} frames of a 60 s lockstep run, median of {args.repeats}")
    for label, key in (
        ("decode (baseline)", "decode_s"),
        ("decode + map", "decode_map_s"),
        ("monitor (send_columns)", "monitor_s"),
        ("per-sample rr.log", "per_sample_s_extrapolated"),
    ):
        print(f"  {label:24s} {res[key]:6.2f} s  {fps[key]:8.0f} frames/s")
    print(f"  monitor / decode cost: {res['monitor_vs_decode_cost']:.2f}x")
    print(
        f"  headroom: {res['monitor_headroom_realtime']:.0f}x the real-time rig (720 frames/s), "
        f"{res['monitor_headroom_lockstep']:.2f}x the lockstep rig ({lockstep_fps:.0f} frames/s)"
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
