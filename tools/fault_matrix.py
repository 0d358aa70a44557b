#!/usr/bin/env python3
"""Write docs/faults.md, the fault matrix, from real rig runs of configs/scenarios/faults/.

    .venv/bin/python tools/fault_matrix.py [--check] [--keep DIR]

Each scenario runs through `hilrig run --mode lockstep` (processes on a bus of their
own, the conductor scheduling the fault, the owning node injecting it) and the table is
read from each run's metrics.json `faults` section. Lockstep is deterministic, so the
table is too: with --check it writes nothing and exits 1 when docs/faults.md is not what
the runs give now, or when a run did not pass.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

from hilrig.bus import LOOPBACK_ADDRESS, loopback_bus

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "faults.md"
SCENARIOS = ROOT / "hilrig" / "configs" / "scenarios" / "faults"

HEAD = """# Fault matrix

Written by `tools/fault_matrix.py` from real lockstep runs of `configs/scenarios/faults/`
(one fault each, at t = 3 s of a 6 s run of the paper's plant at 100 Hz); a test fails
when it is stale. Each fault is scheduled by the conductor and injected by the node that
owns what it faults. Times are from the fault's start (detection) or end (recovery); the
errors are |true yaw - reference|, during the fault and from 1 s after its end.

The controller's rule (firmware_model/failsafe.py), the same as the platform's watchdog:
a loss of up to 30 ms (the watchdog time) is held, the law frozen, and released without a
bump; a longer loss latches the failsafe, a ramp to trim at 20 deg/s, until re-armed.

"""
COLUMNS = (
    "scenario",
    "fault",
    "target",
    "injected by",
    "detected by",
    "detection, ms",
    "reaction",
    "recovery, ms",
    "release step, deg",
    "worst error during, deg",
    "worst error after, deg",
    "run",
)
HEAD += "| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS) + "\n"

TAIL = """
**What is not detected, and why.** The controller's guard checks the two yaw sensors
against each other (firmware_model/frozen.py: the angle's change against the gyro's
integral over 10 periods, and both frozen while the command moves) and the servo's
feedback against its commands (firmware_model/servo_check.py). What neither can tell
stays invisible with this sensor set: a bias that was there from the start, or noise
within the check's threshold (the robustness campaign's gyro, bias up to 0.5 deg/s and
noise 0.1 deg/s, raises no alarm: docs/generated/frozen_false_alarms.json); a sensor stuck
while the platform barely moves (`angle_stuck`: 0.24 deg/s at 3 s, under the 2.3 deg/s
the check needs, and harmless there); a servo whose narrowed travel the commands never
reach (`servo_saturated`). Both checks are fitted to the platform the scenario declares
(its servo's delay, lag, slew limit and travel; its sensors' resolution, noise, bias and
rate), so a healthy platform raises no alarm; what it does not declare, it must not do.
A frame duplicated with its counter repeated is ignored by
E2E, so there is nothing to react to. A short loss of commands is held by the platform's
watchdog without a failsafe; a loss past 30 ms latches it (`command_drop_long`), and the
controller, seeing its servo at failsafe, holds and then latches its own. A detection is
held (the law frozen) and released once the sensors agree or the servo follows again;
held past 0.5 s (`failsafe.detection_hold_s`), it latches (docs/decisions.md, decision 3).

**What each kind covers.** The E2E counter is disturbed as CANoe does it: frozen
(`counter_freeze`), offset (`counter_skip`), set to a value (`counter_value`) and random
(`counter_random`, where a draw within the receiver's max delta passes as frames lost, and
its data, being genuine, is used). A reordered frame comes from the past and is stale
(`sensor_reorder`); a reordered command for another step is dropped by the platform
(`command_reorder`). Delay and jitter are on the command path (`command_delay`): a late
Sensor frame is, to the controller, a loss (its timer runs the step without it), which the
drop faults cover. A NaN cannot reach the bus: the DBC's signals are scaled integers, so
a broken sensor shows as garbage or out-of-range values, and the controller's guard
refuses a NaN as well (tests/test_faults.py).

**What needs a real bus.** vcan and udp_multicast have no bitrate and no arbitration: a
babbling node (`bus_babble`) and a load step (`bus_load_step`, 1111 frames a second for 30 %
of 500 kbit/s) delay no frame there, so the matrix shows only that every node ignores what
it does not listen to. Starved lower-priority IDs, and the rig's frames waiting behind the
load, show only on a real bus; the same scenarios run there through `--bus`. Error
frames (`bus_error_frames`) are counted by every node, but on these transports they are
frames like any other: error-passive and bus-off are states only a real adapter shows,
and `hilrig probe` reads them where python-can reports them.
"""


def _cell(v: object, spec: str = ".1f", scale: float = 1.0) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return format(v * scale, spec)
    return str(v)


def run_one(path: Path, out: Path, port: int) -> tuple[list[str], str | None]:
    """One scenario's lockstep run on a udp_loopback bus of its own: its table rows, and its failure."""
    out.mkdir(parents=True, exist_ok=True)
    bus = out / "bus.yaml"
    bus.write_text(yaml.safe_dump(loopback_bus(port).model_dump(mode="json")))
    argv = [sys.executable, "-m", "hilrig", "run", str(path), "--mode", "lockstep", "--no-monitor", "--bus", str(bus)]
    r = subprocess.run(
        [*argv, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    metrics = out / "metrics.json"
    if not metrics.exists():
        return [], f"{path.stem}: no metrics.json (exit {r.returncode}): {r.stderr[-400:]}"
    m = json.loads(metrics.read_text())
    failure = f"{path.stem}: exit {r.returncode}: {'; '.join(m.get('verdict_reasons', []))}" if r.returncode else None
    rows = [
        "| "
        + " | ".join(
            [
                f"`{path.stem}`",
                f["kind"],
                f["target"],
                f["owner"],
                _cell(f["detected_by"]) if f["detected"] else "not detected",
                _cell(f["detection_s"], ".0f", 1000),
                f["reaction"],
                _cell(f["recovery_s"], ".0f", 1000),
                _cell(f["release_step_deg"], ".4f"),
                _cell(f["worst_error_during_deg"], ".3f"),
                _cell(f["worst_error_after_deg"], ".3f"),
                m["verdict"],
            ]
        )
        + " |"
        for f in m["faults"]
    ]
    return rows, failure


def free_ports(n: int) -> list[int]:
    """*n* distinct UDP ports free now: held open together while the kernel picks them."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind((LOOPBACK_ADDRESS, 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def run_all(keep: Path) -> tuple[list[str], list[str]]:
    """Every scenario's run, as many at once as there are CPUs: lockstep's results do not depend on time."""
    paths = sorted(SCENARIOS.glob("*.yaml"))
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        results = list(pool.map(run_one, paths, [keep / p.stem for p in paths], free_ports(len(paths))))
    rows = [row for r, _ in results for row in r]
    return rows, [f for _, f in results if f]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--keep", type=Path, help="keep the run directories here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows, failures = run_all(args.keep or Path(tmp))
    text = HEAD + "\n".join(rows) + "\n" + TAIL
    for f in failures:
        print(f"fault run failed: {f}", file=sys.stderr)
    if args.check:
        if not OUT.exists() or OUT.read_text() != text:
            print(f"{OUT} is stale: run tools/fault_matrix.py", file=sys.stderr)
            return 1
        return 1 if failures else 0
    OUT.write_text(text)
    print(f"wrote {OUT} ({len(rows)} faults)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
