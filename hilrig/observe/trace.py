"""A run's time series, one column per signal, saved as CSV."""

from __future__ import annotations

import csv
import operator
from collections.abc import Iterable, Mapping
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import IO

import numpy as np

#: Columns every trace has, in file order.
COLUMNS: tuple[str, ...] = (
    "t",
    "ref_command",
    "ref_angle",
    "ref_rate",
    "angle",
    "rate",
    "true_angle",
    "true_rate",
    "command",
    "servo_position",
    "disturbance",
    "ppd",
    "dd_hat",
    "observer_error",
    "filtered_error",
    "rate_limited",
    "saturated",
    "failsafe",  # the platform's servo was in its failsafe at this step
)


class Trace:
    """Column store for a run. Build with :meth:`from_rows` or :meth:`read_csv`."""

    def __init__(self, columns: Mapping[str, np.ndarray]) -> None:
        missing = [c for c in COLUMNS if c not in columns]
        if missing:
            raise ValueError(f"trace lacks columns: {', '.join(missing)}")
        self.columns = {c: np.asarray(columns[c], dtype=float) for c in COLUMNS}

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return len(self.columns["t"])

    @classmethod
    def from_rows(cls, rows: Iterable[Iterable[float]]) -> Trace:
        arr = np.array(list(rows), dtype=float).reshape(-1, len(COLUMNS))
        return cls({c: arr[:, i] for i, c in enumerate(COLUMNS)})

    def write_csv(self, path: str | Path, chunk: int = 100_000) -> None:
        """The trace as CSV, *chunk* rows at a time: its rows are never all copied at once.

        A whole trace of an hour at 1 kHz stacked into rows at once was 3.6 million of them,
        and writing it took 500 MB more than the trace itself here.
        """
        with Path(path).open("w") as f:
            f.write(",".join(COLUMNS) + "\n")
            for i in range(0, len(self), chunk):
                rows = np.column_stack([self.columns[c][i : i + chunk] for c in COLUMNS])
                np.savetxt(f, rows, delimiter=",", fmt="%.10g")

    @classmethod
    def read_csv(cls, path: str | Path) -> Trace:
        """A trace that write_csv wrote, read as a node's share is (read_share)."""
        return cls(read_share(path))


# Each node writes its own share of a run's trace, streamed to disk as it goes, keyed by
# the platform's step number; `assemble` joins them into the columns above. The offline
# loop produces the same three shares in memory, so every trace is built one way.


@dataclass(frozen=True, slots=True)
class PlantRow:
    """The platform's share: what its sensors read, what its servo did, and the truth (emulator only)."""

    step: int
    t: float
    angle: float
    rate: float
    true_angle: float
    true_rate: float
    command: float  # the command the servo acted on (failsafe included)
    servo_position: float
    disturbance: float
    failsafe: float


@dataclass(frozen=True, slots=True)
class ReferenceRow:
    """The conductor's share: the reference at each step."""

    step: int
    ref_command: float
    ref_angle: float
    ref_rate: float


@dataclass(frozen=True, slots=True)
class ControllerRow:
    """The controller's share: its internal terms after each step."""

    step: int  # the run step (0 at the run's START), as the reference's
    ppd: float
    dd_hat: float
    observer_error: float
    filtered_error: float
    rate_limited: float
    saturated: float

    @classmethod
    def from_terms(cls, step: int, terms: Mapping[str, float]) -> ControllerRow:
        return cls(
            step,
            float(terms["ppd"]),
            float(terms["dd_hat"]),
            float(terms["observer_error"]),
            float(terms["filtered_error"]),
            float(terms["rate_limited"]),
            float(terms["saturated"]),
        )


Row = PlantRow | ReferenceRow | ControllerRow
SHARE_FILES: dict[type, str] = {
    PlantRow: "trace_plant.csv",
    ReferenceRow: "trace_reference.csv",
    ControllerRow: "trace_controller.csv",
}


