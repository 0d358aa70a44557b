"""Helpers for tests that run hilrig as real processes on real buses."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import yaml

from hilrig.paths import CONFIG_DIR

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
    and the run says its tracking is inconclusive (hilrig.run.attribution.host_latch): then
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
    """Every fault check of a real-time run passed, and no other check failed but the deadline's.

    The deadline verdict on a host that stalls is the real-time issue's to judge (its misses
    attributed, a host stall inconclusive); here the faults' detection and reaction are judged.
    """
    faults = [c for c in m["checks"] if c["name"].startswith("fault_")]
    assert len(faults) == len(m["faults"]) > 0, m["checks"]
    assert all(c["passed"] for c in faults), [c["detail"] for c in faults if not c["passed"]]
    others = [c["name"] for c in m["checks"] if c["verdict"] == "fail" and not c["name"].startswith("fault_")]
    assert set(others) <= {"deadline_misses"}, [c for c in m["checks"] if c["name"] in others]
    assert m["conductor"]["outcome"] == "completed", m["conductor"]
