"""Classic-CAN bus load for a set of periodic frames, with worst-case bit stuffing.

Frame length follows the Linux kernel's can/length.h field sizes: the 34 + 8n bits from
SOF to the CRC are stuffed (at worst one bit per four after the first), and the 13 bits
of CRC delimiter, ACK, EOF and intermission are not. An 8-byte frame is 111 bits
unstuffed and 135 at worst.
"""

from __future__ import annotations

from collections.abc import Iterable


def frame_bits(data_bytes: int, worst_case_stuffing: bool = True) -> int:
    stuffed = 34 + 8 * data_bytes
    extra = (stuffed - 1) // 4 if worst_case_stuffing else 0
    return stuffed + extra + 13


def bus_load(frames: Iterable[tuple[int, float]], bitrate: int) -> float:
    """Fraction of *bitrate* used by periodic frames given as (data bytes, frames per second)."""
    bits = sum(frame_bits(n) * r for n, r in frames)
    return bits / bitrate
