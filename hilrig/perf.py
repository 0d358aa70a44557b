"""`hilrig bench`: how fast and how steady the rig is, against the floor the bus and the host set.

Every figure is measured in the same run as its floor, because these machines are shared
and noisy: a ratio to a floor measured an hour ago says nothing.

- **Floor.** A bare python-can ping-pong between two processes (one frame each way), and
  an idle loop in a process of its own that only sleeps to 1 kHz ticks: how late the host
  itself wakes a sleeping process.
- **Lockstep** on the paper scenario, with and without the monitor, and with telemetry every
  10th step: steps per second, times real time, and the median step (the gap between Sensor
  frames in the frame log) over the floor's median round trip.
- **Real time** at 100 Hz, 500 Hz and 1 kHz: latency, period jitter, deadline misses, the
  rig's p99 over the floor's p99, each node's CPU use.
- **The cost of one step** of each controller, and of a frame's encode and decode with E2E.
- **Bus load** of each loop rate on classic CAN at 500 kbit/s and 1 Mbit/s, from the DBC,
  with the telemetry every step and at 100 Hz.
- **The frame log's format**, by measurement: the rig's own frames (the lockstep run's log)
  written as candump text, BLF and ASC through python-can, each one's write cost per frame,
  bytes per frame and per hour at each loop rate, and what a logger killed with -9 leaves.
- **Scale** (not --quick): real time at 500 Hz for 1 and 10 minutes, the controller's step
  time, each node's memory early and late in the run, and each file's disk per minute.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import can
import yaml

from hilrig.bus import BusConfig, free_udp_port, loopback_bus, open_bus, pick_bus
from hilrig.observe.frame_log import sensor_gaps_s
from hilrig.protocol import Codec
from hilrig.protocol.busload import bus_load, frame_bits, run_frames
from hilrig.run.supervisor import FRAME_LOG
from hilrig.verdict.checks import SATURATED
from hilrig.verdict.evidence import EVIDENCE_DIR

PING, PONG = 0x7F0, 0x7F1  # IDs the DBC does not use: the floor's frames are not the rig's


@dataclass(frozen=True)
class Plan:
    """How much of each figure to measure."""

    round_trips: int
    idle_s: float
    lockstep_s: float
    realtime_s: float
    step_repeats: int
    #: Writes of the frame log in each format, for the median cost.
    log_repeats: int = 5
    #: The scale figure's runs (SCALE_CASE), in seconds (none in --quick: 11 minutes).
    scale_s: tuple[float, ...] = ()

    @classmethod
    def named(cls, name: str) -> Plan:
        return {
            "full": cls(
                round_trips=3000,
                idle_s=30.0,
                lockstep_s=60.0,
                realtime_s=60.0,
                step_repeats=2000,
                scale_s=(60.0, 600.0),
            ),
            "quick": cls(round_trips=2000, idle_s=10.0, lockstep_s=60.0, realtime_s=10.0, step_repeats=1000),
            # About a second a figure: for the test that every figure is there, never for its value.
            "smoke": cls(
                round_trips=200,
                idle_s=1.0,
                lockstep_s=1.0,
                realtime_s=1.0,
                step_repeats=50,
                log_repeats=1,
                scale_s=(3.0,),
            ),
        }[name]


@dataclass(frozen=True)
class RealtimeCase:
    """One real-time figure: a loop rate, its deadline and controller, and how often telemetry goes."""

    rate_hz: float
    deadline_s: float
    controller: str  # the MFAC is tuned for 100 Hz
    telemetry_every: int = 1


#: Above 100 Hz, each rate also with its telemetry decimated to 100 Hz (timing.telemetry_every):
#: what a classic CAN bus needs there, and what it spares the rig's CPU.
RATES: tuple[RealtimeCase, ...] = (
    RealtimeCase(100.0, 0.002, "enhanced_mfac"),
    RealtimeCase(500.0, 0.001, "pid"),
    RealtimeCase(500.0, 0.001, "pid", telemetry_every=5),
    RealtimeCase(1000.0, 0.0005, "pid"),
    RealtimeCase(1000.0, 0.0005, "pid", telemetry_every=10),
)
#: Lockstep, the paper scenario (100 Hz): with the monitor, without it, and with telemetry every 10th step.
LOCKSTEP_CASES: tuple[tuple[bool, int], ...] = ((True, 1), (False, 1), (True, 10))


def percentiles(values: list[float], scale: float = 1.0) -> dict[str, float]:
    v = sorted(x * scale for x in values)
    if not v:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    return {"p50": statistics.median(v), "p99": v[min(len(v) - 1, int(0.99 * len(v)))], "max": v[-1]}


# -- the floor -----------------------------------------------------------------------------


def _echo(bus_json: str, n: int) -> None:
    with open_bus(BusConfig.model_validate_json(bus_json)) as bus:
        print("READY", flush=True)
        for _ in range(n):
            msg = bus.recv(10.0)
            if msg is None:
                return
            if msg.arbitration_id == PING:
                bus.send(can.Message(arbitration_id=PONG, data=msg.data, is_extended_id=False))


def round_trip_floor(cfg: BusConfig, n: int) -> dict[str, float]:
    """A raw python-can round trip between two processes, paced like a control loop."""
    child = subprocess.Popen(
        [sys.executable, "-m", "hilrig.perf", "echo", cfg.model_dump_json(), str(2 * n + 100)],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert child.stdout is not None
    if child.stdout.readline().strip() != "READY":
        raise RuntimeError("the echo process did not start")
    rtts = []
    try:
        with open_bus(cfg) as bus:
            for i in range(n):
                t0 = time.perf_counter()
                bus.send(can.Message(arbitration_id=PING, data=i.to_bytes(4, "little"), is_extended_id=False))
                while (msg := bus.recv(1.0)) is not None and msg.arbitration_id != PONG:
                    pass
                rtts.append(time.perf_counter() - t0)
                time.sleep(0.001)
    finally:
        child.kill()
        child.wait()
    return {**percentiles(rtts, 1e6), "count": float(len(rtts))}


def _idle(seconds: float, period: float) -> None:
    """Sleep to absolute ticks; print each tick's lateness in microseconds, as JSON."""
    late = []
    t0 = time.perf_counter()
    for k in range(1, round(seconds / period) + 1):
        tick = t0 + k * period
        while (left := tick - time.perf_counter()) > 0:
            time.sleep(left)
        late.append((time.perf_counter() - tick) * 1e6)
    print(json.dumps(late))


