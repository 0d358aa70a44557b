"""hilrig probe: a listen-only check of a bus before arming, against real nodes on a real bus."""

from __future__ import annotations

import contextlib
import re
import subprocess

import can
import yaml
from helpers import hilrig_argv
from test_rig_processes import nodes, wait_for_frame  # noqa: F401 - nodes is a fixture

from hilrig.bus import BusConfig, open_bus
from hilrig.nodes.common import HeartbeatState
from hilrig.protocol import Codec


def probe(udp_bus, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        hilrig_argv("probe", "paper_fig4", "--bus", str(udp_bus), "--seconds", "1.5", *extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def findings(out: str) -> dict[str, bool]:
    marks = {}
    for line in out.splitlines():
        line = line.strip()
        if line.startswith(("[ok]", "[NO]")):
            marks[line[5:].split("  ")[0].strip()] = line.startswith("[ok]")
    return marks


def test_a_streaming_platform_with_no_controller_may_be_armed_on(tmp_path, udp_bus, nodes):  # noqa: F811
    nodes("plant", "--mode", "realtime")
    wait_for_frame(udp_bus, "Sensor", count=5)
    p = probe(udp_bus)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, out + err
    assert findings(out) == dict.fromkeys(
        ["sensor frames", "sensor values", "servo free", "bus load", "adapter state"], True
    ), out
    period = float(re.search(r"median period ([\d.]+) ms", out).group(1))
    assert abs(period - 10.0) <= 1.0, out


def test_a_bus_where_another_controller_commands_the_servo_is_refused(tmp_path, udp_bus):
    out_dir = tmp_path / "run"
    run = subprocess.Popen(
        hilrig_argv(
            "run",
            "paper_fig4",
            "--mode",
            "realtime",
            "--duration",
            "6",
            "--bus",
            str(udp_bus),
            "--out",
            str(out_dir),
            "--quiet",
            "--no-monitor",
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for_frame(udp_bus, "ServoCommand", count=10)
        p = probe(udp_bus)
        out, err = p.communicate(timeout=60)
    finally:
        run.terminate()  # the supervisor stops its nodes on SIGTERM
        run.communicate(timeout=60)
    assert p.returncode == 1, out + err
    marks = findings(out)
    assert marks["servo free"] is False and marks["sensor frames"] is True, out
    assert "another controller is commanding the servo" in out


def test_an_empty_bus_and_error_frames_are_named_with_their_fix(udp_bus):
    p = probe(udp_bus)
    with open_bus(BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))) as bus:
        # Error frames for as long as the probe listens: a bus with a fault on it.
        while p.poll() is None:
            bus.send(can.Message(arbitration_id=0, is_error_frame=True, data=bytes(8), is_extended_id=False))
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=0.1)
    out = p.stdout.read()
    assert p.returncode == 1
    marks = findings(out)
    assert marks["sensor frames"] is False and "is the platform powered" in out
    assert marks["adapter state"] is False and "check termination" in out, out


def test_hilrig_arm_probes_first_and_arms_only_a_bus_that_is_as_expected(tmp_path, udp_bus, nodes):  # noqa: F811
    arm = hilrig_argv("arm", "--bus", str(udp_bus), "--yes")
    refused = subprocess.run(arm, capture_output=True, text=True, timeout=60)
    assert refused.returncode != 0 and "not arming: the probe of the bus failed: sensor frames" in refused.stderr
    assert "Traceback" not in refused.stderr
    nodes("controller")
    nodes("plant", "--mode", "realtime")
    wait_for_frame(udp_bus, "Sensor", count=5)
    armed = subprocess.run(arm, capture_output=True, text=True, timeout=60)
    assert armed.returncode == 0, armed.stderr
    # Armed by the operator: the controller's heartbeat says OPERATIONAL (it commands once a
    # conductor sends it a reference; none runs here).
    codec = Codec()
    hb = codec.frame_id("ControllerHeartbeat")
    states = []
    with open_bus(BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))) as bus:
        while HeartbeatState.OPERATIONAL not in states:
            assert len(states) < 30, f"not armed after 3 s of heartbeats: {states}"
            msg = bus.recv(5.0)
            assert msg is not None, f"no heartbeat after arming: {states}"
            if msg.arbitration_id == hb:
                states.append(int(codec.decode(msg, check_sequence=False)["State"]))
