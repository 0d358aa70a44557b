"""Bringing up a SocketCAN virtual CAN interface on a host that can have one."""

from __future__ import annotations

import os
import shutil
import subprocess

from hilrig.bus import has_socketcan, interface_up
from hilrig.errors import HilrigError


class VcanError(HilrigError):
    """vcan cannot be brought up here; the message names what is missing."""


def _run(argv: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, capture_output=True, text=True, check=False)


def ensure_vcan(channel: str = "vcan0") -> str:
    """Load vcan, create *channel* and raise it. Idempotent. Returns what was done."""
    if interface_up(channel):
        return f"{channel} is already up"
    if not has_socketcan():
        raise VcanError(
            "this kernel has no SocketCAN (socket(AF_CAN) fails): vcan cannot exist here."
            " Run the command inside a VM with tools/vm-run, or use a udp_multicast bus"
        )
    root = os.geteuid() == 0
    done = []
    if not os.path.exists("/sys/module/vcan"):
        if shutil.which("modprobe") is None:
            raise VcanError("modprobe not found: install kmod (apt-get install kmod)")
        r = _run(["modprobe", "vcan"])
        if r.returncode != 0:
            if not root:
                raise VcanError(f"modprobe vcan needs root: run `sudo hilrig vcan` ({r.stderr.strip()})")
            raise VcanError(
                f"kernel module vcan is missing ({r.stderr.strip()}): on Ubuntu install"
                " linux-modules-extra-$(uname -r); on Debian it ships with linux-image"
            )
        done.append("loaded vcan")
    if shutil.which("ip") is None:
        raise VcanError("`ip` not found: install iproute2")
    if not os.path.exists(f"/sys/class/net/{channel}"):
        r = _run(["ip", "link", "add", "dev", channel, "type", "vcan"])
        if r.returncode != 0:
            hint = "needs root (CAP_NET_ADMIN): run `sudo hilrig vcan`" if not root else r.stderr.strip()
            raise VcanError(f"cannot create {channel}: {hint}")
        done.append(f"created {channel}")
    r = _run(["ip", "link", "set", channel, "up"])
    if r.returncode != 0:
        raise VcanError(f"cannot raise {channel}: {r.stderr.strip() or 'needs root'}")
    done.append(f"raised {channel}")
    return ", ".join(done)
