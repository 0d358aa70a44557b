"""The controller node: runs a firmware_model controller on the frames it receives.

It answers each valid Sensor frame of step k with the ServoCommand of step k, using the
Reference frame of step k+1, then sends its telemetry. It does nothing until the plant
arms the rig, and stops on STOP or an emergency stop.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import can

from firmware_model import Controller
from hilrig.bus import BusConfig, open_bus
from hilrig.errors import PeerLostError, ProtocolError
from hilrig.nodes.common import (
    ARM,
    DISARM,
    ESTOP,
    EXIT_ESTOP,
    EXIT_OK,
    HB_OPERATIONAL,
    HB_PREOPERATIONAL,
    REALTIME,
    STOP,
    FrameCounters,
    Heartbeat,
    now,
    realtime_setup,
    run_node,
    write_json,
)
from hilrig.protocol import Codec, Frame
from hilrig.scenario import Scenario
from hilrig.timing import Stats

FLAG_BITS = (("rate_limited", 1), ("saturated", 2), ("ppd_reset", 4), ("input_fault", 8))


def _finite(x: Any, default: float = 0.0) -> float:
    v = float(x)
    return v if math.isfinite(v) else default


class ControllerNode:
    def __init__(
        self, scenario: Scenario, controller: Controller, bus_cfg: BusConfig, out: Path | None, slow_s: float = 0.0
    ) -> None:
        self.sc = scenario
        self.ctl = controller
        self.out = out
        self.slow_s = slow_s
        self.codec = Codec()
        self.bus: can.BusABC = open_bus(bus_cfg)
        self.hb = Heartbeat(self.bus, self.codec, "ControllerHeartbeat", scenario.timing.heartbeat_s)
        self.frames = FrameCounters()
        self.compute = Stats()
        self.interval = Stats()
        self.missing_reference = 0
        self.commands = 0
        self.outcome = "running"
        self.mode = 0
        self.scheduling = "SCHED_OTHER"

    def close(self) -> None:
        self.hb.stop()
        self.bus.shutdown()
        if self.out is not None:
            write_json(self.out / "controller.json", self.report())

    def report(self) -> dict[str, Any]:
        return {
            "controller": self.ctl.type_name,
            "scheduling": self.scheduling,
            "outcome": self.outcome,
            "commands": self.commands,
            "compute_us": self.compute.summary(1e6),
            "sensor_interval_us": self.interval.summary(1e6),
            "missing_reference": self.missing_reference,
            "frames": self.frames.as_dict(),
        }

    def run(self) -> int:
        tm, dt, codec, bus, ctl = self.sc.timing, self.sc.sample_time, self.codec, self.bus, self.ctl
        refs: dict[int, tuple[float, float]] = {}
        last_ref = (math.nan, math.nan)
        armed = False
        start = now()
        last_sensor: float | None = None
        peer_timeout = tm.lockstep_timeout_s
        terms = ctl.internals
        self.scheduling = realtime_setup()
        while True:
            t = now()
            self.hb.poll(t)
            timeout = min(tm.heartbeat_s, peer_timeout / 12)
            if self.mode == REALTIME and last_sensor is not None:
                # Sleep until shortly before the next sensor frame is due, then poll for it.
                to_spin = last_sensor + dt - tm.spin_s - t
                timeout = min(timeout, to_spin) if to_spin > 0 else 0.0
            msg = bus.recv(timeout)
            if msg is None:
                # Checked only when nothing is queued: if this process stalled, the frames
                # that arrived meanwhile are read first and the plant is not blamed.
                t = now()
                if armed and last_sensor is not None and t - last_sensor > peer_timeout:
                    self.outcome = "plant_lost"
                    raise PeerLostError(f"plant lost: no sensor frame for {(t - last_sensor) * 1000:.0f} ms")
                if armed and last_sensor is None and t - start > tm.startup_timeout_s:
                    self.outcome = "plant_lost"
                    raise PeerLostError("armed, but no sensor frame arrived")
                continue
            try:
                f: Frame = codec.decode(msg)
            except ProtocolError:
                self.frames.undecodable += 1
                continue
            self.frames.count(f)
            if not f.status.valid:
                continue
            if f.name == "Reference":
                refs[f["Step"]] = (f["RefAngle"], f["RefRate"])
            elif f.name == "Sensor" and armed:
                t_rx = now()
                if last_sensor is not None:
                    self.interval.add(t_rx - last_sensor)
                last_sensor = t_rx
                step = int(f["Step"])
                ref = refs.pop((step + 1) & 0xFF, None)
                if ref is None:
                    self.missing_reference += 1
                    ref = last_ref
                last_ref = ref
                if self.slow_s:
                    time.sleep(self.slow_s)  # fault injection: an artificially slow controller
                u = ctl.step(f["YawAngle"], f["YawRate"], ref[0], ref[1])
                bus.send(codec.encode("ServoCommand", {"Mode": 1, "Step": step, "Command": u}))
                self.commands += 1
                compute = now() - t_rx
                self.compute.add(compute)
                flags = sum(bit for key, bit in FLAG_BITS if terms.get(key))
                bus.send(
                    codec.encode(
                        "ControllerTelemetry",
                        {
                            "Mode": self.mode,
                            "PPD": _finite(terms["ppd"]),
                            "ObserverError": _finite(terms["observer_error"]),
                            "DeadlineMisses": 0,
                            "Step": step,
                        },
                    )
                )
                bus.send(
                    codec.encode(
                        "ControllerTelemetry2",
                        {
                            "Flags": flags,
                            "DdHat": _finite(terms["dd_hat"]),
                            "FilteredError": _finite(terms["filtered_error"]),
                            "ComputeUs": min(compute * 1e6, 65535),
                            "Step": step,
                        },
                    )
                )
            elif f.name == "RigControl":
                cmd = int(f["Command"])
                if cmd == ARM:
                    armed = True
                    self.mode = int(f["Mode"])
                    ctl.reset()
                    self.hb.state = HB_OPERATIONAL
                    if self.mode == REALTIME:
                        peer_timeout = tm.peer_timeout_periods * dt
                        self.scheduling = realtime_setup(cpu=1)
                elif cmd == DISARM:
                    armed = False
                    self.hb.state = HB_PREOPERATIONAL
                elif cmd == STOP:
                    self.outcome = "completed"
                    return EXIT_OK
                elif cmd == ESTOP:
                    self.outcome = "emergency_stop"
                    return EXIT_ESTOP


def run_controller(
    scenario: Scenario, controller: Controller, bus_cfg: BusConfig, out: Path | None, slow_s: float = 0.0
) -> int:
    return run_node(ControllerNode(scenario, controller, bus_cfg, out, slow_s), "controller")
