"""Every event a verdict is judged on, streamed to a file of fixed-size records as it happens.

A report keeps the first MAX_EVENTS of each list, so memory stays flat; the files under the
run's `evidence/` keep every one (the conductor's misses, the controller's slow steps and
timer misses, the emulator's late wakes, each sentinel's stalls), read by
hilrig.verdict.attribution. Binary records (little-endian int64/float64, None as NaN) behind a
line naming the kind and fields; a file cut short by a kill is read to its last whole
record. The standard library only: the sentinel writes through it.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

#: The run directory's folder of evidence files.
EVIDENCE_DIR = "evidence"
#: Written out in blocks this large (and at close): a kill -9 loses at most this much of a file.
BUFFER_BYTES = 64 * 1024

#: Field types: an integer, or a float (None written as NaN).
INT, FLOAT = "q", "d"


@dataclass(frozen=True)
class Layout:
    """The record of one kind of event: its fields' names and types, in order."""

    kind: str  # the file's suffix: NODE.KIND.bin
    fields: tuple[tuple[str, str], ...]

    @property
    def record(self) -> struct.Struct:
        return struct.Struct("<" + "".join(code for _, code in self.fields))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.fields)

    def path(self, run_dir: Path, node: str) -> Path:
        return run_dir / EVIDENCE_DIR / f"{node}.{self.kind}.bin"

    @property
    def header(self) -> bytes:
        """The file's first line: its kind and fields, so that a reader of another layout knows it is not its own."""
        return f"hilrig evidence {self.kind}: {' '.join(f'{n}:{c}' for n, c in self.fields)}\n".encode()


def values_of(layout: Layout) -> Callable[[object], tuple[float | int, ...]]:
    """A record's values from an event with an attribute for each field (None as NaN)."""
    names = layout.names

    def row(event: object) -> tuple[float | int, ...]:
        return tuple(math.nan if (v := getattr(event, n)) is None else v for n in names)

    return row


class EventFile:
    """One node's events of one kind, appended to their file as they come; closed once, idempotently.

    *lazy*: the file is made at the first event, for a node that writes them in real time
    only and learns its mode from the bus (the controller): a lockstep run leaves none.
    Otherwise it is made at once, so that an empty file says the node ran and saw none.
    """

    def __init__(
        self, path: Path, layout: Layout, row: Callable[[Any], Sequence[float | int]], lazy: bool = False
    ) -> None:
        self.path, self.layout = path, layout
        self._pack = layout.record.pack
        self._row = row
        self._file: BinaryIO | None = None
        self._closed = False
        self.count = 0
        if not lazy:
            self._open()

    def _open(self) -> BinaryIO:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb", buffering=BUFFER_BYTES)  # noqa: SIM115  (closed in close())
        self._file.write(self.layout.header)
        return self._file

    def add(self, event: object) -> None:
        if self._closed:
            return  # the node is past its run
        f = self._file or self._open()
        f.write(self._pack(*self._row(event)))
        self.count += 1

    def close(self) -> None:
        self._closed = True
        if self._file is not None:
            f, self._file = self._file, None
            f.close()


def event_file(out: Path | None, node: str, layout: Layout, lazy: bool = False) -> EventFile | None:
    """The file of *node*'s events of *layout*'s kind in run directory *out*; None with no run directory."""
    return None if out is None else EventFile(layout.path(out, node), layout, values_of(layout), lazy)
