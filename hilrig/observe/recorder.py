"""Streaming channels to Rerun: always to DIR/recording.rrd, and to a viewer when asked.

As the rerun examples do: setup (recording, sinks, blueprint, static styling once),
then bulk data in batches through `send_columns`, then teardown, which flushes the file.
The control loop never waits on this: it runs in the monitor process.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from hilrig.errors import HilrigError
from hilrig.observe.channels import CHANNELS, PANELS, Sample
from hilrig.observe.viewer import ViewerSpec, web_url

APP_ID = "hilrig"
SIM_TIME, WALL_TIME = "sim_time", "wall_time"


def blueprint() -> rrb.Blueprint:
    views = [rrb.TimeSeriesView(origin=origin, name=name) for origin, name in PANELS]
    return rrb.Blueprint(rrb.Grid(*views, grid_columns=2), rrb.TimePanel(timeline=SIM_TIME), collapse_panels=False)


def _rerun_cli() -> str:
    local = Path(sys.executable).parent / "rerun"
    found = str(local) if local.exists() else shutil.which("rerun")
    if found is None:
        raise HilrigError("the rerun CLI is not installed: pip install rerun-sdk (tools/setup-env does this)")
    return found


def viewer_command(kind: str, grpc_port: int, web_port: int, recording: Path | None = None) -> list[str]:
    """The rerun CLI's command line for a viewer on loopback only (it binds 0.0.0.0 unless told).

    *kind*: "web" (a gRPC server and the web viewer) or "spawn" (the native viewer; rr.spawn
    in rerun-sdk 0.41 takes no bind address, so hilrig starts it itself).
    """
    cmd = [_rerun_cli(), "--bind", "127.0.0.1", "--port", str(grpc_port)]
    if kind == "web":
        cmd += ["--serve-web", "--web-viewer-port", str(web_port)]
    return cmd + ([str(recording)] if recording is not None else ["--expect-data-soon"])


def start_web_viewer(
    grpc_port: int, web_port: int, recording: Path | None = None, kind: str = "web"
) -> subprocess.Popen[bytes]:
    """A viewer on loopback (viewer_command), in a session of its own: stop_web_viewer() ends
    it and every process the rerun launcher starts, and nothing outlives hilrig."""
    cmd = viewer_command(kind, grpc_port, web_port, recording)
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def stop_web_viewer(proc: subprocess.Popen[bytes]) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


#: Chunks a recording file takes before the next one begins. The file sink keeps about
#: 480 bytes for each chunk written until the file closes (its index, it seems): a monitor
#: at 500 Hz, one chunk per channel every 0.2 s, grew 3 MB a minute, 140 to 172 MB in a
#: 10-minute run. Over 100 000 steps of synthetic frames its pipeline grew 10.6 MB with one
#: file, 1.2 MB with batches ten times larger, and 0 with a new file every 25 000 steps.
#: 100 000 chunks bound that to about 48 MB: a new file every 7 to 8 minutes at 1 kHz.
SEGMENT_CHUNKS = 100_000


def segment_path(first: Path, n: int) -> Path:
    """The *n*-th file of a recording whose first is *first*: recording.rrd, recording.part2.rrd, ..."""
    return first if n == 1 else first.with_name(f"{first.stem}.part{n}{first.suffix}")


class Recorder:
    """Buffers samples per channel and sends them as columns.

    A long recording goes on in a new file every *segment_chunks* chunks (segment_path):
    one recording id across them, so the viewer opened on them all shows one recording,
    and each file carries the channels' styling, so it opens alone too.
    """

    def __init__(
        self,
        rrd_path: str | Path,
        viewer: ViewerSpec | None = None,
        batch: int = 2000,
        max_delay_s: float = 0.25,
        recording_id: str | None = None,
        segment_chunks: int = SEGMENT_CHUNKS,
    ) -> None:
        self.path = Path(rrd_path)
        self.viewer = viewer or ViewerSpec()
        self.batch = batch
        self.max_delay_s = max_delay_s
        self.segment_chunks = segment_chunks
        self.paths = [self.path]  # every file of the recording, in order
        self._chunks = 0  # sent into the current file
        self._buf: dict[str, list[tuple[float, float, float]]] = defaultdict(list)
        self._pending = 0
        self._last_flush = time.monotonic()
        self._web: subprocess.Popen[bytes] | None = None
        self.samples_sent = 0
        self.rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
        self._open()

    def _open(self) -> None:
        v = self.viewer
        if v.kind == "spawn":
            # The native viewer stays open after the run, as rr.spawn's does; on loopback only.
            cmd = viewer_command("spawn", v.grpc_port, v.web_port)
            subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        elif v.kind == "web":
            self._web = start_web_viewer(v.grpc_port, v.web_port)
            print(f"hilrig: web viewer at {web_url(v)}", file=sys.stderr, flush=True)
        self._set_sinks()
        self.rec.send_blueprint(blueprint())

    def _set_sinks(self) -> None:
        """To the recording's current file, and to the viewer if there is one; with the static styling."""
        v = self.viewer
        sinks: list[rr.FileSink | rr.GrpcSink] = [rr.FileSink(str(self.paths[-1]))]
        if v.kind != "none":  # spawn and web: the viewer this recorder started, on loopback
            sinks.append(rr.GrpcSink((v.kind == "connect" and v.url) or f"rerun+http://127.0.0.1:{v.grpc_port}/proxy"))
        rr.set_sinks(*sinks, recording=self.rec)
        for path, (label, colour) in CHANNELS.items():
            self.rec.log(path, rr.SeriesLines(names=label, colors=[colour]), static=True)

    def _next_file(self) -> None:
        self.rec.flush()  # all sent so far into the file it was sent for
        self.paths.append(segment_path(self.path, len(self.paths) + 1))
        self._chunks = 0
        self._set_sinks()

    def add(self, samples: list[Sample]) -> None:
        for s in samples:
            self._buf[s.path].append((s.sim_time, s.wall_time, s.value))
        self._pending += len(samples)
        if self._pending >= self.batch or time.monotonic() - self._last_flush > self.max_delay_s:
            self.flush()

    def flush(self) -> None:
        if self._chunks >= self.segment_chunks and self._pending:  # a new file only for something to write
            self._next_file()
        for path, rows in self._buf.items():
            if not rows:
                continue
            a = np.asarray(rows, dtype=float)
            rr.send_columns(
                path,
                indexes=[rr.TimeColumn(SIM_TIME, duration=a[:, 0]), rr.TimeColumn(WALL_TIME, timestamp=a[:, 1])],
                columns=rr.Scalars.columns(scalars=a[:, 2]),
                recording=self.rec,
            )
            self.samples_sent += len(rows)
            self._chunks += 1
            rows.clear()
        self._pending = 0
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Flush everything and close the file. Safe to call twice."""
        if self.rec is None:
            return
        self.flush()
        self.rec.disconnect()
        self.rec = None  # type: ignore[assignment]
        if self._web is not None:
            stop_web_viewer(self._web)
            self._web = None

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
