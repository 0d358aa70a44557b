"""`hilrig run`: plant, controller and logger as separate processes, and the run's report.

The nodes talk only through CAN frames. This process starts them, waits for each to say
its bus is open (a READY line, so nothing waits on a sleep), relays the plant's progress,
and at the end merges what the nodes wrote into metrics.json. Whatever happens, no child
outlives it: Ctrl-C, SIGTERM, a dead node and a crash all end in the same clean-up.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import can

from hilrig import rundir
from hilrig.bus import BusChoice
from hilrig.checks import Check, run_checks
from hilrig.cli.viewer_args import viewer_argv
from hilrig.errors import HilrigError, ProtocolError
from hilrig.metrics import tracking_metrics
from hilrig.protocol import Codec, E2EStatus
from hilrig.protocol.busload import bus_load
from hilrig.scenario import Scenario, build_controller, load_scenario
from hilrig.trace import Trace
from hilrig.viewer import ViewerSpec

#: Frames on the bus per control sample (all 8 bytes): Sensor, Reference, ServoCommand,
#: ServoFeedback, PlantTelemetry, ControllerTelemetry, ControllerTelemetry2.
FRAMES_PER_SAMPLE = 7
FRAME_LOG = "frames.log"  # candump -L format: python-can, can-utils and cantools all read it


@dataclass
class RunOptions:
    scenario: Path
    bus: BusChoice
    mode: str = "lockstep"
    duration: float | None = None
    controller: str | None = None
    out: Path = Path("runs/run")
    junit: Path | None = None
    slow_ms: float = 0.0
    quiet: bool = False
    viewer: ViewerSpec = field(default_factory=ViewerSpec)
    monitor: bool = True


@dataclass
class Node:
    name: str
    proc: subprocess.Popen[str]
    lines: queue.Queue[str | None] = field(default_factory=queue.Queue)

    def pump(self, echo: IO[str] | None) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if echo is not None and not line.startswith("READY"):
                echo.write(line)
                echo.flush()
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def wait_ready(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self.lines.get(timeout=max(deadline - time.monotonic(), 0.0))
            except queue.Empty:
                raise HilrigError(f"{self.name} node did not open its bus within {timeout:g} s") from None
            if line is None:
                raise HilrigError(f"{self.name} node exited at start-up (exit code {self.proc.wait()})")
            if line == f"READY {self.name}":
                return


def bus_load_figures(sc: Scenario, bitrate: int) -> dict[str, Any]:
    rate = 1.0 / sc.sample_time
    frames = [(8, FRAMES_PER_SAMPLE * rate), (2, 2.0 / sc.timing.heartbeat_s)]
    load = bus_load(frames, bitrate)
    return {"bitrate": bitrate, "frames_per_s": sum(r for _, r in frames), "worst_case_load": load}


class Orchestrator:
    def __init__(self, opts: RunOptions) -> None:
        self.opts = opts
        self.sc = load_scenario(opts.scenario)
        self.controller = build_controller(self.sc, opts.controller)  # fail fast on a bad controller
        self.out = rundir.prepare(opts.out)
        self.nodes: list[Node] = []

    def _spawn(self, name: str, args: list[str]) -> Node:
        cmd = [sys.executable, "-m", "hilrig", *args, "--bus-json", self.opts.bus.config.model_dump_json()]
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env)
        node = Node(name, proc)
        echo = None if self.opts.quiet else sys.stdout
        threading.Thread(target=node.pump, args=(echo,), daemon=True).start()
        self.nodes.append(node)
        return node

    def stop_all(self, grace: float = 5.0) -> None:
        for n in self.nodes:
            if n.proc.poll() is None:
                n.proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + grace
        for n in self.nodes:
            try:
                n.proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                n.proc.kill()
                n.proc.wait()

    def run(self) -> int:
        o, sc = self.opts, self.sc
        scen = str(o.scenario)
        load = bus_load_figures(sc, o.bus.config.bitrate)
        if not o.quiet:
            print(f"hilrig run: bus {o.bus.config.interface} {o.bus.config.channel or ''} ({o.bus.reason})")
            print(
                f"hilrig run: {load['frames_per_s']:.0f} frames/s, worst-case bus load "
                f"{load['worst_case_load']:.1%} at {load['bitrate'] / 1000:g} kbit/s"
            )
        rundir.write_config(
            self.out,
            rundir.resolved_config(
                sc, self.controller, mode=o.mode, bus=o.bus.config.model_dump(mode="json"), bus_reason=o.bus.reason
            ),
        )
        t0 = time.monotonic()
        codes: dict[str, int | None] = {}
        try:
            ctl_args = ["controller", scen, "--out", str(self.out)]
            if o.controller:
                ctl_args += ["--controller", o.controller]
            if o.slow_ms:
                ctl_args += ["--slow-ms", str(o.slow_ms)]
            # Logger and controller start together; the plant only once both listen.
            background = ["--background"] if o.mode == "realtime" else []
            starting = [
                self._spawn("logger", ["log", str(self.out / FRAME_LOG), *background]),
                self._spawn("controller", ctl_args),
            ]
            if o.monitor:
                mon_args = ["monitor", "--out", str(self.out), "--scenario", scen, *viewer_argv(o.viewer), *background]
                starting.append(self._spawn("monitor", mon_args))
            for node in starting:
                node.wait_ready(sc.timing.startup_timeout_s)
            plant_args = ["plant", scen, "--mode", o.mode, "--out", str(self.out)]
            if o.duration is not None:
                plant_args += ["--duration", str(o.duration)]
            plant = self._spawn("plant", plant_args)
            codes["plant"] = plant.proc.wait()
            # The plant's STOP frame ends the controller and the logger; give them a moment.
            for n in self.nodes:
                if n.name != "plant":
                    try:
                        codes[n.name] = n.proc.wait(timeout=5.0)
                    except subprocess.TimeoutExpired:
                        codes[n.name] = None
        except KeyboardInterrupt:
            print("hilrig run: interrupted: stopping the nodes", file=sys.stderr)
            self.stop_all()
            self.report(time.monotonic() - t0, codes, interrupted=True)
            return 130
        finally:
            self.stop_all()
        return self.report(time.monotonic() - t0, codes)

    def report(self, elapsed: float, codes: dict[str, int | None], interrupted: bool = False) -> int:
        o, sc = self.opts, self.sc
        plant = _read_json(
            self.out / "plant.json",
            {
                "outcome": "missing",
                "steps": 0,
                "steps_planned": sc.steps,
                "latency_us": {},
                "frames": {},
                "deadline_misses": 0,
            },
        )
        ctl = _read_json(self.out / "controller.json", {"outcome": "missing", "frames": {}, "compute_us": {}})
        if codes.get("controller") not in (0, None) and ctl["outcome"] == "running":
            ctl["outcome"] = f"died (exit code {codes['controller']})"
        trace_path = self.out / "trace.csv"
        tracking: dict[str, Any] = {}
        if trace_path.exists():
            trace = Trace.read_csv(trace_path)
            tracking = tracking_metrics(trace)
            from hilrig.figure import plot_run

            plot_run(trace, self.out / "figure.png", f"{sc.name}: {self.controller.type_name}, {o.mode} over CAN")
        pf, cf = plant.get("frames", {}), ctl.get("frames", {})

        def both(key: str) -> int:
            return int(pf.get(key, 0)) + int(cf.get(key, 0))

        metrics: dict[str, Any] = {
            "scenario": sc.name,
            "mode": o.mode,
            "controller": self.controller.type_name,
            "bus": {
                "interface": o.bus.config.interface,
                "channel": o.bus.config.channel,
                "reason": o.bus.reason,
                **bus_load_figures(sc, o.bus.config.bitrate),
            },
            "tracking": tracking,
            "timing": {
                "cycles": plant.get("steps", 0),
                "latency_us": plant.get("latency_us", {}),
                "period_us": plant.get("period_us", {}),
                "jitter_us": plant.get("jitter_us", {}),
                "deadline_misses": plant.get("deadline_misses", 0),
                "controller_compute_us": ctl.get("compute_us", {}),
                "failsafe_steps": plant.get("failsafe_steps", 0),
            },
            "frames": {
                k: both(k)
                for k in ("received", "lost", "repeated", "wrong_sequence", "crc_errors", "undecodable", "stale")
            },
            "plant": plant,
            "controller_node": ctl,
            "exit_codes": codes,
            "wall_time_s": elapsed,
            "interrupted": interrupted,
        }
        metrics["frames"].update(audit_frame_log(self.out / FRAME_LOG))
        anomalies: dict[str, int] = {}
        for node, counts in (("plant", pf), ("controller", cf)):
            for key, n in counts.get("anomalies", {}).items():
                anomalies[f"{node} saw {key}"] = n
        metrics["frames"]["anomalies"] = anomalies
        checks = run_checks(sc, {**metrics, "controller": ctl})
        metrics["checks"] = [c.as_dict() for c in checks]
        metrics["passed"] = all(c.passed for c in checks) and not interrupted
        rundir.write_metrics(self.out, metrics)
        if o.junit is not None:
            from hilrig.junit import write_junit

            write_junit(o.junit, f"hilrig.{sc.name}.{o.mode}", checks, elapsed)
        print_summary(metrics, checks, self.out)
        return 0 if metrics["passed"] else 1


def _read_json(path: Path, default: dict[str, Any]) -> dict[str, Any]:
    try:
        data: dict[str, Any] = json.loads(path.read_text())
        return data
    except (OSError, ValueError):
        return default


def audit_frame_log(path: Path) -> dict[str, int]:
    """Decode a frame log with the DBC and check every counter, as a third party would."""
    out = {"logged": 0, "log_gaps": 0, "log_errors": 0}
    if not path.exists():
        return out
    codec = Codec()
    try:
        for msg in can.LogReader(str(path)):
            out["logged"] += 1
            try:
                f = codec.decode(msg)
            except ProtocolError:
                out["log_errors"] += 1
                continue
            if f.status not in (E2EStatus.OK, E2EStatus.INITIAL, E2EStatus.UNPROTECTED):
                out["log_gaps"] += 1
    except (OSError, ValueError):
        out["log_errors"] += 1
    return out


def print_summary(m: dict[str, Any], checks: list[Check], out: Path) -> None:
    tr, tm, fr = m["tracking"], m["timing"], m["frames"]
    lat = tm["latency_us"] or {}

    def f(v: Any, spec: str = ".1f") -> str:
        return "-" if v is None else format(v, spec)

    print(
        f"\nhilrig run: {m['scenario']}, {m['controller']}, {m['mode']}, {tm['cycles']} cycles, "
        f"{m['wall_time_s']:.1f} s wall"
    )
    print(
        "  tracking   RMS {} deg   RMS after 10 s {} deg   max after 10 s {} deg".format(
            f(tr.get("rmse_deg"), ".4f"),
            f(tr.get("rmse_after_10s_deg"), ".4f"),
            f(tr.get("max_abs_error_after_10s_deg"), ".4f"),
        )
    )
    print(
        f"  latency    p50 {f(lat.get('p50'))} us   p99 {f(lat.get('p99'))} us   max {f(lat.get('max'))} us"
        f"   deadline misses {tm['deadline_misses']}"
    )
    print(
        f"  frames     {fr['received']} received, {fr['logged']} logged, {fr['lost']} lost, "
        f"{fr['crc_errors']} CRC errors, {fr['repeated']} repeated, {fr['stale']} stale"
    )
    for c in checks:
        print(f"  [{'PASS' if c.passed else 'FAIL'}] {c.name}: {c.detail}")
    print(f"  {'PASSED' if m['passed'] else 'FAILED'}; written to {out}/")