def idle_loop_floor(seconds: float, period: float = 0.001) -> dict[str, float]:
    """How late the host wakes an idle process that sleeps to 1 kHz ticks: its own stalls."""
    r = subprocess.run(
        [sys.executable, "-m", "hilrig.perf", "idle", str(seconds), str(period)],
        capture_output=True,
        text=True,
        check=True,
    )
    late: list[float] = json.loads(r.stdout)
    over_2ms = sum(x > 2000 for x in late)
    return {**percentiles(late), "late_over_2ms": float(over_2ms), "late_over_2ms_per_min": over_2ms * 60 / seconds}


# -- the rig -------------------------------------------------------------------------------


def _rig(args: list[str], out: Path, bus: Path) -> dict[str, Any]:
    argv = [sys.executable, "-m", "hilrig", "run", *args, "--bus", str(bus), "--out", str(out), "--quiet"]
    t0 = time.perf_counter()
    subprocess.run(argv, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    m: dict[str, Any] = json.loads((out / "metrics.json").read_text())
    m["_wall_s"] = wall
    return m


def _failed(m: dict[str, Any]) -> list[str]:
    """The checks a run failed, by name: what a fail verdict was for."""
    return [c["name"] for c in m.get("checks", []) if c.get("verdict") == "fail"]


def _verdict(run: dict[str, Any]) -> str:
    """A run's verdict for a table, with the checks it failed."""
    failed = run.get("failed_checks") or []
    return f"{run['verdict']} ({', '.join(failed)})" if failed else str(run["verdict"])


def _cpu(m: dict[str, Any]) -> dict[str, float]:
    wall = m.get("wall_time_s") or math.nan
    return {
        node: m[key].get("cpu_s", math.nan) / wall
        for node, key in (("plant", "plant"), ("controller", "controller_node"), ("conductor", "conductor"))
    }


def paper_scenario(
    path: Path,
    sample_time: float,
    controller: str,
    duration: float | None = None,
    judge_tracking: bool = True,
    **timing: float | bool,
) -> Path:
    """The paper scenario at *sample_time*, with *controller* and these `timing:` settings, written to *path*.

    For the bench and the scripts beside it (tools/realtime_series.py): paper_fig4.yaml is
    read, not typed again. *duration*: the scenario's own (a run's `--duration` may differ).
    *judge_tracking* False: no tracking limit, so that a verdict is the timing's alone.
    """
    from hilrig.paths import CONFIG_DIR

    sc = yaml.safe_load((CONFIG_DIR / "scenarios" / "paper_fig4.yaml").read_text())
    sc["sample_time"] = sample_time
    sc["controller"] = str(CONFIG_DIR / "controllers" / f"{controller}.yaml")
    if duration is not None:
        sc["duration"] = duration
    if not judge_tracking:
        sc["acceptance"] = {"max_rmse_after_10s_deg": None}
    sc["timing"].update(timing)
    path.write_text(yaml.safe_dump(sc, sort_keys=False))
    return path


def _lockstep_name(monitor: bool, telemetry_every: int) -> str:
    """The lockstep case's scenario and run directory, under the bench's temporary directory."""
    return f"lockstep-{'monitor' if monitor else 'plain'}-{telemetry_every}"


def lockstep(
    tmp: Path, bus: Path, seconds: float, monitor: bool, floor_p50_us: float, telemetry_every: int = 1
) -> dict[str, Any]:
    name = _lockstep_name(monitor, telemetry_every)
    sc = paper_scenario(tmp / f"{name}.yaml", 0.01, "enhanced_mfac", telemetry_every=telemetry_every)
    args = [str(sc), "--mode", "lockstep", "--duration", str(seconds), *([] if monitor else ["--no-monitor"])]
    out = tmp / name
    m = _rig(args, out, bus)
    gaps = sensor_gaps_s(out / FRAME_LOG)
    step_us = statistics.median(gaps) * 1e6 if gaps else math.nan
    cycles = m["timing"]["cycles"]
    loop_s = sum(gaps) if gaps else math.nan
    return {
        "monitor": monitor,
        "telemetry_every": telemetry_every,
        "cycles": cycles,
        "step_p50_us": step_us,
        "steps_per_s": len(gaps) / loop_s if gaps else math.nan,
        "times_real_time": (seconds / loop_s) if gaps else math.nan,
        "step_over_floor_rtt": step_us / floor_p50_us,
        "wall_s": m["_wall_s"],
        "cpu_share": _cpu(m),
    }


def realtime(tmp: Path, bus: Path, case: RealtimeCase, seconds: float, floor_p99_us: float) -> dict[str, Any]:
    rate = case.rate_hz
    name = f"rt-{rate:g}-{case.telemetry_every}"
    sc = paper_scenario(
        tmp / f"{name}.yaml",
        1.0 / rate,
        case.controller,
        deadline_s=case.deadline_s,
        watchdog_s=3.0 / rate,
        telemetry_every=case.telemetry_every,
    )
    m = _rig([str(sc), "--mode", "realtime", "--duration", str(seconds)], tmp / name, bus)
    t = m["timing"]
    p99 = t["latency_us"].get("p99") or math.nan
    return {
        "rate_hz": rate,
        "deadline_us": case.deadline_s * 1e6,
        "controller": case.controller,
        "telemetry_every": case.telemetry_every,
        "cycles": t["cycles"],
        "cycles_planned": t["cycles_planned"],
        "outcome": m["conductor"]["outcome"],
        "latency_us": {k: t["latency_us"].get(k) or math.nan for k in ("p50", "p99", "max")},
        # What the deadline verdict judges: the response on the conductor's socket.
        "response_us": {k: (t.get("response_us") or {}).get(k) or math.nan for k in ("p50", "p99", "max")},
        # How many answers the bus timed: none when the controller ran so far behind that every
        # step was judged missed before its answer came (a 1 s run at 1 kHz here, 0.3 s behind).
        "responses_timed": (t.get("response_us") or {}).get("count") or 0,
        "jitter_p99_us": t["jitter_us"].get("p99") or math.nan,
        "deadline_misses": t["deadline_misses"],
        "misses_by_cause": t.get("misses_by_cause") or {},
        "verdict": m.get("verdict"),
        "failed_checks": _failed(m),
        "p99_over_floor_p99": p99 / floor_p99_us,
        "cpu_share": _cpu(m),
        # All the machine's CPUs, every process's (/proc/stat): a rig that takes them stalls its loops.
        "cpu_busy": t.get("cpu_busy") if t.get("cpu_busy") is not None else math.nan,
        # Steps whose command a controller behind did not send, the next sample already queued.
        "superseded": m["controller_node"]["superseded"],
    }


# -- scale: does a long run cost more per minute than a short one? ---------------------------


def rss_kib(out: Path) -> dict[str, int]:
    """Resident memory (KiB) of each node of the run writing to *out*, by role (Linux's /proc)."""
    found: dict[str, int] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            argv = [a.decode() for a in (d / "cmdline").read_bytes().split(b"\0")]
            status = (d / "status").read_text()
        except OSError:
            continue
        if "hilrig" not in argv or not any(str(out) in a for a in argv):
            continue
        role = next((a for a in argv if a in ROLES), None)
        if role is not None:
            found[role] = next(int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS:"))
    return found


#: The processes of a run whose memory the scale figure follows.
ROLES = ("plant", "controller", "conductor", "log", "monitor")
#: Scale: the loop the full bench runs. 500 Hz, where a run on this 2-vCPU host keeps up.
#: At 1 kHz one now lasts too (tools/scale_run.py --rate-hz 1000, 2026-12-20: an hour,
#: 3 600 000 of 3 600 000 cycles, the plant's and controller's RSS flat to 0.2 MB over its
#: last 48 minutes, docs/generated/bench_scale_1khz.md), but 13.5 % of its steps miss the
#: 0.5 ms deadline, 96 % of those attributed to the host's stalls: as the bench's figure it
#: would say more about the host than about the rig.
SCALE_CASE = RealtimeCase(500.0, 0.001, "pid")


class _MemorySampler(threading.Thread):
    """Reads the run's memory once a second while every node of it is up."""

    def __init__(self, out: Path) -> None:
        super().__init__(daemon=True)
        self.out = out
        self.samples: list[tuple[float, dict[str, int]]] = []
        self.done = threading.Event()

    def run(self) -> None:
        while not self.done.wait(1.0):
            rss = rss_kib(self.out)
            if set(rss) >= set(ROLES):
                self.samples.append((time.monotonic(), rss))

    def early_and_late(self) -> dict[str, Any]:
        """A fifth into the run and at its last reading, with how far apart they were."""
        if not self.samples:
            return {}
        (t0, early), (t1, late) = self.samples[len(self.samples) // 5], self.samples[-1]
        return {"early": early, "late": late, "apart_s": t1 - t0}


def scale(tmp: Path, bus: Path, seconds: float, case: RealtimeCase = SCALE_CASE) -> dict[str, Any]:
    """A real-time run of *case* for *seconds*: its step time, its nodes' memory early and late, its disk a minute."""
    name = f"scale-{case.rate_hz:g}-{case.telemetry_every}-{seconds:g}"
    sc = paper_scenario(
        tmp / f"{name}.yaml",
        1.0 / case.rate_hz,
        case.controller,
        deadline_s=case.deadline_s,
        watchdog_s=3.0 / case.rate_hz,
        telemetry_every=case.telemetry_every,
    )
    out = tmp / name
    memory = _MemorySampler(out)
    memory.start()
    try:
        m = _rig([str(sc), "--mode", "realtime", "--duration", str(seconds)], out, bus)
    finally:
        memory.done.set()
        memory.join()
    minutes = seconds / 60.0
    disk = {p.name: p.stat().st_size for p in out.iterdir() if p.is_file()}
    evidence = sum(p.stat().st_size for p in (out / EVIDENCE_DIR).glob("*") if p.is_file())
    ctl = m["controller_node"]["compute_us"]
    t = m["timing"]
    return {
        "seconds": seconds,
        "rate_hz": case.rate_hz,
        "telemetry_every": case.telemetry_every,
        "cycles": t["cycles"],
        "cycles_planned": t["cycles_planned"],
        "outcome": m["conductor"]["outcome"],
        "verdict": m.get("verdict"),
        "failed_checks": _failed(m),
        # A long run's misses, put to their causes as the real-time figure's are.
        "deadline_misses": t["deadline_misses"],
        "misses_by_cause": t.get("misses_by_cause") or {},
        "controller_step_us": {k: ctl.get(k) or math.nan for k in ("p50", "p99", "max")},
        "latency_us": {k: t["latency_us"].get(k) or math.nan for k in ("p50", "p99", "max")},
        "rss_kib": memory.early_and_late(),
        "bytes_per_minute": {k: v / minutes for k, v in disk.items() if v > 4096},
        "frames_log_bytes_per_hour": disk.get(FRAME_LOG, 0) / minutes * 60.0,
        # Every miss, slow step, late wake and stall, for attribution (hilrig.verdict.evidence).
        "evidence_bytes_per_hour": evidence / minutes * 60.0,
        "wall_s": m["_wall_s"],
    }


# -- the parts -----------------------------------------------------------------------------


def median_time_s(fn: Callable[[], object], repeats: int) -> float:
    """The median wall time of *repeats* calls of *fn*, in seconds: the one timer of the benches."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _median_us(fn: Callable[[], object], repeats: int) -> float:
    return median_time_s(fn, repeats) * 1e6


def step_costs(repeats: int) -> dict[str, float]:
    """Each controller's step as the rig runs it: the law behind its input guard and its detectors
    (the frozen sensor, the servo's feedback), fed a platform turning, whose sensors agree and
    whose servo follows. And the law alone (`NAME_law`), the enhanced MFAC's guard with its
    detectors off, and the codec's encode and decode."""
    from firmware_model.failsafe import InputGuard, LossState
    from hilrig.scenario import build_controller, load_scenario

    sc = load_scenario("paper_fig4")
    dt = sc.sample_time
    n = 600  # one turn of a sine, so that the cycle joins up smoothly
    w = 2 * math.pi / (n * dt)
    motion = itertools.cycle([(10.0 + math.sin(w * k * dt), w * math.cos(w * k * dt)) for k in range(n)])
    off = sc.guard.model_copy(
        update={
            "frozen": sc.guard.frozen.model_copy(update={"enabled": False}),
            "servo": sc.guard.servo.model_copy(update={"enabled": False}),
        }
    )
    out = {}
    for name, cfg in (*((n, sc.guard) for n in ("enhanced_mfac", "baseline_mfac", "cfdl_mfac", "pid")), ("", off)):
        guard = InputGuard(build_controller(sc, name or "enhanced_mfac"), cfg)
        guard.rearm()

        def guarded(g: InputGuard = guard) -> float:
            return g.step(next(motion), (10.0, 0.0), g.u)  # its servo follows: the feedback is its command

        for _ in range(50):  # past the start-up branch and the detectors' windows
            guarded()
        out[name or "enhanced_mfac_without_detectors"] = _median_us(guarded, repeats)
        assert guard.state is LossState.OK, f"{name}: the bench's platform tripped the guard ({guard.last_event})"
        if not name:
            continue
        ctl = build_controller(sc, name)
        for _ in range(50):
            ctl.step(10.0, 0.0, 10.0, 0.0)
        out[f"{name}_law"] = _median_us(partial(ctl.step, 10.0, 0.0, 10.0, 0.0), repeats)
    codec, rx = Codec(), Codec()
    frame = codec.encode("Sensor", {"Status": 0, "Step": 1, "YawAngle": 12.345, "YawRate": -1.5})
    out["encode_with_e2e"] = _median_us(
        lambda: codec.encode("Sensor", {"Status": 0, "Step": 1, "YawAngle": 12.345, "YawRate": -1.5}), repeats
    )
    out["decode_with_e2e"] = _median_us(lambda: rx.decode(frame, check_sequence=False), repeats)
    return out


#: The bus-load table's telemetry: every step, or at 100 Hz whatever the loop rate.
TELEMETRY_HZ = 100.0


def bus_loads() -> dict[str, Any]:
    """Worst-case load of the rig's frames at each loop rate on classic CAN, from the DBC.

    Each rate with its telemetry every step, and decimated to TELEMETRY_HZ
    (timing.telemetry_every). The frames and their rates are hilrig.protocol.busload.run_frames';
    heartbeats stay at 10 Hz whatever the rate.
    """
    rows = []
    for rate in sorted({c.rate_hz for c in RATES}):
        for every in sorted({1, max(1, round(rate / TELEMETRY_HZ))}):
            frames = run_frames(1.0 / rate, 0.1, telemetry_every=every)
            for bitrate in (500_000, 1_000_000):
                rows.append(
                    {"rate_hz": rate, "telemetry_every": every, "bitrate": bitrate, "load": bus_load(frames, bitrate)}
                )
    frames = run_frames(1.0, 0.1)  # a loop at 1 Hz: a per-step frame's rate is its count per cycle
    bits = {f: frame_bits(f.data_bytes, extended=f.extended) for f in frames}
    per_cycle = sum(bits[f] for f in frames if f.per_step)
    per_cycle_lean = sum(bits[f] for f in frames if f.per_step and not f.telemetry)
    heartbeats = sum(bits[f] * f.rate_hz for f in frames if not f.per_step)
    telemetry = sum(bits[f] for f in frames if f.telemetry)  # per cycle, or per second at TELEMETRY_HZ

    def limits(bits_per_cycle: int, per_s_fixed: float) -> dict[str, dict[str, float]]:
        # Where the bus itself becomes the limit: 70 % load is the usual margin, 100 % the wall.
        return {
            str(b): {
                "at_70_percent": (0.7 * b - per_s_fixed) / bits_per_cycle,
                "at_100_percent": (b - per_s_fixed) / bits_per_cycle,
            }
            for b in (500_000, 1_000_000)
        }

    return {
        "frames_per_cycle": sum(f.per_step for f in frames),
        "bits_per_cycle_worst_case": per_cycle,
        "frames_per_cycle_telemetry_decimated": sum(f.per_step and not f.telemetry for f in frames),
        "bits_per_cycle_worst_case_telemetry_decimated": per_cycle_lean,
        "rows": rows,
        "max_rate_hz": limits(per_cycle, heartbeats),
        "max_rate_hz_telemetry_at_100_hz": limits(per_cycle_lean, heartbeats + TELEMETRY_HZ * telemetry),
    }


#: The frame-log formats a run's log could take, by python-can's extension. Not MF4: python-can's
#: MF4Writer builds the file in asammdf's temporary file and writes it only at stop()
#: (can/io/mf4.py, python-can 4.6.1), so a logger killed with -9 would leave nothing to read.
LOG_FORMATS = (".log", ".blf", ".asc")


def _killed_writer(source: str, path: str) -> None:
    """Child: *source*'s frames written to *path* as the logger writes them, flushed, then killed by the parent."""
    writer = can.Logger(path)
    for msg in can.LogReader(source):
        writer.on_message_received(msg)
    file = getattr(writer, "file", None)
    if file is not None:
        file.flush()  # the logger's own flush, every FLUSH_S: what a kill -9 must not lose
    print("written", flush=True)
    time.sleep(600)


def _readable(path: Path) -> int:
    """How many frames a reader gets from *path* before its end, or before the first thing it cannot read."""
    n = 0
    try:
        for _ in can.LogReader(str(path)):
            n += 1
    except Exception:  # a cut file: what came before the cut is what survived
        pass
    return n


def frame_log_formats(source: Path, tmp: Path, repeats: int) -> list[dict[str, Any]]:
    """Each of LOG_FORMATS, for the frames of *source* (a run's frame log): cost, size, and a kill -9.

    Write cost: the median over *repeats* writes of all the frames, per frame. Bytes per hour:
    at the frames a second each loop rate of RATES puts on the bus (run_frames, telemetry every
    step). Killed: a writer that wrote and flushed them all is killed with -9; the frames a
    reader then gets back.
    """
    frames = list(can.LogReader(str(source)))
    per_s = {rate: sum(f.rate_hz for f in run_frames(1.0 / rate, 0.1)) for rate in sorted({c.rate_hz for c in RATES})}
    rows = []
    for ext in LOG_FORMATS:
        path = tmp / f"format{ext}"
        costs = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            writer = can.Logger(str(path))
            for msg in frames:
                writer.on_message_received(msg)
            writer.stop()
            costs.append((time.perf_counter() - t0) / max(len(frames), 1))
        size = path.stat().st_size
        killed = tmp / f"killed{ext}"
        child = subprocess.Popen(
            [sys.executable, "-m", "hilrig.perf", "killed-writer", str(source), str(killed)],
            stdout=subprocess.PIPE,
            text=True,
        )
        assert child.stdout is not None
        child.stdout.readline()
        child.kill()
        child.wait()
        survived = _readable(killed)
        per_frame = size / max(len(frames), 1)
        rows.append(
            {
                "format": ext,
                "frames": len(frames),
                "write_us_per_frame": statistics.median(costs) * 1e6,
                "bytes_per_frame": per_frame,
                "read_back": _readable(path),
                "mb_per_hour": {f"{rate:g}": per_frame * n * 3600 / 1e6 for rate, n in per_s.items()},
                "killed_readable": survived,
                "killed_lost": len(frames) - survived,
            }
        )
    return rows


# -- the whole bench -----------------------------------------------------------------------


@dataclass
class BenchResult:
    plan: str
    machine: dict[str, Any]
    bus: dict[str, Any]
    floor: dict[str, Any] = field(default_factory=dict)
    lockstep: list[dict[str, Any]] = field(default_factory=list)
    realtime: list[dict[str, Any]] = field(default_factory=list)
    scale: list[dict[str, Any]] = field(default_factory=list)
    step_us: dict[str, float] = field(default_factory=dict)
    bus_load: dict[str, Any] = field(default_factory=dict)
    frame_log: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0


def machine() -> dict[str, Any]:
    return {
        "host": platform.node(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }


def run_bench(plan_name: str, progress: Callable[[str], None] = print) -> BenchResult:
    plan = Plan.named(plan_name)
    t0 = time.perf_counter()
    # udp_loopback always; the best bus too when it is another (vcan0).
    cfg = loopback_bus(free_udp_port())
    res = BenchResult(plan_name, machine(), cfg.model_dump(mode="json"))
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        bus = tmp / "bus.yaml"
        bus.write_text(cfg.model_dump_json())
        progress("floor: round trip")
        rtt = round_trip_floor(cfg, plan.round_trips)
        progress("floor: idle loop")
        res.floor = {"round_trip_us": rtt, "idle_loop_late_us": idle_loop_floor(plan.idle_s)}
        for monitor, every in LOCKSTEP_CASES:
            progress(f"lockstep {'with' if monitor else 'without'} the monitor, telemetry every {every} steps")
            res.lockstep.append(lockstep(tmp, bus, plan.lockstep_s, monitor, rtt["p50"], every))
        for case in RATES:
            progress(f"real time at {case.rate_hz:g} Hz, telemetry every {case.telemetry_every} steps")
            res.realtime.append(realtime(tmp, bus, case, plan.realtime_s, rtt["p99"]))
        for seconds in plan.scale_s:
            progress(f"scale: {seconds:g} s at {SCALE_CASE.rate_hz:g} Hz")
            res.scale.append(scale(tmp, bus, seconds))
        progress("frame-log formats")
        # The rig's own frames, as the first lockstep case logged them.
        log = tmp / _lockstep_name(*LOCKSTEP_CASES[0]) / FRAME_LOG
        res.frame_log = frame_log_formats(log, tmp, plan.log_repeats)
    progress("step costs")
    res.step_us = step_costs(plan.step_repeats)
    res.bus_load = bus_loads()
    res.wall_s = time.perf_counter() - t0
    return res


def best_bus_note() -> str:
    c = pick_bus()
    return f"{c.config.interface} {c.config.channel or ''}".strip()


def main() -> None:
    if sys.argv[1] == "echo":
        _echo(sys.argv[2], int(sys.argv[3]))
    elif sys.argv[1] == "idle":
        _idle(float(sys.argv[2]), float(sys.argv[3]))
    elif sys.argv[1] == "killed-writer":
        _killed_writer(sys.argv[2], sys.argv[3])


def to_plain(x: Any) -> Any:
    """*x* for JSON: a figure that could not be measured (NaN) is null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: to_plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_plain(v) for v in x]
    return x


def to_json(res: BenchResult) -> str:
    """The bench's figures, and its targets judged on them."""
    return json.dumps(to_plain({**asdict(res), "targets": [asdict(t) for t in targets(res)]}), indent=2) + "\n"


if __name__ == "__main__":
    main()


@dataclass(frozen=True)
class Target:
    """One of the bench's targets (issue 10's), against this run's figure."""

    what: str
    goal: str
    figure: str
    #: None: this run cannot judge it (a run cut short, or one whose misses its own load may have caused).
    met: bool | None
    #: The figures beside it that say what limits it: how busy the CPUs were, whose the misses.
    beside: str


def _rig_misses(rt: dict[str, Any]) -> int | None:
    """The misses a real-time run put on the rig (controller and transport); None if it did not attribute them."""
    c = rt.get("misses_by_cause") or {}
    return (c.get("controller", 0) + c.get("transport", 0)) if c else None


def targets(res: BenchResult) -> list[Target]:
    """The bench's targets, each judged on this run's figures and set beside what limits it."""
    n = _figure
    out: list[Target] = []
    ls = next((x for x in res.lockstep if x["monitor"] and x["telemetry_every"] == 1), None)
    if ls is not None:
        cpu = ls["cpu_share"]
        ratio = ls["step_over_floor_rtt"]
        out.append(
            Target(
                "lockstep, monitor and logger running: step p50 / floor round trip p50",
                "at most 2",
                n(ratio, ".2f"),
                None if not math.isfinite(ratio) else ratio <= 2.0,
                f"step {n(ls['step_p50_us'])} us; CPU of plant + controller + conductor"
                f" {n(sum(cpu.values()), '.0%')} of one",
            )
        )
    for rt in res.realtime:
        if rt["rate_hz"] not in (100.0, 1000.0):
            continue
        case = f"{rt['rate_hz']:g} Hz, {n(rt['deadline_us'])} us deadline, telemetry every {rt['telemetry_every']}"
        busy = f"CPUs {n(rt['cpu_busy'], '.0%')} busy; {rt['cycles']} of {rt['cycles_planned']} cycles, {rt['outcome']}"
        rig = _rig_misses(rt)
        host = (rt.get("misses_by_cause") or {}).get("host_stall", 0)
        # The rig that takes every CPU stalls its own loops: then the stalls that excuse its
        # misses may be its own load, and none of them can be called the host's alone.
        saturated = host > 0 and rt["cpu_busy"] >= SATURATED
        out.append(
            Target(
                f"{case}: misses the rig caused (controller + transport)",
                "0",
                "-" if rig is None else str(rig),
                None if rig is None or rt["outcome"] != "completed" or (rig == 0 and saturated) else rig == 0,
                f"{host} put on host stalls"
                + (", which at this load can be the rig's own" if saturated else "")
                + f"; verdict {_verdict(rt)}; {busy}",
            )
        )
        if rt["rate_hz"] == 1000.0:
            ratio = rt["p99_over_floor_p99"]
            out.append(
                Target(
                    f"{case}: latency p99 / floor round trip p99",
                    "at most 1.5",
                    n(ratio, ".2f"),
                    None if not math.isfinite(ratio) else ratio <= 1.5,
                    f"p99 {n(rt['latency_us']['p99'])} us; {busy}",
                )
            )
    controllers = {k: v for k, v in res.step_us.items() if not k.endswith("_with_e2e")}
    if controllers:
        name = max(controllers, key=lambda k: controllers[k])
        worst = controllers[name]
        out.append(
            Target(
                "each controller's step, median",
                "under 10 us",
                f"{n(worst, '.1f')} us ({name}, the slowest)",
                worst < 10.0,
                "",
            )
        )
    return out


def targets_table(res: BenchResult) -> list[str]:
    """The targets' table (markdown lines)."""
    verdict = {True: "met", False: "**not met**", None: "not judged"}
    lines = [
        "## Targets",
        "",
        "| target | goal | this run | | beside it |",
        "| --- | --- | --- | --- | --- |",
    ]
    for t in targets(res):
        lines.append(f"| {t.what} | {t.goal} | {t.figure} | {verdict[t.met]} | {t.beside} |")
    short = (
        "" if res.plan == "full" else f" Its real-time runs here (`--{res.plan}`) are shorter than the 60 s they name."
    )
    return [
        *lines,
        "",
        f"The targets are issue 10's.{short} The 100 Hz one is also 20 runs of 60 s in a row, which",
        "tools/realtime_series.py runs; the flat memory of an hour at 1 kHz is tools/scale_run.py's.",
        "",
    ]


def _causes(rt: dict[str, Any]) -> str:
    c = rt.get("misses_by_cause") or {}
    if not c:
        return str(rt["deadline_misses"])
    left = rt["deadline_misses"] - sum(c.values())
    return f"{c.get('controller', 0)} / {c.get('transport', 0)} / {c.get('host_stall', 0)}" + (
        f" ({left} not attributed)" if left > 0 else ""
    )


def to_markdown(res: BenchResult) -> str:
    """docs/performance.md: every figure next to the floor it is measured against, from one run."""
    f = res.floor
    rtt, idle = f["round_trip_us"], f["idle_loop_late_us"]

    n = _figure

    m, bl = res.machine, res.bus_load
    lines = [
        "# Performance",
        "",
        f"Generated by `hilrig bench{'' if res.plan == 'full' else ' --' + res.plan}` on {m['host']} ({m['cpus']} CPUs,"
        f" Python {m['python']}, {m['platform']}), {m['date']}, in {res.wall_s:.0f} s, on"
        f" {res.bus['interface']} {res.bus['channel']}. Every figure is measured in the same run as its floor.",
        "",
        *targets_table(res),
        "## The floor",
        "",
        "| what | p50 | p99 | max | |",
        "| --- | --- | --- | --- | --- |",
        f"| bare python-can round trip, two processes (us) | {n(rtt['p50'])} | {n(rtt['p99'])} | {n(rtt['max'])} |"
        f" {n(rtt['count'])} round trips |",
        f"| idle loop sleeping to 1 kHz ticks: lateness (us) | {n(idle['p50'])} | {n(idle['p99'])} | {n(idle['max'])} |"
        f" {n(idle['late_over_2ms_per_min'], '.1f')} wake-ups a minute more than 2 ms late |",
        "",
        "## Lockstep (paper scenario)",
        "",
        "| monitor | telemetry every | steps/s | times real time | step p50 (us) | step / floor round trip |"
        " CPU plant / controller / conductor |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for ls in res.lockstep:
        cpu = ls["cpu_share"]
        lines.append(
            f"| {'yes' if ls['monitor'] else 'no'} | {ls['telemetry_every']} | {n(ls['steps_per_s'])} |"
            f" {n(ls['times_real_time'], '.1f')} |"
            f" {n(ls['step_p50_us'])} | {n(ls['step_over_floor_rtt'], '.1f')} |"
            f" {n(cpu['plant'], '.0%')} / {n(cpu['controller'], '.0%')} / {n(cpu['conductor'], '.0%')} |"
        )
    lines += [
        "",
        "## Real time",
        "",
        "| rate | telemetry every | controller | deadline (us) | cycles | latency p50 / p99 / max (us) |"
        " response on the bus p50 / p99 / max (us) | jitter p99 (us) |"
        " misses: controller / transport / host stall | p99 / floor p99 | CPU plant / controller / conductor |"
        " the machine's CPUs busy | superseded | outcome | verdict |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for rt in res.realtime:
        lat, rsp, cpu = rt["latency_us"], rt["response_us"], rt["cpu_share"]
        lines.append(
            f"| {rt['rate_hz']:g} Hz | {rt['telemetry_every']} | {rt['controller']} | {n(rt['deadline_us'])} |"
            f" {rt['cycles']} of"
            f" {rt['cycles_planned']} | {n(lat['p50'])} / {n(lat['p99'])} / {n(lat['max'])} |"
            f" {n(rsp['p50'])} / {n(rsp['p99'])} / {n(rsp['max'])} |"
            f" {n(rt['jitter_p99_us'])} |"
            f" {_causes(rt)} | {n(rt['p99_over_floor_p99'], '.2f')} |"
            f" {n(cpu['plant'], '.0%')} / {n(cpu['controller'], '.0%')} / {n(cpu['conductor'], '.0%')} |"
            f" {n(rt['cpu_busy'], '.0%')} | {rt['superseded']} | {rt['outcome']} | {_verdict(rt)} |"
        )
    lines += [
        "",
        "Latency is the platform's (the emulator's send to its read of the command); the deadline is",
        "judged on the response on the bus (both frames' receive timestamps on the conductor's socket),",
        "which an outside platform has too. Each miss is attributed (hilrig.verdict.attribution); only the",
        "controller's and the transport's count against a run's limit, and a run whose misses were the",
        "host's is inconclusive. The machine's CPUs busy is every process's share of both, from",
        "/proc/stat over the run: near 100 %, the rig itself leaves its loops no CPU to spare.",
        "Superseded: steps whose sample a controller behind took with the next one already queued,",
        "sending no command for it (their steps are misses, put to their cause).",
        "",
        *scale_table(res.scale),
        "## One step, in microseconds (median)",
        "",
        "| " + " | ".join(res.step_us) + " |",
        "| " + " | ".join("---" for _ in res.step_us) + " |",
        "| " + " | ".join(n(v, ".1f") for v in res.step_us.values()) + " |",
        "",
        "## Bus load on classic CAN (worst-case bit stuffing, from the DBC)",
        "",
        f"{bl['frames_per_cycle']} frames per cycle, {bl['bits_per_cycle_worst_case']} bits; with the telemetry"
        f" at {TELEMETRY_HZ:g} Hz (`timing.telemetry_every`), {bl['frames_per_cycle_telemetry_decimated']} frames,"
        f" {bl['bits_per_cycle_worst_case_telemetry_decimated']} bits. Heartbeats at 10 Hz on top.",
        "",
        "| loop rate | telemetry every | 500 kbit/s | 1 Mbit/s |",
        "| --- | --- | --- | --- |",
    ]
    by_case: dict[tuple[float, int], dict[int, float]] = {}
    for row in bl["rows"]:
        by_case.setdefault((row["rate_hz"], row["telemetry_every"]), {})[row["bitrate"]] = row["load"]
    for (rate, every), loads in by_case.items():
        lines.append(f"| {rate:g} Hz | {every} | {loads[500_000]:.0%} | {loads[1_000_000]:.0%} |")

    def limit(mx: dict[str, dict[str, float]]) -> str:
        return (
            f"{mx['500000']['at_70_percent']:.0f} Hz at 500 kbit/s ({mx['500000']['at_100_percent']:.0f} Hz at full"
            f" load) and {mx['1000000']['at_70_percent']:.0f} Hz at 1 Mbit/s ({mx['1000000']['at_100_percent']:.0f} Hz)"
        )

    lines += [
        "",
        f"The bus itself is the limit above {limit(bl['max_rate_hz'])}, with the usual 70 % margin; with the"
        f" telemetry at {TELEMETRY_HZ:g} Hz, above {limit(bl['max_rate_hz_telemetry_at_100_hz'])}. udp_loopback and"
        " vcan have no bitrate: there the bus is not a limit.",
        "",
        *frame_log_table(res.frame_log),
    ]
    return "\n".join(lines)


def frame_log_table(rows: list[dict[str, Any]]) -> list[str]:
    """The frame-log formats' table (markdown lines); none without rows."""
    if not rows:
        return []
    n = _figure
    rates = list(rows[0]["mb_per_hour"])
    lines = [
        f"## The frame log's format ({rows[0]['frames']} of the rig's frames, through python-can)",
        "",
        "| format | write per frame (us, median) | bytes per frame |"
        + "".join(f" MB per hour at {r} Hz |" for r in rates)
        + " frames readable after kill -9 (of those flushed) |",
        "| --- | --- | --- |" + " --- |" * len(rates) + " --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['format']} | {n(r['write_us_per_frame'], '.1f')} | {n(r['bytes_per_frame'], '.1f')} |"
            + "".join(f" {n(r['mb_per_hour'][rate])} |" for rate in rates)
            + f" {r['killed_readable']} of {r['frames']} |"
        )
    return [
        *lines,
        "",
        "MF4 is not measured: python-can's MF4Writer writes the file only when it stops, so a logger",
        "killed with -9 leaves nothing. The write cost includes opening and closing the file once.",
        "",
    ]


def _figure(x: float | None, spec: str = ".0f") -> str:
    """A figure for a table; "-" for one that could not be measured."""
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def scale_table(runs: list[dict[str, Any]]) -> list[str]:
    """The scale figure's table (markdown lines), for the full bench and tools/scale_run.py; none without runs."""
    if not runs:
        return []
    n = _figure
    lines = [
        "## Scale: real time, a long run against a short one",
        "",
        "| run | rate | telemetry every | cycles | misses: controller / transport / host stall | verdict |"
        " controller step p50 / p99 (us) | latency p50 / p99 (us) |"
        " RSS early-late, plant / controller / conductor / log / monitor (KiB) | frame log per hour (MB) |"
        " evidence per hour (MB) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for sc in runs:
        step, lat, rss = sc["controller_step_us"], sc["latency_us"], sc["rss_kib"]
        mem = " / ".join(f"{rss.get('early', {}).get(r, '-')}-{rss.get('late', {}).get(r, '-')}" for r in ROLES)
        lines.append(
            f"| {sc['seconds'] / 60:g} min | {sc['rate_hz']:g} Hz | {sc['telemetry_every']} |"
            f" {sc['cycles']} of {sc['cycles_planned']} | {_causes(sc)} | {_verdict(sc)} |"
            f" {n(step['p50'])} / {n(step['p99'])} | {n(lat['p50'])} / {n(lat['p99'])} | {mem} |"
            f" {n(sc['frames_log_bytes_per_hour'] / 1e6)} |"
            f" {n(sc.get('evidence_bytes_per_hour', math.nan) / 1e6, '.1f')} |"
        )
    return [*lines, ""]
