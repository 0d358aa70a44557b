"""A run's time series, one column per signal, saved as CSV."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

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

    def write_csv(self, path: str | Path) -> None:
        data = np.column_stack([self.columns[c] for c in COLUMNS])
        np.savetxt(path, data, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.10g")

    @classmethod
    def read_csv(cls, path: str | Path) -> Trace:
        data = np.genfromtxt(path, delimiter=",", names=True)
        return cls({c: data[c] for c in COLUMNS})