class ShareWriter:
    """Streams one node's rows to CSV, flushed every *flush_every* rows: a killed node loses at most that many.

    Memory stays flat however long the run: nothing is kept but the open file.
    """

    def __init__(self, path: str | Path, row_type: type, flush_every: int = 100) -> None:
        self.path = Path(path)
        self.fields = [f.name for f in fields(row_type)]
        # The row's values by attribute, compiled once: dataclasses.astuple copies each
        # value deeply, and took 12 of a write's 16 us here. csv writes a float as repr does.
        self._values = operator.attrgetter(*self.fields)
        self._f: IO[str] | None = self.path.open("w", newline="")
        self._w = csv.writer(self._f)
        self._w.writerow(self.fields)
        self._n = 0
        self.flush_every = flush_every

    def __call__(self, row: Row) -> None:
        self.write(row)

    def write(self, row: Row) -> None:
        self._w.writerow(self._values(row))
        self._n += 1
        if self._n % self.flush_every == 0 and self._f is not None:
            self._f.flush()

    def close(self) -> None:
        """Flush and close; safe to call twice."""
        if self._f is not None:
            self._f.close()
            self._f = None


def read_share(path: str | Path) -> dict[str, np.ndarray]:
    """A share's columns; a share cut short by a kill is read up to its last complete row.

    numpy's parser, not the csv module's rows: a share of an hour at 1 kHz has 3.6 million
    rows, and read as lists of strings, a million of them took 1021 MB and 11.3 s here
    against 110 MB and 4.8 s. A row is complete once its line ends: the last line of a
    writer killed mid-row has no end.
    """
    with Path(path).open(newline="") as f:
        header = f.readline()
        if not header.endswith("\n"):
            return {}
        names = header.strip().split(",")
        rows_at = f.tell()
        complete = _line_ends(f)
        f.seek(rows_at)
        if not complete:
            return {name: np.zeros(0) for name in names}
        arr = np.loadtxt(f, delimiter=",", dtype=float, max_rows=complete, ndmin=2)
    return {name: arr[:, i] for i, name in enumerate(names)}


def _line_ends(f: IO[str], chunk: int = 1 << 20) -> int:
    """How many lines end from *f*'s position to its end."""
    n = 0
    while block := f.read(chunk):
        n += block.count("\n")
    return n


def assemble(
    plant: Mapping[str, np.ndarray],
    reference: Mapping[str, np.ndarray] | None,
    controller: Mapping[str, np.ndarray] | None,
    dt: float,
    first_step: int = 0,
    steps: int | None = None,
) -> Trace:
    """The run's trace, joined on the platform's step number and timed from the run's start.

    - *plant*: the platform's rows, by its own step number; the run is its steps
      from *first_step* on, at most *steps* of them;
    - *reference*: the conductor's rows, by run step (0 at *first_step*);
    - *controller*: the controller's rows, by run step too: the two nodes agree on it from
      the run's START, where a platform that numbers no frames gives no other number.

    A step that a share lacks reads NaN there.
    """
    if not plant or len(plant.get("step", ())) == 0:
        return Trace({c: np.zeros(0) for c in COLUMNS})
    psteps = plant["step"].astype(np.int64)
    keep = psteps >= first_step
    if steps is not None:
        keep &= psteps < first_step + steps
    idx = np.flatnonzero(keep)
    run_steps = psteps[idx]
    cols: dict[str, np.ndarray] = {c: np.full(idx.size, np.nan) for c in COLUMNS}
    for c in ("angle", "rate", "true_angle", "true_rate", "command", "servo_position", "disturbance", "failsafe"):
        if c in plant:  # a share rebuilt from the frame log may lack some
            cols[c] = plant[c][idx]
    cols["t"] = (run_steps - first_step) * dt
    for share in (reference, controller):
        if not share or len(share.get("step", ())) == 0:
            continue
        pos = {first_step + int(k): i for i, k in enumerate(share["step"])}
        where = np.array([pos.get(int(s), -1) for s in run_steps], dtype=np.int64)
        ok = where >= 0
        for c, v in share.items():
            if c != "step":
                cols[c][ok] = v[where[ok]]
    if not controller or len(controller.get("step", ())) == 0:
        for c in ("rate_limited", "saturated"):
            cols[c] = np.zeros(idx.size)
    return Trace(cols)


def columns_of(rows: list[PlantRow] | list[ReferenceRow] | list[ControllerRow]) -> dict[str, np.ndarray]:
    """In-memory rows as the columns `read_share` gives for a file."""
    if not rows:
        return {}
    names = [f.name for f in fields(rows[0])]
    arr = np.array([astuple(r) for r in rows], dtype=float)
    return {name: arr[:, i] for i, name in enumerate(names)}
