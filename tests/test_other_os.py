"""The controller, the probe and the doctor off Linux: what Linux alone has is skipped, with a note.

Windows and macOS cannot exist on these machines. What they lack that hilrig uses is
taken away here instead: CPU affinity (os.sched_setaffinity, Linux only), os.nice (not on
Windows) and SIGUSR1/SIGUSR2 (not on Windows). The unit tests take them off the modules;
the process test runs a real controller in a Python with them deleted before hilrig is
imported, against a real emulator and conductor on a real bus.
"""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys

import pytest
from helpers import PAPER, hilrig_argv, run_hilrig

from hilrig.nodes.common import NOT_LINUX, background_setup, peer_died_signals, realtime_setup
from hilrig.verdict.reports import ControllerReport, Outcome

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

#: A Python without what Linux alone has, then `hilrig` with the arguments given.
NOT_LINUX_PYTHON = """
import os, signal, sys
for mod, name in ((os, "sched_setaffinity"), (os, "sched_getaffinity"), (os, "nice"),
                  (signal, "SIGUSR1"), (signal, "SIGUSR2")):
    if hasattr(mod, name):
        delattr(mod, name)
from hilrig.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_without_cpu_affinity_the_real_time_setup_says_what_it_skipped(monkeypatch):
    monkeypatch.delattr(os, "sched_setaffinity", raising=False)
    try:
        got = realtime_setup(cpu=1)
    finally:
        gc.unfreeze()
        gc.enable()
    assert got == f"SCHED_OTHER, gc off; {NOT_LINUX}"


def test_without_nice_a_listener_starts_at_normal_priority(monkeypatch):
    monkeypatch.delattr(os, "nice", raising=False)
    background_setup()  # raised AttributeError before: os.nice is not on Windows


def test_without_sigusr_the_conductor_is_told_of_no_death_and_waits_out_the_silence(monkeypatch):
    assert set(peer_died_signals()) == {"plant", "controller"}  # Linux, here
    monkeypatch.delattr(signal, "SIGUSR1")
    monkeypatch.delattr(signal, "SIGUSR2")
    assert peer_died_signals() == {}


def test_a_controller_without_linuxs_controls_runs_a_lockstep_rig_to_its_end(tmp_path, udp_bus):
    sc, bus = str(PAPER), str(udp_bus)
    controller = subprocess.Popen(
        [sys.executable, "-c", NOT_LINUX_PYTHON, "controller", sc, "--bus", bus, "--out", str(tmp_path / "ctl")],
        stdout=subprocess.PIPE,
        text=True,
    )
    plant = subprocess.Popen(
        hilrig_argv("plant", sc, "--mode", "lockstep", "--bus", bus, "--out", str(tmp_path / "plant")),
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        for p in (controller, plant):
            assert p.stdout is not None and p.stdout.readline().startswith("READY")
        r = run_hilrig(
            "conductor", sc, "--mode", "lockstep", "--duration", "2", "--bus", bus, "--out", str(tmp_path), timeout=120
        )
        assert r.returncode == 0, r.stdout + r.stderr
        assert controller.wait(timeout=30) == 0
    finally:
        for p in (controller, plant):
            if p.poll() is None:
                p.kill()
            p.wait()
    rep = ControllerReport.read(tmp_path / "ctl" / "controller.json")
    assert rep.outcome is Outcome.COMPLETED and rep.commands >= 200  # 2 s at 100 Hz


@pytest.mark.parametrize("tool", ["doctor", "probe"])
def test_the_probe_and_the_doctor_run_without_linuxs_controls(udp_bus, tool):
    args = ["doctor", "--bus", str(udp_bus), "--seconds", "0.5"]
    if tool == "probe":
        args = ["probe", "paper_fig4", "--bus", str(udp_bus), "--seconds", "0.5"]
    r = subprocess.run([sys.executable, "-c", NOT_LINUX_PYTHON, *args], capture_output=True, text=True, timeout=60)
    # A silent bus: each says so and exits 1, with no traceback for what this OS lacks.
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert ("nothing heard" if tool == "doctor" else "do not arm") in r.stdout
