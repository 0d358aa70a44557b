"""Helpers for tests that run hilrig as real processes on real buses."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path

import pytest
import yaml

from hilrig.bus import BusConfig, load_bus_config, open_bus
from hilrig.errors import ProtocolError
from hilrig.paths import CONFIG_DIR
from hilrig.protocol import Codec
from hilrig.protocol.binding import BINDING_DIR
from hilrig.protocol.vocabulary import ControllerHeartbeatState, MessageId, RunControlCommand

PAPER = CONFIG_DIR / "scenarios" / "paper_fig4.yaml"


def udp_bus_config(tmp_path: Path) -> Path:
    """A udp_loopback bus YAML (the default bus, on this host only) on a port no other test uses.

    A multicast group is shared by every process on the host, so the port is what keeps
    tests (and two test runs at once) apart: the kernel picks one that is free now.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        port = s.getsockname()[1]
    path = tmp_path / "bus.yaml"
    path.write_text(yaml.safe_dump({"interface": "udp_loopback", "channel": "239.74.163.9", "options": {"port": port}}))
    return path


#: Bare python-can scripts that import nothing from hilrig: an outside platform, an outside controller.
STANDINS = Path(__file__).parent / "standins"


def bus_kwargs(bus_yaml: Path) -> str:
    """A bus YAML as the stand-ins take it: can.Bus keyword arguments in JSON."""
    cfg = yaml.safe_load(bus_yaml.read_text())
    return json.dumps({"interface": cfg["interface"], "channel": cfg["channel"], **cfg.get("options", {})})


