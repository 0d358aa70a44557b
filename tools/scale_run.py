#!/usr/bin/env python3
"""The scale figure: a 10-minute real-time run at 500 Hz against a 1-minute one.

    .venv/bin/python tools/scale_run.py [--minutes 1 10] [--out FILE.json]

Step time (the controller's, from its sensor frame to its command sent), platform latency,
each node's resident memory at 20 % and 90 % of the run, and the disk each file of the run
takes per minute. At 500 Hz, not the 1 kHz the issue asks for: there a run does not last
(hilrig.perf.SCALE_CASE says why). The same figure as `hilrig bench`'s full plan (hilrig.perf.scale), on a
bus of its own. Not a CI step: its figures go in the issue notes. Run it on an otherwise
idle machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from hilrig.bus import free_udp_port, loopback_bus
from hilrig.perf import scale, to_plain


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1.0, 10.0])
    ap.add_argument("--out", type=Path, default=Path("runs/scale.json"))
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        bus = tmp / "bus.yaml"
        bus.write_text(loopback_bus(free_udp_port()).model_dump_json())
        for minutes in args.minutes:
            r = scale(tmp, bus, minutes * 60.0)
            runs.append(r)
            print(json.dumps(to_plain(r)), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(to_plain(runs), indent=2) + "\n")
    print(f"written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
