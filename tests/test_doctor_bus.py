"""hilrig doctor --bus: a real adapter looked at before the rig runs on it, each failure with its fix.

The buses here are real python-can buses between processes (udp_loopback); the adapters
that cannot exist on these machines (PEAK's, SocketCAN's can0) fail to open for real, as
they would on a PC without their driver.
"""

from __future__ import annotations

import contextlib
import errno
import subprocess

import can
import pytest
import yaml
from helpers import hilrig_argv, run_hilrig, wait_for_frame

from hilrig.bus import BusConfig, has_socketcan, open_bus, open_failure_hint

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)


def doctor(bus, seconds: str = "1") -> subprocess.CompletedProcess[str]:
    return run_hilrig("doctor", "--bus", str(bus), "--seconds", seconds, timeout=60)


def marks(out: str) -> dict[str, bool]:
    found = {}
    for line in out.splitlines():
        if line.startswith(("  ok ", "  -- ")):
            found[line[5:].split("  ")[0].strip()] = line.startswith("  ok ")
    return found


def test_a_bus_with_a_platform_streaming_shows_its_frames_by_id(udp_bus, nodes):
    nodes("plant", "--mode", "realtime")
    wait_for_frame(udp_bus, "Sensor", count=5)
    r = doctor(udp_bus)
    assert r.returncode == 0, r.stdout + r.stderr
    assert marks(r.stdout) == {"adapter": True, "adapter state": True, "traffic": True}, r.stdout
    assert "sending nothing" in r.stdout and "UdpLoopbackBus" in r.stdout
    # The emulator's Sensor frames (0x100), 100 a second; the host may stretch them a little.
    traffic = next(line for line in r.stdout.splitlines() if "traffic" in line)
    rate = float(traffic.split("0x100 ")[1].split("/s")[0])
    assert 60 <= rate <= 110, traffic


def test_a_silent_bus_is_reported_with_what_to_check(udp_bus):
    r = doctor(udp_bus)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert marks(r.stdout) == {"adapter": True, "adapter state": True, "traffic": False}, r.stdout
    assert "nothing heard in 1 s" in r.stdout and "Check the bitrate (500000 bit/s" in r.stdout


def test_error_frames_are_reported_as_a_wiring_or_bitrate_fault(udp_bus):
    p = subprocess.Popen(
        hilrig_argv("doctor", "--bus", str(udp_bus), "--seconds", "1"), stdout=subprocess.PIPE, text=True
    )
    with open_bus(BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))) as bus:
        # Error frames for as long as the doctor listens, as an adapter reports a bus at the wrong bitrate.
        while p.poll() is None:
            bus.send(can.Message(arbitration_id=0, is_error_frame=True, data=bytes(8), is_extended_id=False))
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=0.05)
    out = p.stdout.read() if p.stdout else ""
    assert p.returncode == 1, out
    assert marks(out)["adapter state"] is False
    assert "check termination, bitrate and wiring" in out and "500000 bit/s (this config's)" in out


def test_an_adapter_whose_driver_is_missing_gets_the_driver_to_install(tmp_path):
    # python-can's pcan interface, on a machine without PEAK's library: it fails for real.
    bus = tmp_path / "pcan.yaml"
    bus.write_text(yaml.safe_dump({"interface": "pcan", "channel": "PCAN_USBBUS1", "bitrate": 500000}))
    r = doctor(bus)
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert marks(r.stdout) == {"adapter": False}
    assert "pcan PCAN_USBBUS1 did not open" in r.stdout and "PCAN-Basic" in r.stdout


@pytest.mark.skipif(has_socketcan(), reason="this kernel has SocketCAN: can0 would be looked for, not refused")
def test_socketcan_on_a_kernel_without_it_says_so(tmp_path):
    bus = tmp_path / "can0.yaml"
    bus.write_text(yaml.safe_dump({"interface": "socketcan", "channel": "can0"}))
    r = doctor(bus)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "This kernel has no SocketCAN" in r.stdout


def test_a_bad_bus_file_is_a_config_error_naming_the_key(tmp_path):
    bus = tmp_path / "bad.yaml"
    bus.write_text(yaml.safe_dump({"interface": "socketcan", "chanel": "can0"}))
    r = doctor(bus)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "chanel" in r.stderr


# What the OS says when a real adapter will not open cannot be made to happen here (no
# can0, no serial adapter): these give open_failure_hint the errors the kernel would raise.
@pytest.mark.parametrize(
    ("interface", "channel", "error", "fix"),
    [
        ("socketcan", "can0", OSError(errno.ENODEV, "No such device"), "sudo ip link set can0 up type can bitrate"),
        ("socketcan", "vcan1", OSError(errno.ENODEV, "No such device"), "hilrig vcan --channel vcan1"),
        ("slcan", "/dev/ttyACM0", PermissionError(errno.EACCES, "Permission denied"), "dialout"),
    ],
)
def test_an_adapter_that_will_not_open_gets_the_fix_for_what_the_os_said(interface, channel, error, fix):
    assert fix in open_failure_hint(BusConfig(interface=interface, channel=channel), error)
