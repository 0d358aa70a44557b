"""The monitor node: listen-only on the bus, every frame decoded and streamed to Rerun."""

from __future__ import annotations

import math
import queue
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import can

from hilrig.bus import BusConfig, enlarge_receive_buffer, open_bus
from hilrig.nodes.logger import FLUSH_S
from hilrig.nodes.process import announce_ready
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
    """The frames in *log* up to now, then the live frames that came after the last of them.

    The live frames are read off the socket by a thread of their own while the log is
    replayed: in lockstep the rig outruns the replay, and the kernel's receive buffer
    (about 400 frames without privilege here) overflowed, a gap of 0.65 to 1.29 s of sim
    time at the seam in 4 runs of 5.
    """
    ahead = _ReadAhead(live)
    waited_until = time.monotonic() + LOG_CATCH_UP_S
    while time.monotonic() < waited_until and (not log.exists() or log.stat().st_mtime < opened + 2 * FLUSH_S):
        time.sleep(FLUSH_S / 2)
    seam = _Seam()
    for msg in _logged_so_far(log):
        seam.logged(msg)
        yield msg
    yield from (msg for msg in ahead if seam.is_new(msg))


#: How far apart the receive stamps of one frame on two sockets (the logger's, this
#: monitor's) can be. Both are the kernel's (SO_TIMESTAMPNS on udp_multicast, SocketCAN's
#: own), taken as the one datagram is delivered to each: microseconds apart, whatever the
#: processes' scheduling. Frames with the same ID and bytes come a period apart at least.
SEAM_S = 1e-3


class _Seam:
    """Where the logged frames end and the live ones take over: by receive stamp, and by
    ID and bytes for the frames within SEAM_S of the last logged one."""

    def __init__(self) -> None:
        self.last = -math.inf
        self._recent: list[can.Message] = []

    def logged(self, msg: can.Message) -> None:
        self.last = msg.timestamp
        self._recent = [m for m in self._recent if m.timestamp >= self.last - SEAM_S]
        self._recent.append(msg)

    def is_new(self, msg: can.Message) -> bool:
        if msg.timestamp > self.last + SEAM_S:
            return True
        if msg.timestamp < self.last - SEAM_S:
            return False
        return not any(m.arbitration_id == msg.arbitration_id and m.data == msg.data for m in self._recent)


class _ReadAhead:
    """The messages of *source*, read by a daemon thread into an unbounded queue as they come."""

    _END = object()

    def __init__(self, source: Iterable[can.Message]) -> None:
        self._queue: queue.SimpleQueue[object] = queue.SimpleQueue()
        self._source = source
        threading.Thread(target=self._read, name="monitor-read-ahead", daemon=True).start()

    def _read(self) -> None:
        try:
            for msg in self._source:
                self._queue.put(msg)
        except BaseException as exc:  # handed to the consumer, raised there
            self._queue.put(exc)
        self._queue.put(self._END)

    def __iter__(self) -> Iterator[can.Message]:
        while (item := self._queue.get()) is not self._END:
            if isinstance(item, BaseException):
                raise item
            assert isinstance(item, can.Message)
            yield item


def _logged_so_far(log: Path) -> Iterator[can.Message]:
    """The complete lines of a log still being written (its last line may be half there)."""
    if not log.exists():
        return
    data = log.read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        snapshot = Path(tmp) / log.name
        snapshot.write_bytes(data[: data.rfind(b"\n") + 1])
        yield from read_frame_log(snapshot) if snapshot.stat().st_size else ()
