"""Nothing of hilrig's listens beyond this host unless asked to: the viewers, the Dask dashboard, udp_loopback."""

from __future__ import annotations

import socket
import subprocess
import sys

import can
import pytest
from can.interfaces.udp_multicast.utils import pack_message

import hilrig.observe.recorder as recorder
from hilrig.observe.viewer import ViewerSpec
from hilrig.udp_loopback import UdpLoopbackBus


def _lan_address() -> str | None:
    """This host's IPv4 address on its first interface that is not loopback, if it has one."""
    out = subprocess.run(["ip", "-4", "-o", "addr"], capture_output=True, text=True).stdout
    for line in out.splitlines():
        fields = line.split()
        if fields[1] != "lo":
            return fields[3].split("/")[0]
    return None


def test_the_native_viewer_is_started_on_loopback(tmp_path, monkeypatch):
    """There is no display here, so the viewer cannot run: the command line it is started with is what is checked."""
    started: list[list[str]] = []

    class NoViewer:  # stands in for the process a display would show
        def __init__(self, cmd: list[str], **kw: object) -> None:
            started.append(cmd)

    monkeypatch.setattr(recorder.subprocess, "Popen", NoViewer)
    rec = recorder.Recorder(tmp_path / "r.rrd", ViewerSpec(kind="spawn", grpc_port=29876))
    rec.close()
    (cmd,) = started
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1" and cmd[cmd.index("--port") + 1] == "29876", cmd
    assert "--serve-web" not in cmd, "the native viewer, not a web server"
    web = recorder.viewer_command("web", 29877, 29090)
    assert web[web.index("--bind") + 1] == "127.0.0.1" and "--serve-web" in web


def test_the_dask_dashboard_listens_on_loopback_only():
    """A real LocalCluster, started as hilrig's campaign runner starts it, and `ss` reading its sockets."""
    probe = (
        "from hilrig.campaign.runner import DASHBOARD; from dask.distributed import LocalCluster;"
        " c = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=DASHBOARD);"
        " print(c.dashboard_link, flush=True); import sys; sys.stdin.readline(); c.close()"
    )
    p = subprocess.Popen([sys.executable, "-c", probe], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout is not None
        link = p.stdout.readline().strip()
        port = link.split(":")[-1].split("/")[0]
        listening = subprocess.run(["ss", "-ltnH"], capture_output=True, text=True, check=True).stdout
        local = [line.split()[3] for line in listening.splitlines() if line.split()[3].endswith(f":{port}")]
        assert local and all(a.startswith("127.0.0.1:") for a in local), (link, local)
    finally:
        p.communicate("\n", timeout=60)


@pytest.mark.skipif(not sys.platform.startswith("linux") or _lan_address() is None, reason="needs a LAN interface")
def test_udp_loopback_hears_nothing_from_the_lan_while_another_program_joined_the_group_there():
    lan = _lan_address()
    assert lan is not None
    group = "239.74.163.77"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        port = s.getsockname()[1]
    rig = UdpLoopbackBus(channel=group, port=port)
    # Another program's stock multicast socket, joined on the LAN interface (as udp_multicast is).
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    other.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    other.bind((group, port))
    other.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, socket.inet_aton(group) + socket.inet_aton(lan))
    other.settimeout(5.0)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(lan))
        sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        sender.bind((lan, 0))
        frame = pack_message(can.Message(arbitration_id=0x100, data=b"from lan", is_extended_id=False))
        sender.sendto(frame, (group, port))
        data, src = other.recvfrom(256)
        assert data == frame and src[0] == lan, "the frame came in on the LAN"
        assert rig.recv(0.5) is None, "the rig's socket heard a frame from the LAN"
    finally:
        sender.close()
        other.close()
        rig.shutdown()
