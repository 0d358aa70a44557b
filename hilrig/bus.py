"""Opening a python-can bus from a YAML bus config, and picking the best bus a machine has."""

from __future__ import annotations

import errno
import importlib
import inspect
import os
import socket
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
from pydantic import Field

from firmware_model.config import StrictModel, load_yaml, validate
from hilrig.errors import BusError, ConfigError

UDP_DEFAULT_GROUP = "239.74.163.2"
UDP_DEFAULT_PORT = 43113
LOOPBACK_ADDRESS = "127.0.0.1"


class BusConfig(StrictModel):
    """Any python-can interface: socketcan, udp_multicast, virtual, pcan, kvaser, slcan, ..."""

    interface: str
    channel: str | None = None
    bitrate: int = Field(default=500_000, gt=0, le=8_000_000, description="for bus-load figures and real buses")
    options: dict[str, Any] = Field(default_factory=dict, description="extra keyword arguments for can.Bus")
    real_rig: bool = Field(
        default=False,
        description="this bus reaches a real rig although its interface is virtual (a gateway bridges it):"
        " a run arms it only after the probe and the operator's consent (hilrig.rig.arming)",
    )


@dataclass(frozen=True)
class BusChoice:
    config: BusConfig
    reason: str


def load_bus_config(path: str | Path) -> BusConfig:
    """A bus config, its options checked against the interface's (check_options); warnings to stderr."""
    cfg = validate(BusConfig, load_yaml(path), path)
    for warning in check_options(cfg, str(path)):
        print(f"hilrig: {warning}", file=sys.stderr)
    return cfg


#: Interfaces whose keyword arguments past their own reach only python-can's BusABC, which
#: ignores them: an option of theirs that is not theirs is a typo, an error. Others pass what
#: they do not name to their drivers: an unknown one is a warning.
STRICT_OPTIONS = frozenset({"virtual", "socketcan", "udp_multicast", "udp_loopback"})
#: Set by hilrig itself, never by a config's options: a node that heard its own frames back
#: would count them; its filters are the IDs it listens to (in user space a filtered frame
#: ends python-can's recv(0), and a node's drain for an E-stop with it).
OWN_OPTIONS = frozenset({"receive_own_messages", "can_filters"})
#: What python-can's own configuration takes for any interface (bit timing), beside its constructor's.
GENERIC_OPTIONS = frozenset({"fd", "data_bitrate", "timing", "auto_reset"})


def check_options(cfg: BusConfig, where: str) -> list[str]:
    """*cfg*'s options against those its python-can interface names; a ConfigError, or warnings, for the others."""
    if not cfg.options:
        return []
    if own := sorted(OWN_OPTIONS & set(cfg.options)):
        raise ConfigError(f"{where}: options: {', '.join(map(repr, own))}: hilrig sets it itself; remove it")
    try:
        module, name = can.interfaces.BACKENDS[cfg.interface]
        cls = getattr(importlib.import_module(module), name)
    except (KeyError, ImportError, AttributeError):
        return [f"{where}: options: interface {cfg.interface!r} could not be loaded to check them against"]
    params = inspect.signature(cls.__init__).parameters.values()
    named = {p.name for p in params if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}
    if cfg.interface not in STRICT_OPTIONS:
        named |= GENERIC_OPTIONS
    known = sorted(named - OWN_OPTIONS - {"self", "channel"})
    unknown = sorted(set(cfg.options) - set(known))
    if not unknown:
        return []
    keys = ", ".join(map(repr, unknown))
    said = f"{where}: options: {keys} not an option of {cfg.interface} (its own: {', '.join(known)})"
    if cfg.interface in STRICT_OPTIONS:
        raise ConfigError(f"{said}; fix the key, or remove it")
    return [f"{said}; passed on to its driver, which may ignore it"]


def has_socketcan() -> bool:
    if not hasattr(socket, "AF_CAN"):
        return False
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError:
        return False
    s.close()
    return True


def interface_up(name: str) -> bool:
    try:
        return Path(f"/sys/class/net/{name}/operstate").read_text().strip() in ("up", "unknown")
    except OSError:
        return False


