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
from dataclasses import dataclass, field

import can

from firmware_model.failsafe import FailsafeConfig
from hilrig.bus import BusConfig, open_bus
from hilrig.doctor import Finding
from hilrig.errors import ProtocolError
from hilrig.protocol import Codec
from hilrig.protocol.binding import Binding, frame_key, hilrig_binding, values_of
from hilrig.rig.adapter import Survey, adapter_state, bus_state, survey

#: The bus load above which arming is refused: CAN's latency guarantees erode past it.
MAX_LOAD = 0.6
#: How far the measured sensor period may be from the expected one.
PERIOD_TOLERANCE = 0.2


@dataclass
class Observed:
    """What the probe heard: the bus as the doctor surveys it, and the binding's frames on it."""

    bus: Survey
    #: The arrival times of each bound sensor message's frames (the trigger's first).
    sensor_times: dict[str, list[float]] = field(default_factory=dict)
    sensor_bad_e2e: int = 0
    implausible: list[str] = field(default_factory=list)
    commands: int = 0
    undecodable: int = 0

    @property
    def seconds(self) -> float:
        return self.bus.seconds


def listen(bus: can.BusABC, seconds: float, codec: Codec, guard: FailsafeConfig, binding: Binding) -> Observed:
    """Listen for *seconds*: the binding's sensor frames, its command frames, the load and the errors."""
    seen = Observed(Survey(seconds), {m.name: [] for m in binding.sensor_messages})
    sensors = {frame_key(m): m.name for m in binding.sensor_messages}
    limits = {"yaw_angle": guard.max_abs_angle_deg, "yaw_rate": guard.max_abs_rate_deg_s}

    def sensor(msg: can.Message, t: float) -> None:
        name = sensors.get((msg.arbitration_id, msg.is_extended_id))
        if name is None:
            return
        seen.sensor_times[name].append(t)
        try:
            f = codec.decode(msg)
        except ProtocolError:
            seen.undecodable += 1
            return
        if not f.status.valid:
            seen.sensor_bad_e2e += 1
            return
        # In hilrig's units, against the controller's own plausibility limits.
        for role, value in values_of(binding, dict(f.signals), name).items():
            if role in limits and not abs(value) <= limits[role]:
                unit = "deg" if role == "yaw_angle" else "deg/s"
                seen.implausible.append(f"{role} {value:.1f} {unit} in {name}")

    seen.bus = survey(bus, seconds, sensor)
    seen.commands = seen.bus.by_id[frame_key(binding.servo_command.message)]
    return seen


def _stream_finding(name: str, t: list[float], period_s: float, seconds: float, fix: str) -> Finding:
    if len(t) < 3:
        return Finding(
            "sensor frames",
            False,
            f"{len(t)} {name} frames in {seconds:g} s",
            "is the platform powered and on this bus? check the bus config's channel and bitrate"
            " (and, for a rig's own DBC, the binding's IDs)",
        )
    gaps = [b - a for a, b in itertools.pairwise(t)]
    median = statistics.median(gaps)
    ok = abs(median - period_s) <= PERIOD_TOLERANCE * period_s
    return Finding(
        "sensor frames",
        ok,
        f"{len(t)} {name} frames, median period {median * 1000:.1f} ms (expected {period_s * 1000:g} ms),"
        f" longest gap {max(gaps) * 1000:.1f} ms",
        "" if ok else fix,
    )


def _no_platform(seen: Observed) -> list[Finding]:
    """For a bench (an emulator joins a real bus): no platform's sensor frames may be on it already."""
    heard = {name: len(t) for name, t in seen.sensor_times.items() if t}
    return [
        Finding(
            "no platform",
            not heard,
            "no sensor frames" if not heard else ", ".join(f"{n} {name} frames" for name, n in heard.items()),
            ""
            if not heard
            else "a platform is on this bus: drive it with --plant external, not the emulator and"
            " --emulator-on-real-bus",
        )
    ]


def _platform_findings(seen: Observed, period_s: float, b: Binding) -> list[Finding]:
    streams = [
        _stream_finding(
            m.name,
            seen.sensor_times.get(m.name, []),
            period_s if m is b.trigger else m.period_s,
            seen.seconds,
            "the platform's rate is not the scenario's sample_time: fix one of them"
            if m is b.trigger
            else f"{m.name} does not come at its period in the binding ({m.period_s * 1000:g} ms): fix one of them",
        )
        for m in b.sensor_messages
    ]
    failed = [f for f in streams if not f.ok]
    out = [failed[0] if failed else Finding("sensor frames", True, "; ".join(f.detail for f in streams), "")]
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
    return out


def judge(
    seen: Observed,
    period_s: float,
    bitrate: int,
    state: can.BusState | None,
    binding: Binding | None = None,
    platform: bool = True,
) -> list[Finding]:
    """The findings: the trigger's frames at the scenario's *period_s*, each other sensor message at its own.

    *platform* False: a bench, where hilrig's emulator will be the platform: no sensor frames may be heard.
    """
    b = binding or hilrig_binding()
    out = _platform_findings(seen, period_s, b) if platform else _no_platform(seen)
    cmd = b.servo_command.message.name
    out.append(
        Finding(
            "servo free",
            seen.commands == 0,
            f"no {cmd} frames" if seen.commands == 0 else f"{seen.commands} {cmd} frames from another node",
            "" if seen.commands == 0 else "another controller is commanding the servo: stop it before arming this one",
        )
    )
    load = seen.bus.load(bitrate)
    out.append(
        Finding(
            "bus load",
            load <= MAX_LOAD,
            f"{load:.1%} of {bitrate / 1000:g} kbit/s (worst-case stuffing), limit {MAX_LOAD:.0%}",
            "" if load <= MAX_LOAD else "too little margin: raise the bitrate or quiet other nodes",
        )
    )
    out.append(adapter_state(seen.bus.error_frames, state, bitrate))
    return out


def probe_bus(
    bus_cfg: BusConfig,
    sample_time: float,
    guard: FailsafeConfig,
    seconds: float,
    binding: Binding | None = None,
    platform: bool = True,
) -> list[Finding]:
    """Open *bus_cfg*, listen for *seconds*, and judge what was heard (through *binding*, hilrig's by default)."""
    b = binding or hilrig_binding()
    with open_bus(bus_cfg) as bus:
        seen = listen(bus, seconds, Codec(binding=b), guard, b)
        return judge(seen, sample_time, bus_cfg.bitrate, bus_state(bus), b, platform)
