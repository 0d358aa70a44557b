"""The monitor node: listen-only on the bus, every frame decoded and streamed to Rerun."""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import can

from hilrig.bus import BusConfig, enlarge_receive_buffer, open_bus
from hilrig.nodes.common import announce_ready
from hilrig.nodes.logger import FLUSH_S
from hilrig.observe.channels import ChannelMapper
from hilrig.observe.frame_log import read_frame_log
from hilrig.observe.recorder import Recorder
from hilrig.observe.replay import pump
from hilrig.observe.viewer import ViewerSpec
from hilrig.protocol.binding import Binding
from hilrig.protocol.decoding import live_messages

#: How long to wait for the logger to write what was on the bus when this monitor opened it:
#: it flushes every FLUSH_S and reads in batches of tens of ms.
LOG_CATCH_UP_S = 1.0


@dataclass(frozen=True, slots=True)
class Resume:
    """A monitor started mid-run takes up the run from the frame log the logger is writing.

    The frames carry their step mod 256, so a monitor that joins late cannot tell run time
    from them alone: it reads the log from the start (the START frame, every wrap of the
    step) before it takes live frames, and records what the log holds from *record_from*
    (wall time) on, so the gap since the last monitor died is filled.
    """

    log: Path
    record_from: float = -math.inf


def run_monitor(
    bus_cfg: BusConfig,
    rrd: Path,
    viewer: ViewerSpec,
    sample_time: float,
    deadline_s: float | None,
    forever: bool = False,
    batch_s: float = 0.0,
    binding: Binding | None = None,
    recording_id: str | None = None,
    resume: Resume | None = None,
) -> int:
    recorder = Recorder(rrd, viewer, recording_id=recording_id)
    try:
        with open_bus(bus_cfg) as bus:
            enlarge_receive_buffer(bus)
            opened = time.time()
            announce_ready("monitor")
            mapper = ChannelMapper(sample_time, deadline_s, bus_cfg.bitrate, binding=binding)
            live = live_messages(bus, stop_at_end=not forever, batch_s=batch_s)
            if resume is None:
                pump(live, mapper, recorder)
            else:
                pump(_resumed(resume.log, opened, live), mapper, recorder, resume.record_from)
    finally:
        recorder.close()  # the recording is complete on a STOP frame, Ctrl-C, SIGTERM or a crash
    return 0


def _resumed(log: Path, opened: float, live: Iterable[can.Message]) -> Iterator[can.Message]:
    """The frames in *log* up to now, then the live frames that came after the last of them."""
    waited_until = time.monotonic() + LOG_CATCH_UP_S
    while time.monotonic() < waited_until and (not log.exists() or log.stat().st_mtime < opened + 2 * FLUSH_S):
        time.sleep(FLUSH_S / 2)
    last = -math.inf
    for msg in _logged_so_far(log):
        last = msg.timestamp
        yield msg
    for msg in live:
        if msg.timestamp > last:  # the ones before are in the log, read already
            yield msg


def _logged_so_far(log: Path) -> Iterator[can.Message]:
    """The complete lines of a log still being written (its last line may be half there)."""
    if not log.exists():
        return
    data = log.read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        snapshot = Path(tmp) / log.name
        snapshot.write_bytes(data[: data.rfind(b"\n") + 1])
        yield from read_frame_log(snapshot) if snapshot.stat().st_size else ()
