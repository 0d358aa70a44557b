"""The plant-emulator node: publishes the sensors, applies the servo commands it receives.

Lockstep (as PX4 SITL): the plant sends the sensor frame of step k and advances only when
the command answering it arrives. Real time: the plant runs on the wall clock, and a
command that misses the deadline is a deadline miss; the servo holds its last command.
Safety: commands are applied only after the rig is armed; a watchdog puts the servo into
its failsafe when no valid command arrives for `timing.watchdog_s`; an emergency stop
(RigControl ESTOP from any node) does the same and ends the run.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path
from typing import Any

import can

from hilrig.bus import BusConfig, open_bus
from hilrig.emulator import PlantEmulator
from hilrig.errors import PeerLostError, ProtocolError
from hilrig.nodes.common import (
    ARM,
    ESTOP,
    EXIT_ESTOP,
    EXIT_OK,
    HB_OPERATIONAL,
    MODES,
    STOP,
    FrameCounters,
    Heartbeat,
    now,
    realtime_setup,
    run_node,
    write_json,
)
from hilrig.protocol import Codec
from hilrig.reference import sample_reference
from hilrig.scenario import Scenario
from hilrig.timing import Stats
from hilrig.trace import Trace

NAN = float("nan")


def sleep_until(t: float) -> None:
    """Sleep to an absolute time, busy-waiting the last 0.3 ms (timer slack is ~50 us)."""
    while True:
        remaining = t - now()
        if remaining <= 0.0:
            return
        if remaining > 0.0005:
            time.sleep(remaining - 0.0003)


class PlantNode:
    def __init__(self, scenario: Scenario, bus_cfg: BusConfig, mode: str, out: Path, steps: int | None = None) -> None:
        self.sc = scenario
        self.mode = mode
        self.out = out
        self.n = steps if steps is not None else scenario.steps
        # Everything slow is prepared before the bus opens: frames that queue up meanwhile
        # are stale by the time they are read (see wait_for_controller).
        self.ref = sample_reference(scenario.reference, scenario.sample_time, self.n + 1)
        self.emu = PlantEmulator(scenario)
        self.codec = Codec()
        self.bus: can.BusABC = open_bus(bus_cfg)
        self.hb = Heartbeat(self.bus, self.codec, "PlantHeartbeat", scenario.timing.heartbeat_s)
        self.frames = FrameCounters()
        self.latency = Stats()
        self.period = Stats()
        self.jitter = Stats()
        self.deadline_misses = 0
        self.failsafe_steps = 0
        self.events: list[str] = []
        self.rows: list[tuple[float, ...]] = []
        self.steps_done = 0
        self.outcome = "running"
        self.scheduling = "SCHED_OTHER"

    def close(self) -> None:
        with contextlib.suppress(can.CanError):
            self.bus.send(self.codec.encode("RigControl", {"Command": STOP, "Mode": MODES[self.mode], "Arg": 0}))
        self.hb.stop()
        self.bus.shutdown()
        self._write()

    def _write(self) -> None:
        if self.rows:
            Trace.from_rows(self.rows).write_csv(self.out / "trace.csv")
        write_json(self.out / "plant.json", self.report())

    def report(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "scheduling": self.scheduling,
            "outcome": self.outcome,
            "steps": self.steps_done,
            "steps_planned": self.n,
            "latency_us": self.latency.summary(1e6),
            "period_us": self.period.summary(1e6),
            "jitter_us": self.jitter.summary(1e6),
            "deadline_misses": self.deadline_misses,
            "failsafe_steps": self.failsafe_steps,
            "frames": self.frames.as_dict(),
            "events": self.events,
        }

    def _recv(self, timeout: float) -> Any:
        msg = self.bus.recv(max(timeout, 0.0))
        if msg is None:
            return None
        try:
            f = self.codec.decode(msg)
        except ProtocolError:
            self.frames.undecodable += 1
            return False
        self.frames.count(f)
        return f

    def discard_backlog(self) -> None:
        """Drop the frames queued before this node listened: they describe the past.

        A heartbeat queued for seconds does not show that the controller is alive now, and
        a receive queue that overflowed meanwhile (socketcan's holds a few hundred frames)
        would show up as a counter jump in the first fresh frame.
        """
        while self.bus.recv(0.0) is not None:
            self.frames.discarded_backlog += 1

    def wait_for_controller(self) -> None:
        self.discard_backlog()
        deadline = now() + self.sc.timing.startup_timeout_s
        while True:
            t = now()
            self.hb.poll(t)
            if t > deadline:
                raise PeerLostError(
                    f"no controller heartbeat within {self.sc.timing.startup_timeout_s:g} s: is `hilrig controller`"
                    " running on the same bus?"
                )
            f = self._recv(min(self.sc.timing.heartbeat_s, deadline - t))
            if f and f.name == "ControllerHeartbeat" and f.status.valid:
                break
        self.bus.send(self.codec.encode("RigControl", {"Command": ARM, "Mode": MODES[self.mode], "Arg": self.n}))
        self.hb.state = HB_OPERATIONAL
        self.events.append("armed")

    def run(self) -> int:
        sc, tm, emu, codec, bus = self.sc, self.sc.timing, self.emu, self.codec, self.bus
        dt = sc.sample_time
        realtime = self.mode == "realtime"
        ref = self.ref
        ref_a, ref_r, ref_c = ref.angle.tolist(), ref.rate.tolist(), ref.command.tolist()
        failsafe_pos = sc.servo.failsafe if sc.servo.failsafe is not None else sc.servo.initial
        wait = tm.deadline_s if realtime else tm.lockstep_timeout_s
        unanswered = 0
        sent_at: dict[int, float] = {}
        applied = sc.servo.initial
        self.scheduling = realtime_setup(cpu=0 if realtime else None)
        self.wait_for_controller()
        t0 = now() + 0.1  # let the controller settle after ARM
        last_tick = None
        last_valid = t0
        progress_every = max(1, round(5.0 / dt))
        for k in range(self.n):
            if realtime:
                tick = t0 + k * dt
                sleep_until(tick)
                t_now = now()
                if last_tick is not None:
                    self.period.add(t_now - last_tick)
                    self.jitter.add(abs(t_now - last_tick - dt))
                last_tick = t_now
            s = emu.sample()
            step = k & 0xFF
            bus.send(
                codec.encode(
                    "Reference",
                    {"Status": 0, "Step": (k + 1) & 0xFF, "RefAngle": ref_a[k + 1], "RefRate": ref_r[k + 1]},
                )
            )
            bus.send(codec.encode("Sensor", {"Status": 0, "Step": step, "YawAngle": s.angle, "YawRate": s.rate}))
            t_sent = now()
            sent_at[step] = t_sent
            cmd = None
            estop = False
            spin_until = t_sent + tm.spin_s if realtime else 0.0
            while cmd is None:
                # Poll while the answer is expected soon: a sleeping process wakes up late.
                t_now = now()
                remaining = t_sent + wait - t_now
                spinning = t_now < spin_until and remaining > 0
                f = self._recv(0.0 if spinning else remaining)
                if f is None and spinning:
                    continue
                if f is None:
                    break
                if not f or not f.status.valid:
                    continue
                if f.name == "ServoCommand":
                    if f["Step"] == step:
                        cmd = float(f["Command"])
                        self.latency.add(now() - t_sent)
                        del sent_at[step]
                    else:
                        # A late answer to an earlier step: it counts in the latency figures too,
                        # or they would describe only the commands that made their deadline.
                        self.frames.stale += 1
                        earlier = sent_at.pop(int(f["Step"]), None)
                        if earlier is not None:
                            self.latency.add(now() - earlier)
                elif f.name == "RigControl" and f["Command"] == ESTOP:
                    estop = True
                    break
            if estop:
                self.events.append(f"emergency stop at step {k}")
                self.outcome = "emergency_stop"
                emu.servo.position = failsafe_pos
                return EXIT_ESTOP
            t = now()
            late = cmd is None or (realtime and self.latency.values[-1] > tm.deadline_s)
            if cmd is not None:
                last_valid = t
                applied = cmd
            if realtime and late:
                self.deadline_misses += 1
                if tm.policy == "abort":
                    self.events.append(f"deadline missed at step {k}: abort (policy)")
                    self.outcome = "aborted"
                    return EXIT_OK
                if tm.policy == "failsafe":
                    applied = failsafe_pos
            # Counted in cycles, not wall time: a stall of this process must not blame the peer.
            unanswered = 0 if cmd is not None else unanswered + 1
            if (realtime and unanswered >= tm.peer_timeout_periods) or (not realtime and cmd is None):
                self.outcome = "controller_lost"
                self.events.append(f"controller lost at step {k}")
                waited = t - last_valid
                raise PeerLostError(
                    f"controller lost: {unanswered} sensor frames unanswered, no valid servo command for"
                    f" {waited * 1000:.0f} ms at step {k}"
                )
            in_failsafe = realtime and t - last_valid > tm.watchdog_s
            if in_failsafe:
                applied = failsafe_pos
                self.failsafe_steps += 1
            emu.apply(applied)
            bus.send(
                codec.encode(
                    "ServoFeedback", {"Status": int(in_failsafe), "Step": step, "Position": emu.servo.position}
                )
            )
            bus.send(
                codec.encode(
                    "PlantTelemetry",
                    {"TrueAngle": emu.plant.phi, "TrueRate": emu.plant.r, "Disturbance": s.disturbance},
                )
            )
            self.rows.append(
                (
                    s.t,
                    ref_c[k],
                    ref_a[k],
                    ref_r[k],
                    s.angle,
                    s.rate,
                    s.true_angle,
                    s.true_rate,
                    applied,
                    s.servo_position,
                    s.disturbance,
                    NAN,
                    NAN,
                    NAN,
                    NAN,
                    0.0,
                    0.0,
                )
            )
            self.steps_done = k + 1
            self.hb.poll(t)
            if (k + 1) % progress_every == 0:
                print(f"hilrig plant: t = {(k + 1) * dt:6.1f} s of {self.n * dt:g} s", flush=True)
        self.outcome = "completed"
        return EXIT_OK


def run_plant(scenario: Scenario, bus_cfg: BusConfig, mode: str, out: Path, steps: int | None = None) -> int:
    return run_node(PlantNode(scenario, bus_cfg, mode, out, steps), "plant")
