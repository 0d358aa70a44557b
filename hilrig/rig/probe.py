"""A listen-only probe of a bus before the controller arms on it.

It sends nothing. For a few seconds it listens and checks, each as a Finding (the same
record `hilrig doctor` prints):

- the platform's sensor frames arrive, at their expected period;
- their E2E protection holds and their values are plausible (the controller's own limits);
- no other node is already commanding the servo;
- the bus load at the rig's bitrate leaves margin;
- the adapter reports no error frames, and no error state where python-can shows one
  (a virtual bus has no error states, and the finding says so).
"""

from __future__ import annotations

import itertools
import statistics
import time
from dataclasses import dataclass, field

import can

from firmware_model.failsafe import FailsafeConfig
from hilrig.bus import BusConfig, open_bus
from hilrig.doctor import Finding
from hilrig.errors import ProtocolError
from hilrig.protocol import Codec
from hilrig.protocol.busload import frame_bits

#: The bus load above which arming is refused: CAN's latency guarantees erode past it.
MAX_LOAD = 0.6
#: How far the measured sensor period may be from the expected one.
PERIOD_TOLERANCE = 0.2


@dataclass
class Observed:
    """What the probe heard."""

    seconds: float
    sensor_times: list[float] = field(default_factory=list)
    sensor_bad_e2e: int = 0
    implausible: list[str] = field(default_factory=list)
    commands: int = 0
    bits: int = 0
    frames: int = 0
    error_frames: int = 0
    undecodable: int = 0


def listen(bus: can.BusABC, seconds: float, codec: Codec, guard: FailsafeConfig) -> Observed:
    seen = Observed(seconds)
    sensor, command = codec.frame_id("Sensor"), codec.frame_id("ServoCommand")
    end = time.perf_counter() + seconds
    while (left := end - time.perf_counter()) > 0:
        msg = bus.recv(left)
        if msg is None:
            break
        if msg.is_error_frame:
            seen.error_frames += 1
            continue
        seen.frames += 1
        seen.bits += frame_bits(len(msg.data))
        if msg.arbitration_id == command:
            seen.commands += 1
        if msg.arbitration_id != sensor:
            continue
        seen.sensor_times.append(time.perf_counter())
        try:
            f = codec.decode(msg)
        except ProtocolError:
            seen.undecodable += 1
            continue
        if not f.status.valid:
            seen.sensor_bad_e2e += 1
        elif not (abs(f["YawAngle"]) <= guard.max_abs_angle_deg and abs(f["YawRate"]) <= guard.max_abs_rate_deg_s):
            seen.implausible.append(f"angle {f['YawAngle']:.1f} deg, rate {f['YawRate']:.1f} deg/s")
    return seen


def judge(seen: Observed, period_s: float, bitrate: int, state: can.BusState | None) -> list[Finding]:
    out = []
    t = seen.sensor_times
    if len(t) < 3:
        out.append(
            Finding(
                "sensor frames",
                False,
                f"{len(t)} Sensor frames in {seen.seconds:g} s",
                "is the platform powered and on this bus? check the bus config's channel and bitrate",
            )
        )
    else:
        gaps = [b - a for a, b in itertools.pairwise(t)]
        median = statistics.median(gaps)
        ok = abs(median - period_s) <= PERIOD_TOLERANCE * period_s
        out.append(
            Finding(
                "sensor frames",
                ok,
                f"{len(t)} Sensor frames, median period {median * 1000:.1f} ms (expected {period_s * 1000:g} ms),"
                f" longest gap {max(gaps) * 1000:.1f} ms",
                "" if ok else "the platform's rate is not the scenario's sample_time: fix one of them",
            )
        )
    bad = seen.sensor_bad_e2e + seen.undecodable
    plausible = not seen.implausible and bad == 0
    out.append(
        Finding(
            "sensor values",
            plausible,
            f"{bad} frames failed E2E or decoding, {len(seen.implausible)} implausible"
            + (f" (first: {seen.implausible[0]})" if seen.implausible else ""),
            "" if plausible else "check the sensor node's wiring, its DBC and its calibration before arming",
        )
    )
    out.append(
        Finding(
            "servo free",
            seen.commands == 0,
            "no ServoCommand frames"
            if seen.commands == 0
            else f"{seen.commands} ServoCommand frames from another node",
            "" if seen.commands == 0 else "another controller is commanding the servo: stop it before arming this one",
        )
    )
    load = seen.bits / seen.seconds / bitrate if seen.seconds > 0 else 0.0
    out.append(
        Finding(
            "bus load",
            load <= MAX_LOAD,
            f"{load:.1%} of {bitrate / 1000:g} kbit/s (worst-case stuffing), limit {MAX_LOAD:.0%}",
            "" if load <= MAX_LOAD else "too little margin: raise the bitrate or quiet other nodes",
        )
    )
    if state is None:
        detail, ok = f"{seen.error_frames} error frames; this interface reports no bus state", seen.error_frames == 0
    else:
        ok = seen.error_frames == 0 and state is can.BusState.ACTIVE
        detail = f"{seen.error_frames} error frames; state {state.name}"
    out.append(
        Finding(
            "adapter state",
            ok,
            detail,
            "" if ok else "error frames or a passive/bus-off adapter: check termination, bitrate and wiring",
        )
    )
    return out


def bus_state(bus: can.BusABC) -> can.BusState | None:
    """The adapter's error state, where its python-can interface reports one."""
    try:
        state = bus.state
    except NotImplementedError:
        return None
    # BusABC's default answers ACTIVE without asking anything: that is not a report.
    return state if type(bus).state is not can.BusABC.state else None


def probe_bus(bus_cfg: BusConfig, sample_time: float, guard: FailsafeConfig, seconds: float) -> list[Finding]:
    """Open *bus_cfg*, listen for *seconds*, and judge what was heard."""
    with open_bus(bus_cfg) as bus:
        seen = listen(bus, seconds, Codec(), guard)
        return judge(seen, sample_time, bus_cfg.bitrate, bus_state(bus))
