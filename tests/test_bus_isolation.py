"""The default bus stays on this host, and every `hilrig run` without --bus gets a bus of its own."""

from __future__ import annotations

import json
import socket
import subprocess

import can
import pytest
from can.interfaces.udp_multicast.utils import pack_message
from helpers import PAPER, run_hilrig

from hilrig.bus import BusConfig, free_udp_port, loopback_bus, open_bus, pick_bus

GROUP = "239.74.163.9"


def lan_addresses() -> list[str]:
    """This host's IPv4 addresses other than loopback (eth0 here)."""
    out = subprocess.run(["ip", "-4", "-o", "addr"], capture_output=True, text=True, check=False).stdout
    return [line.split()[3].split("/")[0] for line in out.splitlines() if " lo " not in line]


def datagram(arbitration_id: int) -> bytes:
    """A CAN frame as python-can's udp_multicast packs it: what a host on the LAN could send."""
    return pack_message(can.Message(arbitration_id=arbitration_id, data=bytes(8), is_extended_id=False))


def inject_from(address: str, port: int, frame_id: int) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(address))
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        s.sendto(datagram(frame_id), (GROUP, port))
        s.sendto(datagram(frame_id + 1), (address, port))  # and straight to the address, unicast


def received_ids(bus: can.BusABC, timeout: float = 0.5) -> set[int]:
    seen = set()
    while (msg := bus.recv(timeout)) is not None:
        seen.add(msg.arbitration_id)
    return seen


@pytest.mark.skipif(not lan_addresses(), reason="this host has no address but loopback")
def test_a_frame_sent_from_a_lan_address_does_not_reach_the_default_bus():
    port = free_udp_port()
    lan = lan_addresses()[0]
    with open_bus(BusConfig(interface="udp_loopback", channel=GROUP, options={"port": port})) as bus:
        inject_from(lan, port, 0x110)
        inject_from("127.0.0.1", port, 0x120)  # the control: a local sender is heard
        assert received_ids(bus) == {0x120}, "a datagram from the network reached the rig"


@pytest.mark.skipif(not lan_addresses(), reason="this host has no address but loopback")
def test_the_stock_udp_multicast_bus_does_hear_the_lan_which_is_why_it_is_not_the_default():
    port = free_udp_port()
    with can.Bus(interface="udp_multicast", channel=GROUP, port=port) as bus:
        inject_from(lan_addresses()[0], port, 0x110)
        assert 0x110 in received_ids(bus)


def test_loopback_frames_are_sent_with_ttl_0_through_loopback():
    with open_bus(loopback_bus(free_udp_port())) as bus:
        sock = bus._multicast._socket  # type: ignore[attr-defined]
        assert sock.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL) == 0
        assert socket.inet_ntoa(sock.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, 4)) == "127.0.0.1"
        assert sock.getsockname()[0] == "239.74.163.2", "bound to the group: no unicast datagram reaches it"


def test_loopback_interoperates_with_udp_multicast_processes_on_the_same_host():
    port = free_udp_port()
    with (
        can.Bus(interface="udp_loopback", channel=GROUP, port=port) as a,
        can.Bus(interface="udp_loopback", channel=GROUP, port=port) as b,
    ):
        a.send(can.Message(arbitration_id=0x101, data=b"12345678", is_extended_id=False))
        msg = b.recv(2.0)
        assert msg is not None and msg.arbitration_id == 0x101 and bytes(msg.data) == b"12345678"


def test_two_runs_without_bus_get_buses_of_their_own():
    a, b = pick_bus(isolated=True), pick_bus(isolated=True)
    if a.config.interface != "udp_loopback":
        pytest.skip("this host has vcan0 up: runs share it, as a real bus is shared")
    assert a.config.options["port"] != b.config.options["port"]
    assert "of its own" in a.reason


def test_a_lan_spanning_bus_config_is_used_with_a_warning(tmp_path):
    bus = tmp_path / "lan.yaml"
    bus.write_text(json.dumps({"interface": "udp_multicast", "channel": GROUP, "options": {"port": free_udp_port()}}))
    r = run_hilrig(
        "run",
        str(PAPER),
        "--bus",
        str(bus),
        "--duration",
        "0.5",
        "--out",
        str(tmp_path / "run"),
        "--quiet",
        "--no-monitor",
        timeout=120,
    )
    assert "warning: udp_multicast" in r.stderr and "local network" in r.stderr
    assert r.returncode in (0, 1), r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["bus"]["interface"] == "udp_multicast" and m["timing"]["cycles"] == 50
