"""`udp_loopback`: python-can's udp_multicast, confined to this host. hilrig's default bus.

python-can's udp_multicast joins its group on the default network interface (eth0 here),
binds to every address and sends with TTL 1. The rig's frames then go out to the local
network, and any host there can inject a ServoCommand whose CRC is valid: a CRC is not
authentication. Two CI machines on one subnet would talk into each other's runs.

This bus is the same protocol (msgpack'd frames on a multicast group, so it interoperates
with udp_multicast processes on the same host) with the socket built for loopback only:
- bound to the group's address, not to every address: no unicast datagram reaches it;
- group membership on the loopback interface only: nothing from eth0 is delivered;
- sent through loopback, with TTL 0: nothing leaves the host.

It is a python-can interface plugin, registered through the `can.interface` entry point
(pyproject.toml), so `can.Bus(interface="udp_loopback")` works in any program. Why a
plugin, not a socket adjusted after python-can opened it: python-can binds to every
address before returning, and a socket cannot be re-bound; only one built this way from
the start is deaf to unicast. The plugin reuses python-can's frame encoding and receive
path and replaces only the socket, and the filters: a node's can_filters act in the
kernel, as on SocketCAN (hilrig.udp_filter), so a frame it does not read does not wake it.

IPv4 only: IPv6 has no loopback multicast without a route of its own.
"""

from __future__ import annotations

import errno
import socket
import sys
from typing import Any

import can
from can import CanProtocol
from can.interfaces.udp_multicast.bus import GeneralPurposeUdpMulticastBus, UdpMulticastBus
from can.typechecking import CanFilters

from hilrig.udp_filter import attach

DEFAULT_GROUP = "239.74.163.2"
LOOPBACK = "127.0.0.1"
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)
#: Linux's IP_MULTICAST_ALL (Python's socket module has no name for it). At its default, 1, a
#: socket bound to the group's address hears the group's datagrams from every interface some
#: other socket of this host joined it on (eth0, by a stock udp_multicast bus): 0 keeps it to
#: the memberships of its own, loopback's.
IP_MULTICAST_ALL = getattr(socket, "IP_MULTICAST_ALL", 49)


class _LoopbackGroup(GeneralPurposeUdpMulticastBus):
    def _create_socket(self, address_family: socket.AddressFamily) -> socket.socket:
        if address_family != socket.AF_INET:
            raise can.CanInitializationError(f"udp_loopback is IPv4 only: {self.group!r} is not an IPv4 group")
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(LOOPBACK))
            if sys.platform.startswith("linux"):
                sock.setsockopt(socket.IPPROTO_IP, IP_MULTICAST_ALL, 0)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if hasattr(socket, "SO_REUSEPORT"):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
            try:
                sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self.timestamp_nanosecond = True
            except OSError as exc:
                if exc.errno not in (errno.ENOPROTOOPT, errno.EINVAL):
                    raise
            sock.bind((self.group, self.port))
            membership = socket.inet_aton(self.group) + socket.inet_aton(LOOPBACK)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
            return sock
        except OSError as exc:
            sock.close()
            raise can.CanInitializationError(f"cannot open udp_loopback on {self.group}:{self.port}: {exc}") from exc


class UdpLoopbackBus(UdpMulticastBus):
    """A udp_multicast bus whose frames never leave this host and whose socket hears only this host."""

    def __init__(
        self,
        channel: str = DEFAULT_GROUP,
        port: int = 43113,
        receive_own_messages: bool = False,
        fd: bool = True,
        **kwargs: Any,
    ) -> None:
        if receive_own_messages:
            raise can.CanInterfaceNotImplementedError("receiving own messages is not implemented on udp_loopback")
        # The socket first: BusABC applies can_filters to it (_apply_filters).
        self._multicast = _LoopbackGroup(channel, port, hop_limit=0)
        self._can_protocol = CanProtocol.CAN_FD if fd else CanProtocol.CAN_20
        can.BusABC.__init__(self, channel, **kwargs)

    def _apply_filters(self, filters: CanFilters | None) -> None:
        """In the kernel, as on SocketCAN: a frame no filter passes does not wake this process (hilrig.udp_filter).

        Off Linux there is no socket filter: python-can filters in user space.
        """
        if sys.platform != "linux":
            raise NotImplementedError("socket filters are Linux's")
        attach(self._multicast._socket, filters)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg, _ = super()._recv_internal(timeout)
        # An error frame is not judged by the ID filters, as on SocketCAN (whose error mask
        # is apart from them): a node that filters its frames still counts the bus's errors.
        # Any other frame python-can's own filter judges again, exactly.
        return msg, msg is not None and msg.is_error_frame

    @staticmethod
    def _detect_available_configs() -> list[Any]:
        return [{"interface": "udp_loopback", "channel": DEFAULT_GROUP}]


__all__ = ["UdpLoopbackBus"]
