"""Helpers for tests that run hilrig as real processes on real buses."""

from __future__ import annotations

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


def run_hilrig(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(hilrig_argv(*args), capture_output=True, text=True, timeout=timeout)


def run_rig(
    scenario: Path, mode: str, bus: Path, out: Path, *extra: str, timeout: float = 300
) -> subprocess.CompletedProcess[str]:
    """`hilrig run` of *scenario* on *bus* into *out*, quietly; *extra* are further options."""
    argv = ["run", str(scenario), "--mode", mode, "--bus", str(bus), "--out", str(out), "--quiet", *extra]
    return run_hilrig(*argv, timeout=timeout)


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
