"""Nothing arms a real bus by surprise: the probe, then the operator's consent, or a refusal (exit 2).

There is no CAN adapter here. The seam is the bus config's `real_rig: true`, which a UDP
bus bridged to a rig by a gateway sets: the rule treats that bus as real, and every test
below drives the whole real-bus branch through it, with real processes on a real
udp_loopback bus. How a SocketCAN link is told (vcan or not) is tested here on the links
this host has, and on vcan0 in the VM group.
"""

from __future__ import annotations

import json
import os
import pty
import select
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from helpers import PAPER, bus_kwargs, hilrig_argv, run_rig, short_scenario, start_standin

from hilrig.bus import BusConfig
from hilrig.errors import EXIT_CONFIG
from hilrig.protocol import DBC_PATH
from hilrig.rig.arming import ArmingRefused, Consent, Plan, authorize, bus_reach, link_kind
from hilrig.scenario import build_controller, load_scenario

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)


@pytest.fixture
def real_bus(udp_bus: Path, tmp_path: Path) -> Path:
    """The test's udp_loopback bus, declared to reach a real rig."""
    path = tmp_path / "real.yaml"
    path.write_text(yaml.safe_dump({**yaml.safe_load(udp_bus.read_text()), "real_rig": True}))
    return path


@pytest.fixture
def platform(udp_bus: Path):
    """An outside platform (tests/standins) streaming its sensor frames on the bus."""
    p = start_standin("outside_platform", bus_kwargs(udp_bus), str(DBC_PATH), "60")
    yield p
    p.kill()
    p.wait()


def test_virtual_buses_and_vcan_links_need_no_operator_and_everything_else_does():
    assert not bus_reach(BusConfig(interface="virtual", channel="x")).real
    assert not bus_reach(BusConfig(interface="udp_loopback", channel="239.74.163.9")).real
    assert not bus_reach(BusConfig(interface="udp_multicast", channel="239.74.163.9")).real
    assert bus_reach(BusConfig(interface="udp_loopback", channel="239.74.163.9", real_rig=True)).real
    assert bus_reach(BusConfig(interface="pcan", channel="PCAN_USBBUS1")).real
    assert bus_reach(BusConfig(interface="slcan", channel="/dev/ttyACM0")).real
    sc = BusConfig(interface="socketcan", channel="can0")
    assert not bus_reach(sc, kind_of=lambda ch: "vcan").real  # the kind as `ip -details` gives it
    assert bus_reach(sc, kind_of=lambda ch: "can").real
    assert bus_reach(sc, kind_of=lambda ch: "vxcan").real  # how a container is handed a real bus
    assert bus_reach(sc, kind_of=lambda ch: None).real  # cannot be told: real


def test_a_link_is_told_by_its_kernel_kind_and_a_link_with_none_or_none_at_all_is_real():
    # Real links of this host: lo has no rtnetlink kind, and a missing link has no kind either.
    assert link_kind("lo") is None
    assert link_kind("hilrig-no-such-link") is None
    assert bus_reach(BusConfig(interface="socketcan", channel="lo")).real
    assert "not vcan" in bus_reach(BusConfig(interface="socketcan", channel="hilrig-no-such-link")).why


def test_ip_output_not_as_iproute2_writes_it_cannot_tell_a_link(tmp_path, monkeypatch):
    # A fake `ip` first on PATH: the link's kind cannot be read, so the bus is real.
    for i, out in enumerate(['{"linkinfo": 1}', '[{"linkinfo": null}]', "[]", "not json"]):
        d = tmp_path / str(i)
        d.mkdir()
        (d / "ip").write_text(f"#!/bin/sh\necho '{out}'\n")
        (d / "ip").chmod(0o755)
        monkeypatch.setenv("PATH", f"{d}:{os.environ['PATH']}")
        assert link_kind("can0") is None, out
        assert bus_reach(BusConfig(interface="socketcan", channel="can0")).real


def test_a_dry_run_on_a_real_bus_needs_no_probe_and_no_consent(real_bus):
    # No platform is on the bus: a probe would fail, so this passes only if none is run.
    sc = load_scenario(PAPER)
    cfg = BusConfig.model_validate(yaml.safe_load(real_bus.read_text()))
    plan = Plan.of(sc, cfg, None, None, build_controller(sc), plant="external", dry_run=True)
    assert authorize(plan, Consent()).real
    with pytest.raises(ArmingRefused, match="--yes"):
        authorize(Plan.of(sc, cfg, None, None, build_controller(sc), plant="external"), Consent())


