"""can_filters in the kernel for the udp buses (hilrig.udp_filter): the same frames as python-can's own rule.

Real sockets and the real kernel: each example attaches the compiled program to a UDP socket,
sends it python-can's own datagrams (can.interfaces.udp_multicast.utils.pack_message), and
reads what the kernel queued. A datagram in no layout the program knows ends each batch:
it must pass, and once it is read every frame sent before it has been judged.
"""

from __future__ import annotations

import socket
from collections.abc import Iterator
from contextlib import contextmanager

import can
import yaml
from can.interfaces.udp_multicast.utils import pack_message, unpack_message
from hypothesis import given, settings
from hypothesis import strategies as st

from hilrig.udp_filter import attach, compile_filters

MARKER = b"\x80"  # an empty msgpack map: not python-can's layout


def _matches(filters: list[dict], msg: can.Message) -> bool:
    """python-can's rule (BusABC._matches_filters), on a bus of its own that has these filters."""
    with can.Bus(interface="virtual", channel="udp-filter-test", can_filters=filters) as bus:
        return bus._matches_filters(msg)


@contextmanager
def pair() -> Iterator[tuple[socket.socket, socket.socket]]:
    """A receiving UDP socket on loopback, and one to send to it (each example its own)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        rx.bind(("127.0.0.1", 0))
        rx.settimeout(5.0)
        yield rx, tx


def _through(rx: socket.socket, tx: socket.socket, datagrams: list[bytes]) -> list[bytes]:
    for d in [*datagrams, MARKER]:
        tx.sendto(d, rx.getsockname())
    got = []
    while (d := rx.recv(4096)) != MARKER:
        got.append(d)
    return got


ids = st.one_of(
    st.sampled_from([0, 1, 0x7F, 0x80, 0xFF, 0x100, 0x7FF, 0xFFFF, 0x10000, 0x1FFFFFFF]),
    st.integers(0, 0x7FF),
    st.integers(0, 0x1FFFFFFF),
)
frames = st.builds(
    lambda i, ext, err, data: can.Message(
        arbitration_id=i if ext else i & 0x7FF, is_extended_id=ext, is_error_frame=err, data=data
    ),
    ids,
    st.booleans(),
    st.booleans(),
    st.binary(max_size=8),
)
a_filter = st.builds(
    lambda i, mask, ext: {"can_id": i, "can_mask": mask, **({} if ext is None else {"extended": ext})},
    ids,
    st.one_of(st.sampled_from([0x7FF, 0x1FFFFFFF, 0, 0x700, 0x1FFF0000]), st.integers(0, 0x1FFFFFFF)),
    st.one_of(st.none(), st.booleans()),
)


@settings(max_examples=150, deadline=None)
@given(filters=st.lists(a_filter, min_size=1, max_size=8), sent=st.lists(frames, max_size=16))
def test_the_kernel_queues_what_python_cans_rule_passes_and_every_error_frame(filters, sent):
    with pair() as (rx, tx):
        attach(rx, filters)
        got = [unpack_message(d) for d in _through(rx, tx, [pack_message(m) for m in sent])]
    want = [m for m in sent if m.is_error_frame or _matches(filters, m)]
    assert [(m.arbitration_id, m.is_extended_id, m.is_error_frame, bytes(m.data)) for m in got] == [
        (m.arbitration_id, m.is_extended_id, m.is_error_frame, bytes(m.data)) for m in want
    ]


def test_a_datagram_in_another_layout_is_passed_for_python_can_to_judge():
    stray = pack_message(can.Message(arbitration_id=0x124, is_extended_id=False))
    # A frame whose timestamp is an integer: msgpack packs it in one byte, not as a float64.
    odd = stray.replace(b"\xcb" + bytes(8), b"\x00", 1)
    with pair() as (rx, tx):
        attach(rx, [{"can_id": 0x123, "can_mask": 0x7FF}])
        assert _through(rx, tx, [stray, odd, b"not msgpack"]) == [odd, b"not msgpack"]


def test_no_filters_queue_every_frame_again():
    stray = pack_message(can.Message(arbitration_id=0x124, is_extended_id=False))
    with pair() as (rx, tx):
        attach(rx, [{"can_id": 0x123, "can_mask": 0x7FF}])
        assert _through(rx, tx, [stray]) == []
        attach(rx, None)
        assert _through(rx, tx, [stray]) == [stray]


def test_many_filters_compile_within_the_jumps_bpf_allows():
    # One per message of a large rig's DBC: the program's jumps are 8-bit and forward only.
    program = compile_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in range(200)])
    assert len(program) < 4096  # BPF_MAXINSNS


def test_a_udp_loopback_bus_with_can_filters_never_reads_the_others(udp_bus):
    # Through python-can's own constructor, as hilrig.bus.open_bus opens a node's bus: the
    # frame sent first is not for it, so if the kernel queued it, it would be read first.
    cfg = yaml.safe_load(udp_bus.read_text())
    kw = {"channel": cfg["channel"], **cfg["options"]}
    with (
        can.Bus(interface="udp_loopback", can_filters=[{"can_id": 0x10, "can_mask": 0x7FF}], **kw) as rx,
        can.Bus(interface="udp_loopback", **kw) as tx,
    ):
        tx.send(can.Message(arbitration_id=0x11, is_extended_id=False))
        tx.send(can.Message(arbitration_id=0x10, is_extended_id=False, data=b"\x01"))
        msg, _ = rx._recv_internal(timeout=5.0)  # below python-can's filter: what the kernel queued
        assert msg is not None and msg.arbitration_id == 0x10
