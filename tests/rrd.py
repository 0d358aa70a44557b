"""Reading a saved .rrd back with the rerun CLI (`rerun rrd verify`, `rerun rrd print -vvv`)."""

from __future__ import annotations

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
    out = subprocess.run(
        [RERUN, "rrd", "print", "-vvv", str(path)], capture_output=True, text=True, timeout=600, check=True
    ).stdout
    values: dict[str, list[float]] = defaultdict(list)
    entity = None
    col = None
    for line in out.splitlines():
        m = CHUNK.match(line)
        if m:
            entity, col = m.group(2), None
            continue
        if entity is None or not line.startswith("│ │"):
            continue
        cells = [c.strip() for c in line.strip("│ ").split("┆")]
        if col is None and "Scalars:scalars" in cells:
            col = cells.index("Scalars:scalars")
        elif col is not None and cells[0].startswith("row_"):
            values[entity].append(float(cells[col].strip("[]")))
    return dict(values)