def test_the_emulator_is_refused_on_a_real_bus_before_any_node_starts(real_bus, tmp_path):
    out = tmp_path / "run"
    r = run_rig(PAPER, "realtime", real_bus, out, timeout=120)
    assert r.returncode == EXIT_CONFIG, r.stdout + r.stderr
    assert "--emulator-on-real-bus" in r.stderr and "Traceback" not in r.stderr
    assert not (out / "frames.log").exists()
    r = subprocess.run(
        hilrig_argv("plant", str(PAPER), "--mode", "realtime", "--bus", str(real_bus), "--out", str(tmp_path / "p")),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == EXIT_CONFIG and "--emulator-on-real-bus" in r.stderr, r.stderr


def test_without_a_terminal_or_yes_a_real_bus_is_refused_before_anything_is_heard_or_sent(real_bus, tmp_path):
    out = tmp_path / "run"
    r = run_rig(PAPER, "realtime", real_bus, out, "--plant", "external", timeout=120)
    assert r.returncode == EXIT_CONFIG, r.stdout + r.stderr
    assert "repeat with --yes" in r.stderr and "terminal" in r.stderr
    assert not (out / "frames.log").exists() and not (out / "conductor.json").exists()
    # The conductor on its own arms whatever is on the bus: the same gate.
    r = subprocess.run(
        hilrig_argv("conductor", str(PAPER), "--mode", "realtime", "--bus", str(real_bus), "--out", str(out)),
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
    )
    assert r.returncode == EXIT_CONFIG and "repeat with --yes" in r.stderr, r.stderr


def test_a_refused_run_keeps_the_last_runs_results(real_bus, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.json").write_text('{"verdict": "pass"}')
    r = run_rig(PAPER, "realtime", real_bus, out, "--plant", "external", timeout=120)
    assert r.returncode == EXIT_CONFIG and (out / "metrics.json").read_text() == '{"verdict": "pass"}'


def test_arming_by_hand_without_the_probe_is_refused_on_a_real_bus(real_bus):
    r = subprocess.run(
        hilrig_argv("arm", "--bus", str(real_bus), "--yes", "--no-probe"),
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
    )
    assert r.returncode == EXIT_CONFIG and "--no-probe" in r.stderr and "hilrig arm --disarm" in r.stderr, r.stderr


def test_yes_still_needs_the_probe_to_pass(real_bus, tmp_path):
    r = run_rig(PAPER, "realtime", real_bus, tmp_path / "run", "--plant", "external", "--yes", timeout=120)
    assert r.returncode == EXIT_CONFIG, r.stdout + r.stderr
    assert "the probe of the bus failed: sensor frames: 0 Sensor frames" in r.stderr


def test_a_bench_emulator_is_refused_where_a_platform_already_streams(real_bus, platform, tmp_path):
    r = run_rig(PAPER, "realtime", real_bus, tmp_path / "run", "--emulator-on-real-bus", "--yes", timeout=120)
    assert r.returncode == EXIT_CONFIG, r.stdout + r.stderr
    assert "no platform: " in r.stderr and "Sensor frames" in r.stderr and "--plant external" in r.stderr


def at_a_terminal(argv: list[str], answer: str, timeout: float = 180.0) -> tuple[int, str]:
    """Run *argv* with a terminal as stdin and stderr; answer the arming prompt with *answer*."""
    main, side = pty.openpty()
    p = subprocess.Popen(argv, stdin=side, stderr=side, stdout=subprocess.PIPE, text=True)
    os.close(side)
    said, answered, end = b"", False, time.monotonic() + timeout
    while time.monotonic() < end:
        ready, _, _ = select.select([main], [], [], 1.0)
        if not ready:
            if p.poll() is not None:
                break
            continue
        try:
            chunk = os.read(main, 4096)
        except OSError:  # the process closed the terminal: it has ended
            break
        said += chunk
        if not answered and b"to stop: " in said:
            os.write(main, answer.encode() + b"\n")
            answered = True
    os.close(main)
    code = p.wait(timeout=timeout)
    assert p.stdout is not None
    p.stdout.close()
    return code, said.decode(errors="replace")


def test_at_a_terminal_the_operator_is_shown_the_bus_binding_and_limits_and_a_no_refuses(real_bus, platform, tmp_path):
    out = tmp_path / "run"
    argv = hilrig_argv(
        "run", str(PAPER), "--mode", "realtime", "--bus", str(real_bus), "--out", str(out), "--plant", "external"
    )
    code, said = at_a_terminal([*argv, "--quiet"], "no")
    assert code == EXIT_CONFIG, said
    assert "about to ARM: udp_loopback 239.74.163.9: its config says real_rig: true" in said
    assert "binding: hilrig's own DBC (hilrig.dbc)" in said
    assert "controller: enhanced_mfac: servo command [0, 20] deg, rate bound 0.2 deg a step (20 deg/s)" in said
    assert "the operator answered 'no'" in said
    assert not (out / "conductor.json").exists()  # no conductor ever started: nothing was armed


def test_at_a_terminal_arm_lets_the_run_drive_the_platform(real_bus, platform, tmp_path):
    sc = short_scenario(tmp_path, acceptance={"max_rmse_after_10s_deg": None}, timing={"max_deadline_misses": 10**6})
    out = tmp_path / "run"
    argv = hilrig_argv(
        "run", str(sc), "--mode", "realtime", "--bus", str(real_bus), "--out", str(out), "--plant", "external"
    )
    code, said = at_a_terminal([*argv, "--quiet", "--duration", "3"], "arm")
    assert code == 0, said
    m = json.loads((out / "metrics.json").read_text())
    assert m["roles"] == {"plant": "external", "controller": "internal"} and m["timing"]["cycles"] == 300
    ctl = json.loads((out / "controller.json").read_text())
    assert [e["state"] for e in ctl["arming"]][:1] == ["armed"]
