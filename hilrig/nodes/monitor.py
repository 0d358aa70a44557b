"""The monitor node: listen-only on the bus, every frame decoded and streamed to Rerun."""

from __future__ import annotations

from pathlib import Path

from hilrig.bus import BusConfig, enlarge_receive_buffer, open_bus
from hilrig.nodes.common import announce_ready
from hilrig.observe.channels import ChannelMapper
from hilrig.observe.recorder import Recorder
from hilrig.observe.replay import pump
from hilrig.observe.viewer import ViewerSpec
from hilrig.protocol.binding import Binding
from hilrig.protocol.decoding import live_messages


def run_monitor(
    bus_cfg: BusConfig,
    rrd: Path,
    viewer: ViewerSpec,
    sample_time: float,
    deadline_s: float | None,
    forever: bool = False,
    batch_s: float = 0.0,
    binding: Binding | None = None,
) -> int:
    recorder = Recorder(rrd, viewer)
    try:
        with open_bus(bus_cfg) as bus:
            enlarge_receive_buffer(bus)
            announce_ready("monitor")
            mapper = ChannelMapper(sample_time, deadline_s, bus_cfg.bitrate, binding=binding)
            pump(live_messages(bus, stop_at_end=not forever, batch_s=batch_s), mapper, recorder)
    finally:
        recorder.close()  # the recording is complete on a STOP frame, Ctrl-C, SIGTERM or a crash
    return 0
