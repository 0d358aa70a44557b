"""Fixtures shared by the test modules."""

import subprocess
from pathlib import Path

import pytest
from helpers import PAPER, run_rig, start, udp_bus_config


@pytest.fixture
def udp_bus(tmp_path: Path) -> Path:
    return udp_bus_config(tmp_path)


@pytest.fixture
def processes():
    """Starts `hilrig ARGS...` processes (helpers.start); kills what is left at the end, pass or fail."""
    procs: list[subprocess.Popen[str]] = []

    def launch(args: list[str]) -> subprocess.Popen[str]:
        p = start(args)
        procs.append(p)
        return p

    yield launch
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait()


@pytest.fixture
def nodes(tmp_path, udp_bus, processes):
    """Starts `hilrig ROLE PAPER --bus ...` processes once each says READY; kills what is left at the end."""

    def launch(role: str, *extra: str) -> subprocess.Popen[str]:
        p = processes([role, str(PAPER), "--bus", str(udp_bus), "--out", str(tmp_path / role), *extra])
        assert p.stdout is not None and p.stdout.readline().strip() == f"READY {role}"
        return p

    return launch


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    """A 12 s lockstep run of the paper scenario, once per module, its directory."""
    d = tmp_path_factory.mktemp("recorded")
    bus = udp_bus_config(d)
    r = run_rig(PAPER, "lockstep", bus, d / "run", "--duration", "12", "--viewer", "none")
    assert r.returncode == 0, r.stdout + r.stderr
    return d / "run"
