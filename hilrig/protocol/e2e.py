"""AUTOSAR E2E Profile 1 receive-side checks.

The CRC itself (CRC-8 SAE J1850 over the 16-bit data ID and the payload) is the
`autosar-e2e` package's; this module keeps the counter state machine, which has to
live with the receiver: it classifies each frame's 4-bit alive counter (0..14) against
the last one seen, as Profile 1's check does.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import e2e.p01

COUNTER_MODULO = 15  # Profile 1 counters run 0..14


class E2EStatus(enum.Enum):
    OK = "OK"
    INITIAL = "INITIAL"  # first frame seen: nothing to compare with
    REPEATED = "REPEATED"  # same counter as the last frame
    OKSOMELOST = "OKSOMELOST"  # a jump within max_delta: frames were lost
    WRONGSEQUENCE = "WRONGSEQUENCE"  # a larger jump, or a frame from the past
    WRONGCRC = "WRONGCRC"
    UNPROTECTED = "UNPROTECTED"  # the message carries no E2E header

    @property
    def healthy(self) -> bool:
        """Nothing wrong: the frame is the next one, the first one, or carries no protection.

        OKSOMELOST frames are valid (their data may be used) but not healthy (frames were lost).
        """
        return self in (E2EStatus.OK, E2EStatus.INITIAL, E2EStatus.UNPROTECTED)

    @property
    def valid(self) -> bool:
        """Whether the frame's data may be used."""
        return self in (E2EStatus.OK, E2EStatus.INITIAL, E2EStatus.OKSOMELOST, E2EStatus.UNPROTECTED)


def protect(data: bytearray, data_id: int) -> None:
    """Write the CRC byte (byte 0) of *data*, whose counter (byte 1, low nibble) is already set."""
    e2e.p01.e2e_p01_protect(data, data_id, increment_counter=False)


def crc_ok(data: bytes | bytearray, data_id: int) -> bool:
    return bool(e2e.p01.e2e_p01_check(bytearray(data), data_id))


@dataclass(frozen=True, slots=True)
class CounterResult:
    status: E2EStatus
    lost: int  # frames known to be missing before this one


class CounterCheck:
    """Counter state of one message on the receive side."""

    def __init__(self, max_delta: int = 3, modulo: int = COUNTER_MODULO) -> None:
        self.max_delta = max_delta
        self.modulo = modulo
        self._last: int | None = None

    def check(self, counter: int) -> CounterResult:
        last, self._last = self._last, counter
        if last is None:
            return CounterResult(E2EStatus.INITIAL, 0)
        delta = (counter - last) % self.modulo
        if delta == 0:
            self._last = last
            return CounterResult(E2EStatus.REPEATED, 0)
        if delta == 1:
            return CounterResult(E2EStatus.OK, 0)
        if delta <= self.max_delta:
            return CounterResult(E2EStatus.OKSOMELOST, delta - 1)
        return CounterResult(E2EStatus.WRONGSEQUENCE, 0)
