"""hilrig probe: a listen-only check of a bus before arming, against real nodes on a real bus."""

from __future__ import annotations

import contextlib
import re
import subprocess
from pathlib import Path

import can
import pytest
import yaml
from helpers import PAPER, hilrig_argv, start, wait_for_frame

from hilrig.bus import BusConfig, open_bus
from hilrig.nodes.common import HeartbeatState
from hilrig.paths import CONFIG_DIR
from hilrig.protocol import Codec
from hilrig.protocol.binding import BINDING_DIR, frame_key, load_binding

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)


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


def test_a_streaming_platform_with_no_controller_may_be_armed_on(tmp_path, udp_bus, nodes):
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


def test_hilrig_arm_probes_first_and_arms_only_a_bus_that_is_as_expected(tmp_path, udp_bus, nodes):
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


@pytest.fixture
def rig_platform(tmp_path, udp_bus):
    """The emulator playing the example rig in its own frames (29-bit, radians, no step numbers)."""
    procs: list[subprocess.Popen[str]] = []

    def launch(scenario: Path = PAPER, binding: Path | str = "rig_example") -> None:
        argv = ["plant", str(scenario), "--mode", "realtime", "--bus", str(udp_bus), "--binding", str(binding)]
        p = start([*argv, "--out", str(tmp_path / "plant")])
        procs.append(p)
        assert p.stdout is not None and p.stdout.readline().strip() == "READY plant", p.stderr
        wait_for_key(udp_bus, frame_key(load_binding(binding).stream))

    yield launch
    for p in procs:
        p.kill()
        p.wait()


def wait_for_key(udp_bus: Path, key: tuple[int, bool], count: int = 5, timeout: float = 30.0) -> None:
    """Until *count* frames of (ID, 29-bit) *key* have passed on the test's bus."""
    seen = 0
    with open_bus(BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))) as bus:
        while seen < count:
            msg = bus.recv(timeout)
            assert msg is not None, f"no frame 0x{key[0]:X} within {timeout} s"
            seen += (msg.arbitration_id, msg.is_extended_id) == key


def test_a_rig_speaking_its_own_dbc_is_probed_through_its_binding(udp_bus, rig_platform):
    rig_platform()
    p = probe(udp_bus, "--binding", "rig_example")
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, out + err
    assert all(findings(out).values()), out
    assert "YawAngleMsg frames, median period" in out and "YawRateMsg frames, median period" in out
    assert "no ServoCmd frames" in out
    # Probed as if it spoke hilrig's DBC, the same bus has no sensor frames at all.
    p = probe(udp_bus)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 1 and findings(out)["sensor frames"] is False, out
    assert "0 Sensor frames" in out and "the binding's IDs" in out


def test_a_rig_message_slower_than_its_binding_says_is_refused(tmp_path, udp_bus, rig_platform):
    # The rig sends its gyro every 20 ms; the binding the controller would arm with says 10.
    slow = tmp_path / "slow"
    slow.mkdir()
    binding = yaml.safe_load((BINDING_DIR / "rig_example.yaml").read_text())
    binding["messages"]["YawRateMsg"]["period_s"] = 0.02
    binding["dbc"] = str(BINDING_DIR / "rig_example.dbc")
    (slow / "rig.yaml").write_text(yaml.safe_dump(binding))
    rig_platform(binding=slow / "rig.yaml")
    p = probe(udp_bus, "--binding", "rig_example")
    out, err = p.communicate(timeout=60)
    assert p.returncode == 1, out + err
    assert findings(out)["sensor frames"] is False
    assert "YawRateMsg does not come at its period in the binding (10 ms)" in out, out


def test_a_rig_reporting_an_implausible_angle_is_refused(tmp_path, udp_bus, rig_platform):
    # An encoder 150 deg off (the platform itself rests near 5 deg at trim): about 155 deg,
    # 2.7 rad on the wire, past a guard of 120 deg once converted, in every frame.
    data = yaml.safe_load(PAPER.read_text())
    data["sensors"] = {"encoder": {"bias": 150.0}}
    data["failsafe"] = {**data.get("failsafe", {}), "max_abs_angle_deg": 120.0}
    data["controller"] = str(CONFIG_DIR / "controllers" / f"{data['controller']}.yaml")
    sc = tmp_path / "far.yaml"
    sc.write_text(yaml.safe_dump(data))
    rig_platform(scenario=sc)
    p = subprocess.run(
        hilrig_argv("probe", str(sc), "--bus", str(udp_bus), "--seconds", "1.5", "--binding", "rig_example"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 1, p.stdout + p.stderr
    assert findings(p.stdout)["sensor values"] is False
    m = re.search(r"implausible \(first: yaw_angle ([\d.]+) deg in YawAngleMsg\)", p.stdout)
    assert m is not None and 140.0 < float(m.group(1)) < 170.0, p.stdout  # converted from rad, judged in deg


def test_a_rig_bus_where_another_controller_commands_its_servo_is_refused(tmp_path, udp_bus):
    argv = ["run", "paper_fig4", "--mode", "realtime", "--duration", "6", "--bus", str(udp_bus)]
    run = start([*argv, "--binding", "rig_example", "--out", str(tmp_path / "run"), "--quiet", "--no-monitor"])
    try:
        wait_for_key(udp_bus, frame_key(load_binding("rig_example").servo_command.message), count=10)
        p = probe(udp_bus, "--binding", "rig_example")
        out, err = p.communicate(timeout=60)
    finally:
        run.terminate()
        run.communicate(timeout=60)
    assert p.returncode == 1, out + err
    assert findings(out)["servo free"] is False and "ServoCmd frames from another node" in out, out
