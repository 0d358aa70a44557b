"""python-can's `can_filters`, in the kernel, for a bus of msgpack'd frames on UDP.

On SocketCAN a node's filters act in the kernel: a frame no filter passes never wakes the
process. On python-can's udp_multicast they act in user space, after the process has woken,
read the datagram and built a Message; on 2 vCPUs with five processes reading every frame,
those wake-ups are a large share of a lockstep cycle. This compiles the same filters into
a classic BPF program for the UDP socket (SO_ATTACH_FILTER), which the kernel runs on
each datagram before it is queued.

The program reads the frame's ID and its extended flag where python-can's udp_multicast
puts them (can.interfaces.udp_multicast.utils.pack_message: an 11-entry msgpack map whose
first keys are "timestamp", a float64, "arbitration_id", "is_extended_id", "is_remote_frame"
and "is_error_frame"). A
datagram laid out in any other way is passed, not dropped: python-can's own filter in user
space still judges it, as before. So the kernel only ever drops a frame that python-can's
filter would have dropped too.
"""

from __future__ import annotations

import contextlib
import ctypes
import socket
import struct
from collections.abc import Sequence
from dataclasses import dataclass

from can.typechecking import CanFilters

#: linux/filter.h; Python's socket module does not define them.
SO_ATTACH_FILTER = 26
SO_DETACH_FILTER = 27

# Classic BPF opcodes (linux/bpf_common.h).
_LD_W, _LD_H, _LD_B = 0x20, 0x28, 0x30  # BPF_LD | size | BPF_ABS
_LD_IMM, _LD_MEM, _ST = 0x00, 0x60, 0x02
_JEQ, _JGE, _JA = 0x15, 0x35, 0x05
_AND = 0x54
_RET = 0x06

PASS, DROP = 0xFFFFFFFF, 0

#: The socket filter of a UDP socket sees the datagram from its UDP header on.
_PAYLOAD = 8
_MAP11 = 0x8B
_TIMESTAMP_KEY = b"\xa9timestamp"  # at payload offset 1
_FLOAT64 = 0xCB  # at 11, then 8 bytes of it
_ID_KEY = b"\xaearbitration_id"  # at 20
_ID_AT = 35
_EXT_KEY = b"\xaeis_extended_id"  # after the ID, then its flag
_REMOTE_KEY = b"\xafis_remote_frame"  # then its flag
_ERROR_KEY = b"\xaeis_error_frame"  # then its flag
_FALSE, _TRUE = 0xC2, 0xC3


@dataclass(frozen=True)
class _Insn:
    code: int
    k: int = 0
    jt: int | str = 0  # an offset, or a label to resolve
    jf: int | str = 0


def _word_checks(at: int, expect: bytes, miss: str) -> list[_Insn]:
    """Instructions that go to *miss* unless the payload holds *expect* at offset *at*."""
    out = []
    i = 0
    while i < len(expect):
        size = 4 if len(expect) - i >= 4 else 2 if len(expect) - i >= 2 else 1
        load = {4: _LD_W, 2: _LD_H, 1: _LD_B}[size]
        out.append(_Insn(load, _PAYLOAD + at + i))
        out.append(_Insn(_JEQ, int.from_bytes(expect[i : i + size], "big"), 0, miss))
        i += size
    return out


def _id_path(tag_width: int, miss: str) -> list[_Insn]:
    """With the ID's msgpack tag read: the ID into M[0], then on to "ext" or "std" by its extended flag.

    An error frame goes to *miss*, and so passes: as on SocketCAN, where the ID filters do
    not apply to error frames (UdpLoopbackBus returns them as already filtered).
    """
    width = {0: 1, 1: 1, 2: 2, 4: 4}[tag_width]  # 0: a positive fixint, the tag itself
    load = {1: _LD_B, 2: _LD_H, 4: _LD_W}[width]
    at = _ID_AT if tag_width == 0 else _ID_AT + 1
    ext_key = at + (1 if tag_width == 0 else width)
    ext = ext_key + len(_EXT_KEY)
    err = ext + 1 + len(_REMOTE_KEY) + 1 + len(_ERROR_KEY)
    return [
        _Insn(load, _PAYLOAD + at),
        _Insn(_ST, 0),
        *_word_checks(ext_key, _EXT_KEY, miss),
        *_word_checks(ext + 1, _REMOTE_KEY, miss),
        *_word_checks(ext + 1 + len(_REMOTE_KEY) + 1, _ERROR_KEY, miss),
        _Insn(_LD_B, _PAYLOAD + err),
        _Insn(_JEQ, _TRUE, miss, 0),
        _Insn(_LD_B, _PAYLOAD + ext),
        _Insn(_JEQ, _TRUE, "ext", 0),
        _Insn(_JEQ, _FALSE, "std", miss),
    ]


