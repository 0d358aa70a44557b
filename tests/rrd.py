"""Reading a saved .rrd back with the rerun CLI (`rerun rrd verify`, `rerun rrd print -vvv`)."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

RERUN = str(Path(sys.executable).parent / "rerun")
CHUNK = re.compile(r"^Chunk\(\S+\) with (\d+) rows .* - (\S+) - ")


def verify(path: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=300)


def scalars(path: Path) -> dict[str, list[float]]:
    """Entity path -> every Scalars value in the file, in file order, from the CLI's table print."""
    return {entity: [v for _, v in rows] for entity, rows in series(path).items()}


ISO_DURATION = re.compile(r"^(-?)P(?:(\d+)D)?(?:T(?:(\d+)H)?(?:(\d+)M)?(?:([\d.]+)S)?)?$")


def _duration_s(cell: str) -> float:
    """An ISO 8601 duration as the CLI prints a sim_time (PT16.97S, P0D, PT1M2.5S, -PT0.09S before run step 0), in s."""
    m = ISO_DURATION.match(cell)
    assert m, f"not a duration: {cell!r}"
    sign = -1.0 if m.group(1) else 1.0
    d, h, mi, sec = (float(g) if g else 0.0 for g in m.groups()[1:])
    return sign * (((d * 24 + h) * 60 + mi) * 60 + sec)


def series(path: Path) -> dict[str, list[tuple[float, float]]]:
    """Entity path -> (sim_time in s, Scalars value) of every row, in file order."""
    out = subprocess.run(
        [RERUN, "rrd", "print", "-vvv", str(path)], capture_output=True, text=True, timeout=600, check=True
    ).stdout
    values: dict[str, list[tuple[float, float]]] = defaultdict(list)
    entity = None
    col = t_col = None
    for line in out.splitlines():
        m = CHUNK.match(line)
        if m:
            entity, col, t_col = m.group(2), None, None
            continue
        if entity is None or not line.startswith("│ │"):
            continue
        cells = [c.strip() for c in line.strip("│ ").split("┆")]
        if col is None and "Scalars:scalars" in cells:
            col = cells.index("Scalars:scalars")
            t_col = cells.index("sim_time") if "sim_time" in cells else None
        elif col is not None and cells[0].startswith("row_"):
            t = _duration_s(cells[t_col]) if t_col is not None else math.nan
            values[entity].append((t, float(cells[col].strip("[]"))))
    return dict(values)


STORE_ID = re.compile(r'StoreId\(\s*Recording,\s*"[^"]*",\s*"([^"]+)",')


def recording_ids(path: Path) -> set[str]:
    """The recording ids in the file, from the CLI's print of its store info."""
    out = subprocess.run([RERUN, "rrd", "print", str(path)], capture_output=True, text=True, timeout=300).stdout
    return set(STORE_ID.findall(out))