def free_udp_port() -> int:
    """A UDP port no socket on this host is bound to now: the kernel picks it."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((LOOPBACK_ADDRESS, 0))
        return int(s.getsockname()[1])


def loopback_bus(port: int) -> BusConfig:
    return BusConfig(interface="udp_loopback", channel=UDP_DEFAULT_GROUP, options={"port": port})


def pick_bus(isolated: bool = False) -> BusChoice:
    """SocketCAN vcan0 when this machine has it up, else udp_loopback on this host.

    *isolated*: a bus of its own (`hilrig run` without --bus): a free port, so that two
    runs at once never share frames. Otherwise the well-known port (43113, or
    $HILRIG_UDP_PORT), where nodes started by hand find each other.
    """
    if has_socketcan() and interface_up("vcan0"):
        return BusChoice(BusConfig(interface="socketcan", channel="vcan0"), "SocketCAN is available and vcan0 is up")
    why = "this kernel has no SocketCAN" if not has_socketcan() else "SocketCAN is available but vcan0 is not up"
    if isolated:
        port, which = free_udp_port(), "a free port of its own"
    else:
        port, which = int(os.environ.get("HILRIG_UDP_PORT", UDP_DEFAULT_PORT)), "the default port"
    cfg = loopback_bus(port)
    return BusChoice(
        cfg,
        f"{why}; using udp_loopback (this host only) on {UDP_DEFAULT_GROUP}:{port}, {which}"
        " (run `hilrig doctor` for vcan)",
    )


def lan_warning(cfg: BusConfig) -> str | None:
    """A warning for a bus that reaches beyond this host, or None."""
    if cfg.interface != "udp_multicast":
        return None
    return (
        "warning: udp_multicast joins its group on the default network interface and sends with TTL "
        f"{cfg.options.get('hop_limit', 1)}: the rig's frames reach the local network, and any host there can"
        " inject frames (a CRC is not authentication). Use interface udp_loopback to stay on this host."
    )


#: What each adapter needs besides python-can, as the fix in the message when it is missing.
DRIVER_HINTS: dict[str, str] = {
    "pcan": "install PEAK's PCAN-Basic library (Linux: libpcanbasic from peak-system.com; Windows: the PCAN driver"
    " package, which brings PCANBasic.dll)",
    "kvaser": "install Kvaser CANlib (Linux: the linuxcan driver from kvaser.com; Windows: Kvaser Drivers)",
    "ixxat": "install the IXXAT VCI driver (Windows) or its Linux ECI driver",
    "vector": "install Vector's XL Driver Library (Windows only), and set up the channel in Vector Hardware Config",
    "slcan": "pip install pyserial, and check the serial port (ls /dev/ttyACM* /dev/ttyUSB*; your user in dialout)",
    "serial": "pip install pyserial, and check the serial port",
    "gs_usb": "pip install gs-usb pyusb, and a udev rule that gives your user the USB device",
    "nican": "install NI-CAN (Windows only)",
    "nixnet": "install NI-XNET, and pip install nixnet",
}


def _hint(interface: str) -> str:
    hint = DRIVER_HINTS.get(interface)
    return f" Fix: {hint}." if hint else ""


#: A frame's identity on the bus: its arbitration ID and whether it is 29-bit. The same
#: number as an 11-bit and as a 29-bit ID is two different frames.
FrameKey = tuple[int, bool]


def open_failure_hint(cfg: BusConfig, exc: BaseException) -> str:
    """The fix for an adapter that would not open, from what the OS said."""
    err = exc if isinstance(exc, OSError) else exc.__cause__
    code = err.errno if isinstance(err, OSError) else None
    ch = cfg.channel
    if isinstance(err, PermissionError):
        return (
            f" Fix: no permission to open {ch!r}: put your user in the group that owns the device"
            " (`ls -l` it; dialout for serial adapters), or give a USB adapter a udev rule, then log in again."
        )
    if cfg.interface != "socketcan":
        return _hint(cfg.interface)
    if code == errno.EAFNOSUPPORT:
        return (
            " This kernel has no SocketCAN: on a rig PC load it (sudo modprobe can_raw); here, use a udp bus"
            " config, or run inside tools/vm-run."
        )
    if ch is not None and ch.startswith("vcan"):
        return (
            f" Bring it up with `hilrig vcan --channel {ch}` (root), or: sudo modprobe vcan &&"
            f" sudo ip link add dev {ch} type vcan && sudo ip link set {ch} up"
        )
    return (
        f" Is the adapter plugged in and its driver loaded (`ip link show` lists {ch} then)? Bring it up at the"
        f" rig's bitrate: sudo ip link set {ch} up type can bitrate {cfg.bitrate}"
    )


#: The interfaces whose can_filters act in the kernel, before a frame wakes the node
#: (udp_loopback's socket filter is Linux's).
KERNEL_FILTERS = ("socketcan", "udp_loopback") if sys.platform == "linux" else ("socketcan",)


def open_bus(
    cfg: BusConfig, receive_own_messages: bool = False, filters: Iterable[FrameKey] | None = None
) -> can.BusABC:
    """A python-can bus for *cfg*, or a BusError that says how to fix the problem.

    *filters*: the only frames (ID, extended) this node reads. On SocketCAN and on
    udp_loopback they become python-can's `can_filters`, which act in the kernel there (on
    udp_loopback a socket filter, hilrig.udp_filter), so the frames a node does not need
    cost it nothing. Elsewhere python-can filters in user space, and there a `recv(0)` that
    meets a filtered-out frame returns None although more frames are queued; so on those
    buses the node filters by itself (Port's *accept*), and the bus gets none.
    """
    kwargs = dict(cfg.options)
    if filters is not None and cfg.interface in KERNEL_FILTERS:
        kwargs["can_filters"] = [
            {"can_id": i, "can_mask": 0x1FFFFFFF if ext else 0x7FF, "extended": ext} for i, ext in filters
        ]
    if cfg.interface not in ("virtual", "socketcan", "udp_multicast", "udp_loopback"):
        kwargs.setdefault("bitrate", cfg.bitrate)
    try:
        return can.Bus(
            interface=cfg.interface, channel=cfg.channel, receive_own_messages=receive_own_messages, **kwargs
        )
    except can.exceptions.CanInterfaceNotImplementedError as exc:
        hint = ""
        if cfg.interface == "socketcan":
            hint = " This kernel has no SocketCAN: use a udp_multicast bus config, or run inside tools/vm-run."
        raise BusError(
            f"interface {cfg.interface!r} is not available here: {str(exc).rstrip('.')}.{hint or _hint(cfg.interface)}"
        ) from None
    except (OSError, can.CanError, ValueError, ImportError) as exc:
        raise BusError(
            f"cannot open {cfg.interface} channel {cfg.channel!r}: {str(exc).rstrip('.')}.{open_failure_hint(cfg, exc)}"
        ) from None
    except Exception as exc:
        raise BusError(
            f"cannot open {cfg.interface} channel {cfg.channel!r}: {type(exc).__name__}: {exc}.{_hint(cfg.interface)}"
        ) from None


#: Linux's SO_RCVBUFFORCE (asm-generic/socket.h), which Python's socket module does not define:
#: without it the VM's guest (root, but net.core.rmem_max 212992) gave every node 416 KiB, a few
#: hundred CAN frames: a run there whose nodes lost no frame logged 23 counter gaps after the
#: guest stalled 1.5 s, most likely the logger's buffer overflowing.
SO_RCVBUFFORCE: int | None = getattr(socket, "SO_RCVBUFFORCE", 33 if sys.platform == "linux" else None)


def enlarge_receive_buffer(bus: can.BusABC, size: int = 8 << 20) -> int:
    """Best effort: a larger kernel receive buffer, so a listener that falls behind drops nothing.

    python-can has no API for this, so it reaches for the socket of the two interfaces
    that have one (socketcan, udp_multicast). SO_RCVBUFFORCE passes net.core.rmem_max
    when privileged. Returns the buffer size obtained (0 if unknown).
    """
    sock = getattr(bus, "socket", None) or getattr(getattr(bus, "_multicast", None), "_socket", None)
    if not isinstance(sock, socket.socket):
        return 0
    for opt in (SO_RCVBUFFORCE, socket.SO_RCVBUF):
        if opt is None:
            continue
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, size)
            break
        except OSError:
            continue
    return int(sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))