def compile_filters(filters: CanFilters) -> list[tuple[int, int, int, int]]:
    """The BPF program, as (code, jt, jf, k) rows, that passes what one of *filters* passes (python-can's rule)."""
    prog: list[_Insn | str] = [
        # The kernel's checker wants scratch memory written on every path before it is read
        # (it follows a RET into what comes after it): both cells start at 0.
        _Insn(_LD_IMM, 0),
        _Insn(_ST, 0),
        _Insn(_ST, 1),
        _Insn(_LD_B, _PAYLOAD),
        _Insn(_JEQ, _MAP11, 0, "other"),
        *_word_checks(1, _TIMESTAMP_KEY, "other"),
        _Insn(_LD_B, _PAYLOAD + 11),
        _Insn(_JEQ, _FLOAT64, 0, "other"),
        *_word_checks(20, _ID_KEY, "other"),
        _Insn(_LD_B, _PAYLOAD + _ID_AT),
        _Insn(_JGE, 0x80, 0, "fixint"),
        _Insn(_JEQ, 0xCC, "u8", 0),
        _Insn(_JEQ, 0xCD, "u16", 0),
        _Insn(_JEQ, 0xCE, "u32", "other"),
        "u32",
        *_id_path(4, "other"),
        "u16",
        *_id_path(2, "other"),
        "u8",
        *_id_path(1, "other"),
        "fixint",
        *_id_path(0, "other"),
        "other",
        _Insn(_RET, PASS),  # not python-can's layout: its own filter judges it
        "ext",
        _Insn(_LD_IMM, 1),
        _Insn(_JA, 0, "match"),
        "std",
        _Insn(_LD_IMM, 0),
        "match",
        _Insn(_ST, 1),
    ]
    for n, f in enumerate(filters):
        mask, can_id = int(f["can_mask"]), int(f["can_id"])
        nxt = f"next{n}"
        if "extended" in f:
            prog += [_Insn(_LD_MEM, 1), _Insn(_JEQ, int(bool(f["extended"])), 0, nxt)]
        prog += [_Insn(_LD_MEM, 0), _Insn(_AND, mask), _Insn(_JEQ, can_id & mask, 0, nxt), _Insn(_RET, PASS), nxt]
    prog.append(_Insn(_RET, DROP))
    return _resolve(prog)


def _resolve(prog: Sequence[_Insn | str]) -> list[tuple[int, int, int, int]]:
    """Labels to forward offsets: (code, jt, jf, k) rows, as struct sock_filter holds them."""
    labels: dict[str, int] = {}
    insns: list[_Insn] = []
    for item in prog:
        if isinstance(item, str):
            labels[item] = len(insns)
        else:
            insns.append(item)

    def offset(pc: int, target: int | str) -> int:
        if isinstance(target, int):
            return target
        off = labels[target] - pc - 1
        if not 0 <= off <= 255:
            raise ValueError(f"BPF jump to {target!r} out of range ({off})")
        return off

    return [
        (i.code, 0, 0, offset(pc, i.jt)) if i.code == _JA else (i.code, offset(pc, i.jt), offset(pc, i.jf), i.k)
        for pc, i in enumerate(insns)
    ]


def attach(sock: socket.socket, filters: CanFilters | None) -> None:
    """Filter *sock*'s datagrams in the kernel by *filters*; None or empty: every one is queued again."""
    if not filters:
        with contextlib.suppress(OSError):  # none attached
            sock.setsockopt(socket.SOL_SOCKET, SO_DETACH_FILTER, 0)
        return
    rows = compile_filters(filters)
    code = b"".join(struct.pack("HBBI", c, jt, jf, k) for c, jt, jf, k in rows)
    buf = ctypes.create_string_buffer(code, len(code))
    fprog = struct.pack("HL", len(rows), ctypes.addressof(buf))
    sock.setsockopt(socket.SOL_SOCKET, SO_ATTACH_FILTER, fprog)