def start_standin(name: str, *args: str) -> subprocess.Popen[str]:
    """A stand-in of tests/standins/, once it says READY (its bus is open)."""
    p = subprocess.Popen(
        [sys.executable, str(STANDINS / f"{name}.py"), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout is not None and p.stdout.readline().strip() == "READY", p.stderr.read() if p.stderr else ""
    return p


def hilrig_argv(*args: str) -> list[str]:
    return [sys.executable, "-m", "hilrig", *args]


def arming_log(controller_report: dict) -> list[tuple[str, str]]:
    """A controller report's arming changes, each as (state, source): `("estopped", "operator")`."""
    return [(e["state"], e["source"]) for e in controller_report["arming"]]


def run_hilrig(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(hilrig_argv(*args), capture_output=True, text=True, timeout=timeout)


def run_rig(
    scenario: Path, mode: str, bus: Path, out: Path, *extra: str, timeout: float = 300
) -> subprocess.CompletedProcess[str]:
    """`hilrig run` of *scenario* on *bus* into *out*, quietly; *extra* are further options."""
    argv = ["run", str(scenario), "--mode", mode, "--bus", str(bus), "--out", str(out), "--quiet", *extra]
    return run_hilrig(*argv, timeout=timeout)


#: Real-time runs of a test that asserts tracking: how many, at most, until one is judged.
JUDGED_TRIES = 3


def run_rig_judged(
    scenario: Path, bus: Path, out: Path, *extra: str, tries: int = JUDGED_TRIES
) -> tuple[subprocess.CompletedProcess[str], dict]:
    """A real-time `hilrig run` whose tracking the rig could judge; again, up to *tries* times, if not.

    A stall of the host past the controller's 30 ms hold latches its failsafe, as it must,
    and the run says its tracking is inconclusive (hilrig.verdict.attribution.host_latch): then
    there is nothing to assert about the loop. Every 10-minute soak here latched within
    about 4 minutes, and one CI run of a 12 s test did. Each try's reason is kept: all of
    them inconclusive fails, so a rig that made every run inconclusive would not pass.
    """
    reasons = []
    for _ in range(tries):
        shutil.rmtree(out, ignore_errors=True)
        r = run_rig(scenario, "realtime", bus, out, *extra, timeout=300)
        m = json.loads((out / "metrics.json").read_text())
        tracking = {c["name"]: c for c in m["checks"]}.get("tracking")
        if tracking is None or tracking["verdict"] != "inconclusive":
            return r, m
        reasons.append(tracking["detail"])
    raise AssertionError(f"{tries} runs, none with its tracking judged: {reasons}")


def short_scenario(tmp_path: Path, **overrides: object) -> Path:
    """The paper scenario with overrides, written next to the test's files."""
    data = yaml.safe_load(PAPER.read_text())
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    data["controller"] = str(CONFIG_DIR / "controllers" / f"{data['controller']}.yaml")
    p = tmp_path / "scenario.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def realtime_fault_mix(dt: float, watchdog_s: float) -> list[dict]:
    """One of each kind of input fault the controller must catch, a second apart, for a real-time run.

    Each lasts two periods and is held (detected within the issue's bound of 3 periods, the
    command released without a bump), and the last, a loss past the watchdog, latches the
    failsafe: the rule for short and long losses, on the clock of a real bus.
    """
    hold = {"reaction": "hold", "within_periods": 3, "max_release_step_deg": 0.5}
    short = 2 * dt
    faults: list[dict] = [
        {"kind": "drop", "target": "Sensor", "duration": short, "expect": hold},
        {"kind": "corrupt", "target": "Sensor", "duration": short, "expect": hold},
        {"kind": "counter_skip", "target": "Sensor", "duration": short, "expect": hold},
        {"kind": "reorder", "target": "Sensor", "duration": 4 * dt, "expect": hold},
        {"kind": "out_of_range", "target": "yaw_rate", "duration": short, "expect": hold},
        {"kind": "drop", "target": "Sensor", "duration": watchdog_s + 5 * dt, "expect": {"reaction": "failsafe"}},
    ]
    return [{**f, "start": 1.5 + i} for i, f in enumerate(faults)]


def judge_realtime_faults(m: dict) -> None:
    """Every fault check of a real-time run passed, and no other check failed: inconclusive is not a pass.

    A run still inconclusive (the caller runs it with --rerun-inconclusive first) is skipped,
    saying which checks the host left unjudged and why.
    """
    faults = [c for c in m["checks"] if c["name"].startswith("fault_")]
    assert len(faults) == len(m["faults"]) > 0, m["checks"]
    failed = [c for c in m["checks"] if c["verdict"] == "fail"]
    assert not failed, failed
    assert m["conductor"]["outcome"] == "completed", m["conductor"]
    unjudged = [f"{c['name']}: {c['detail']}" for c in m["checks"] if c["verdict"] == "inconclusive"]
    if unjudged:
        pytest.skip(f"inconclusive after {len(m['attempts']) or 1} attempt(s): {'; '.join(unjudged)}")
    assert all(c["verdict"] == "pass" for c in faults), faults


def responses_in_frame_log(run_dir: Path, steps: int) -> list[float]:
    """Each run step's response on the bus (s), read from the logger's frame log: a second witness to the conductor's.

    The same datagram carries the same kernel receive stamp on every socket, so the
    logger's log times each step as the conductor's socket did. Read here with python-can
    and cantools alone, by the conductor's rules (hilrig.nodes.responses): run step 0 is
    START's Arg; a step's first ServoCommand answers it if stamped after its Sensor frame
    (either may be read first) and read before the Sensor frame SETTLE_STEPS later; the
    first *steps* run steps are timed.
    """
    import can
    import cantools

    from hilrig.nodes.responses import SETTLE_STEPS
    from hilrig.protocol import DBC_PATH
    from hilrig.protocol.vocabulary import RunControlCommand

    by_id = {m.frame_id: m for m in cantools.database.load_file(str(DBC_PATH)).messages}
    start: int | None = None
    step = raw = -1  # the last Sensor frame's run step, and its Step signal
    sensed: dict[int, float] = {}  # run step -> its Sensor frame's stamp
    early: dict[int, float] = {}  # run step -> its command's stamp, read before the Sensor frame
    answers: dict[int, float] = {}
    for msg in can.LogReader(str(run_dir / "frames.log")):
        m = by_id.get(msg.arbitration_id)
        if m is None:
            continue
        sig = m.decode(bytes(msg.data), decode_choices=False)
        if m.name == "RunControl" and sig["Command"] == RunControlCommand.START and start is None:
            start = int(sig["Arg"]) & 0xFF
        elif start is None:
            continue
        elif m.name == "Sensor" and (step >= 0 or int(sig["Step"]) == start):
            ahead = (int(sig["Step"]) - raw) & 0xFF if step >= 0 else 1  # on, mod 256; 0: a repeat
            if not ahead:
                continue
            step, raw = step + ahead, int(sig["Step"])
            sensed[step] = msg.timestamp
            if step in early and early[step] >= msg.timestamp and step < steps:
                answers[step] = early[step] - msg.timestamp
        elif m.name == "ServoCommand" and step >= 0:
            k = step + ((int(sig["Step"]) - raw + 128) & 0xFF) - 128
            if k > step:
                early.setdefault(k, msg.timestamp)
            elif k > step - SETTLE_STEPS and k in sensed and k < steps and k not in answers:
                answers[k] = msg.timestamp - sensed[k]
    return list(answers.values())


def check_responses_against_log(run_dir: Path, m: dict) -> None:
    """The run's bus response figures (metrics.json) are the frame log's, read apart from the rig.

    The count and the maximum exactly (to the log's microsecond stamps), the median to the
    0.5 % the rig's histogram keeps percentiles to (hilrig.verdict.reports.Stats).
    """
    import numpy as np
    import pytest

    logged = np.array(responses_in_frame_log(run_dir, m["timing"]["cycles"])) * 1e6
    rt = m["timing"]["response_us"]
    assert rt["count"] == len(logged) > 0, (rt, len(logged))
    assert rt["max"] == pytest.approx(logged.max(), abs=1.0), (rt, logged.max())
    # The same rank as the histogram's median (Stats.quantile: the lower middle of an even count),
    # not numpy's mean of the two middle ones: they differed by 2.2 us of 342 in a CI run.
    middle = float(np.sort(logged)[int(0.5 * (len(logged) - 1))])
    assert rt["p50"] == pytest.approx(middle, rel=0.005, abs=1.0), (rt, middle)


class LateController(threading.Thread):
    """An outside controller ECU: alive and commanding, each command for the sensor frame before the last."""

    def __init__(self, bus_yaml: Path, behind: int) -> None:
        super().__init__(daemon=True)
        self.bus = open_bus(
            load_bus_config(bus_yaml), filters=frozenset({(MessageId.Sensor, False), (MessageId.RunControl, False)})
        )
        self.codec = Codec()
        self.behind = behind
        self.answered = 0
        self.stop = threading.Event()

    def run(self) -> None:
        steps: list[int] = []
        heartbeat = 0.0
        while not self.stop.is_set():
            msg = self.bus.recv(0.02)
            if (t := time.monotonic()) - heartbeat >= 0.05:
                heartbeat = t
                state = {"State": ControllerHeartbeatState.OPERATIONAL}
                self.bus.send(self.codec.encode("ControllerHeartbeat", state))
            if msg is None:
                continue
            try:
                f = self.codec.decode(msg)
            except ProtocolError:
                continue
            if f.name == "RunControl" and int(f["Command"]) == RunControlCommand.STOP:
                return
            if f.name == "Sensor" and f.status.valid:
                steps.append(int(f["Step"]))
                if len(steps) > self.behind:
                    step = steps[-1 - self.behind]
                    self.bus.send(self.codec.encode("ServoCommand", {"Mode": 0, "Step": step, "Command": 0.0}))
                    self.answered += 1

    def close(self) -> None:
        self.stop.set()
        self.join(timeout=10)
        self.bus.shutdown()


#: How often wait_for_frame looks at its peers while the bus is quiet.
PEER_POLL_S = 0.5


def wait_for_frame(
    bus_yaml: Path,
    name: str,
    count: int = 30,
    timeout: float = 30.0,
    codec: Codec | None = None,
    peers: Mapping[str, subprocess.Popen[str]] | None = None,
) -> None:
    """Listen on the test's bus until *count* frames *name* (of *codec*'s DBC, hilrig's by default) have passed.

    30 ServoCommands are more than the controller answers between its ARM and the run's
    first step (the conductor lets it settle for 0.1 s), so the run itself has begun.
    A process of *peers* that ends first fails the wait at once, with its exit code and
    what it printed: a rig that ended before the test listened leaves a silent bus, and
    "no frame" alone does not say why.
    """
    frame_id = (codec or Codec()).frame_id(name)
    seen = 0
    silent_since = time.monotonic()
    with open_bus(BusConfig.model_validate(yaml.safe_load(bus_yaml.read_text()))) as bus:
        while seen < count:
            msg = bus.recv(PEER_POLL_S if peers else timeout)
            for role, p in (peers or {}).items():
                if p.poll() is not None:
                    out, err = p.communicate(timeout=10)
                    raise AssertionError(
                        f"the {role} exited ({p.returncode}) after {seen} {name} frames:\n{out[-2000:]}\n{err[-2000:]}"
                    )
            if msg is None:
                assert time.monotonic() - silent_since < timeout, f"no {name} frame within {timeout} s"
                continue
            silent_since = time.monotonic()
            seen += msg.arbitration_id == frame_id


def start(args: list[str], **kw) -> subprocess.Popen[str]:
    """`hilrig ARGS...` as a process whose stdout and stderr the test reads."""
    return subprocess.Popen(hilrig_argv(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def start_rig(nodes, *args: str, watched: bool = True) -> dict[str, subprocess.Popen[str]]:
    """Controller, emulator and conductor as separate processes, in real time, as `hilrig run` starts them.

    *args* go to each of them (a `--binding`). *watched*, as `hilrig run` does for a
    controller it started: a controller silent past 3 periods (30 ms, which a stall of
    these hosts can be) is held, not lost at once, so the run does not end before the test
    acts. Unwatched, the conductor applies the 3-period rule of an outside controller.
    """
    procs = {"controller": nodes("controller", *args), "plant": nodes("plant", "--mode", "realtime", *args)}
    watch = ["--controller-watched"] if watched else []
    procs["conductor"] = nodes("conductor", "--mode", "realtime", *args, *watch)
    return procs


def node_pid(role: str, out: Path) -> int:
    """The pid of `hilrig ROLE ... --out OUT`, started by a `hilrig run`."""
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            argv = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"hilrig" in argv and role.encode() in argv and str(out).encode() in argv:
            return int(d.name)
    raise AssertionError(f"no {role} node for {out}")


#: The example rig's own DBC (configs/bindings/).
RIG_DBC = BINDING_DIR / "rig_example.dbc"


def timer_binding(tmp_path):
    """rig_example with `trigger: timer`: the controller's own clock runs its steps."""
    binding = yaml.safe_load((BINDING_DIR / "rig_example.yaml").read_text())
    binding["trigger"] = "timer"
    binding["dbc"] = str(RIG_DBC)
    path = tmp_path / "timer.yaml"
    path.write_text(yaml.safe_dump(binding))
    return path
