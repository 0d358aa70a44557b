"""What this machine offers the rig, and what to do about what it lacks."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import can

from hilrig.bus import free_udp_port, has_socketcan, interface_up, loopback_bus, open_bus


@dataclass(frozen=True)
class Finding:
    name: str
    ok: bool
    detail: str
    fix: str = ""


def udp_loopback_works() -> tuple[bool, str]:
    cfg = loopback_bus(free_udp_port())
    try:
        with open_bus(cfg) as a, open_bus(cfg) as b:
            a.send(can.Message(arbitration_id=0x123, data=b"hilrig", is_extended_id=False))
            msg = b.recv(2.0)
            while msg is not None and msg.arbitration_id != 0x123:
                msg = b.recv(2.0)
    except Exception as exc:
        return False, f"{type(exc).__name__}: {exc}"
    return (msg is not None, "a frame crossed between two buses" if msg is not None else "no frame arrived in 2 s")


def _tool(name: str) -> str | None:
    local = Path(sys.executable).parent / name
    return str(local) if local.exists() else shutil.which(name)


def findings() -> list[Finding]:
    out = []
    sc = has_socketcan()
    out.append(
        Finding(
            "SocketCAN",
            sc,
            "socket(AF_CAN) works" if sc else "socket(AF_CAN) fails: no SocketCAN in this kernel",
            "" if sc else "use udp_loopback (automatic), or tools/vm-run for a real vcan0 in a VM",
        )
    )
    up = interface_up("vcan0")
    out.append(
        Finding(
            "vcan0",
            up,
            "vcan0 is up" if up else "vcan0 is not up",
            "" if up else ("run `sudo hilrig vcan`" if sc else "not possible on this kernel: tools/vm-run"),
        )
    )
    ok, detail = udp_loopback_works()
    out.append(Finding("udp_loopback", ok, detail, "" if ok else "check that loopback multicast is allowed"))
    candump = shutil.which("candump")
    out.append(
        Finding(
            "can-utils",
            candump is not None,
            candump or "candump not found",
            "" if candump else "apt-get install can-utils (tools/vm-setup does this)",
        )
    )
    qemu, vng = shutil.which("qemu-system-x86_64"), _tool("vng")
    vm_ok = qemu is not None and vng is not None
    out.append(
        Finding(
            "VM route",
            vm_ok,
            f"qemu: {qemu or 'missing'}, vng: {vng or 'missing'}",
            "" if vm_ok else "tools/vm-setup installs qemu, the kernel and virtme-ng",
        )
    )
    rerun = _tool("rerun")
    version = ""
    if rerun:
        r = subprocess.run([rerun, "--version"], capture_output=True, text=True, timeout=30, check=False)
        version = " ".join(r.stdout.split()[:2])
    out.append(
        Finding(
            "rerun viewer",
            bool(rerun),
            version or "rerun CLI not found",
            "" if rerun else "pip install rerun-sdk (tools/setup-env does this)",
        )
    )
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    out.append(
        Finding(
            "display",
            bool(display),
            f"display {display}" if display else "no DISPLAY or WAYLAND_DISPLAY",
            "" if display else "recordings are still saved; watch with `hilrig view DIR --viewer web` in a browser",
        )
    )
    return out


def best_bus_summary() -> str:
    from hilrig.bus import pick_bus

    choice = pick_bus()
    return f"{choice.config.interface} {choice.config.channel}: {choice.reason}"
