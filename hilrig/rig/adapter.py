"""A real adapter, looked at before anything else runs on it: `hilrig doctor --bus FILE`.

It opens the adapter through python-can, sends nothing, and listens for a couple of
seconds: which interface and driver answered, the bus state where the interface reports
one, the error frames, and the frames seen, by ID. Each failure comes with its fix: a
driver missing, no permission, a wrong bitrate (error frames, or silence), nothing on the
bus. It knows nothing of hilrig's messages: `hilrig probe` then checks the rig's own
frames through its binding.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import can

from hilrig.bus import BusConfig, FrameKey, open_bus
from hilrig.doctor import Finding
from hilrig.errors import BusError
from hilrig.protocol.busload import frame_bits

#: IDs listed by the traffic finding, busiest first.
LISTED_IDS = 8


@dataclass
class Survey:
    """What a listen-only look at a bus saw."""

    seconds: float
    frames: int = 0
    error_frames: int = 0
    bits: int = 0  # on the wire, worst-case stuffing: the bus load's numerator
    by_id: Counter[FrameKey] = field(default_factory=Counter)

    def load(self, bitrate: int) -> float:
        return self.bits / self.seconds / bitrate if self.seconds > 0 else 0.0


def survey(
    bus: can.BusABC,
    seconds: float,
    on_frame: Callable[[can.Message, float], None] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> Survey:
    """Listen to *bus* for *seconds*: its frames by ID and their bits, its error frames apart.

    *on_frame* is given each frame that is not an error frame, with the time it was read.
    """
    seen = Survey(seconds)
    end = clock() + seconds
    while (left := end - clock()) > 0:
        msg = bus.recv(left)
        if msg is None:
            break
        if msg.is_error_frame:
            seen.error_frames += 1
            continue
        seen.frames += 1
        seen.bits += frame_bits(len(msg.data))
        seen.by_id[(msg.arbitration_id, msg.is_extended_id)] += 1
        if on_frame is not None:
            on_frame(msg, clock())
    return seen


def bus_state(bus: can.BusABC) -> can.BusState | None:
    """The adapter's error state, where its python-can interface reports one."""
    try:
        state = bus.state
    except NotImplementedError:
        return None
    # BusABC's default answers ACTIVE without asking anything: that is not a report.
    return state if type(bus).state is not can.BusABC.state else None


def adapter_state(error_frames: int, state: can.BusState | None, bitrate: int) -> Finding:
    """Error frames and the bus state: the one rule the doctor and the probe judge an adapter by.

    A sound bus shows no error frame at all, so one is enough to look at the wiring.
    """
    ok = error_frames == 0 and (state is None or state is can.BusState.ACTIVE)
    said = "this interface reports no bus state" if state is None else f"state {state.name}"
    fix = ""
    if not ok:
        fix = (
            f"error frames or an error-passive / bus-off adapter: check termination, bitrate and wiring: every node at"
            f" {bitrate} bit/s (this config's), a 120 ohm terminator at each end, CAN_H and CAN_L not swapped; a node"
            " alone on the bus has no one to acknowledge its frames"
        )
    return Finding("adapter state", ok, f"{error_frames} error frames; {said}", fix)


def _key(k: FrameKey) -> str:
    i, ext = k
    return f"0x{i:08X} (29-bit)" if ext else f"0x{i:03X}"


def traffic(seen: Survey, bitrate: int) -> Finding:
    if seen.frames == 0:
        return Finding(
            "traffic",
            False,
            f"nothing heard in {seen.seconds:g} s (this doctor sends nothing)",
            f"is the rig powered and its sensor node running? Check the bitrate ({bitrate} bit/s here, as every"
            " node's), the wiring and the terminators; on SocketCAN, `ip -details link show` shows the bitrate the"
            " interface was brought up with",
        )
    rates = ", ".join(f"{_key(k)} {n / seen.seconds:.0f}/s" for k, n in seen.by_id.most_common(LISTED_IDS))
    more = len(seen.by_id) - LISTED_IDS
    return Finding(
        "traffic",
        True,
        f"{seen.frames} frames of {len(seen.by_id)} IDs in {seen.seconds:g} s, {seen.load(bitrate):.1%} of"
        f" {bitrate / 1000:g} kbit/s: {rates}" + (f", and {more} more" if more > 0 else ""),
    )


def bus_findings(cfg: BusConfig, seconds: float) -> list[Finding]:
    """Open the adapter of *cfg*, listen for *seconds* sending nothing, and judge what it showed."""
    where = f"{cfg.interface} {cfg.channel or ''}".strip()
    try:
        bus = open_bus(cfg)
    except BusError as exc:
        return [Finding("adapter", False, f"{where} did not open", str(exc))]
    try:
        opened = Finding(
            "adapter", True, f"{where}: {bus.channel_info} (python-can {can.__version__}, {type(bus).__name__})"
        )
        seen = survey(bus, seconds)
        return [opened, adapter_state(seen.error_frames, bus_state(bus), cfg.bitrate), traffic(seen, cfg.bitrate)]
    finally:
        bus.shutdown()
