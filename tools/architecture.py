#!/usr/bin/env python3
"""Writes docs/architecture.md: which process sends which frame at which rate, from the DBC.

    .venv/bin/python tools/architecture.py [--check]

With --check it writes nothing and exits 1 when the file is not what it would write.
"""

from __future__ import annotations

import argparse
import sys

from hilrig.paths import PROJECT_DIR
from hilrig.protocol import Codec

OUT = PROJECT_DIR / "docs" / "architecture.md"

PROCESSES = {
    "PLANT": "plant emulator (`hilrig plant`), or the real platform's sensor node and servo",
    "CONTROLLER": "controller (`hilrig controller`), or a controller ECU",
    "CONDUCTOR": "conductor (`hilrig conductor`): the test sequencer",
    "OPERATOR": "an operator's shell (`hilrig arm`, `hilrig estop`)",
    "MONITOR": "listen-only: logger (`hilrig log`) and Rerun monitor (`hilrig monitor`)",
}

#: The layers, lowest first: a module imports only from its own layer or below
#: (tests/test_layers.py holds every import to it, those inside functions too).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("firmware_model",),
    ("hilrig", "hilrig.errors", "hilrig.paths", "hilrig.timing", "hilrig.udp_filter", "hilrig.udp_loopback"),
    ("hilrig.bus", "hilrig.protocol", "hilrig.vcan", "hilrig.doctor"),
    ("hilrig.model", "hilrig.faults", "hilrig.scenario", "hilrig.safety"),
    ("hilrig.observe", "hilrig.core"),
    ("hilrig.verdict",),
    ("hilrig.offline", "hilrig.nodes", "hilrig.rig"),
    ("hilrig.run",),
    ("hilrig.campaign", "hilrig.perf"),
    ("hilrig.cli", "hilrig.__main__"),
)


def layers_table() -> list[str]:
    rows = ["## Layers", "", "Lowest first: a module imports only from its own layer or one below.", ""]
    rows += ["| layer | packages |", "| --- | --- |"]
    rows += [f"| {i} | {', '.join(f'`{m}`' for m in layer)} |" for i, layer in enumerate(LAYERS)]
    return [*rows, ""]


TOUR = """## A tour of the layout

| package | what it holds |
| --- | --- |
| `firmware_model/` | the controllers as firmware: deterministic, fixed-step, no I/O |
| `hilrig/model/` | the platform as physics: yaw dynamics (24), servo, sensors, disturbance, reference |
| `hilrig/core.py` | the one closed loop, `PlantLoop.step`: read the sensors, let the controller update (in process or over CAN), write the command; the clock is passed in |
| `hilrig/safety.py` | arming, the command watchdog, peer loss and the deadline policy, as state machines with no I/O |
| `hilrig/protocol/` | the DBC, its codec with E2E Profile 1, the vocabulary generated from it, frame health, step unwrapping |
| `hilrig/nodes/` | one module per process; each talks through a `Port` (what it reads, what it sent, frame health) |
| `hilrig/verdict/` | the nodes' typed reports and evidence files, the miss attribution, the checks and fault checks: what the conductor and the supervisor judge by |
| `hilrig/run/` | `hilrig run`'s supervisor (starts, watches, stops, merges), JUnit, provenance, the runs' report |
| `hilrig/observe/` | the trace and its per-node shares, the frame-log audit, Rerun channels and recorder, replay, figures |
| `hilrig/offline/` | `hilrig sim` and the tools' batch runs: the same `PlantLoop` with the controller called in process |
| `hilrig/cli/` | argument parsing, one module per subcommand |
| `hilrig/udp_loopback.py` | the default bus: python-can's udp_multicast confined to this host, as a python-can plugin |
| `hilrig/faults/` | fault specs as scenarios write them, and the injectors each owning node runs |
| `hilrig/campaign/` | campaigns (cases, the process-pool and Dask runners, Parquet tables), the fair tuning, their report |
| `hilrig/rig/` | meeting a real rig's bus: which buses are real, the listen-only probe and the operator's consent before arming |

In lockstep the emulator's clock advances only when the command for step k arrives; the
conductor keeps the reference up to 64 steps ahead, so it is never on that critical
path. In real time the emulator streams from start-up on the wall clock, and the
conductor sends each reference three steps ahead of the sensor frame it follows.
"""


def render() -> str:
    db = Codec().db
    lines = [
        "# Architecture: processes and frames",
        "",
        "Generated from `hilrig/protocol/hilrig.dbc` by `tools/architecture.py`; a test fails when it is stale.",
        "",
        "## Processes",
        "",
        "| DBC node | process |",
        "| --- | --- |",
    ]
    lines += [f"| {node.name} | {PROCESSES.get(node.name, '')} |" for node in db.nodes]
    lines += [
        "",
        "## Frames",
        "",
        "Cycle times are the DBC's `GenMsgCycleTime`, at the paper's 100 Hz; the cyclic control-path",
        "frames follow the scenario's `sample_time`.",
        "",
        "| ID | message | sent by | read by | cycle | protection | note |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        readers = sorted({r for s in m.signals for r in s.receivers})
        names = {s.name for s in m.signals}
        protection = "E2E P01 (CRC + counter)" if "CRC" in names else "alive counter" if "Counter" in names else "none"
        attrs = m.dbc.attributes if m.dbc else {}
        emulator_only = "EmulatorOnly" in attrs and attrs["EmulatorOnly"].value == 1
        cycle = f"{m.cycle_time} ms" if m.cycle_time else "on event"
        note = "emulator only" if emulator_only else ""
        lines.append(
            f"| 0x{m.frame_id:03X} | {m.name} | {', '.join(m.senders)} | {', '.join(readers)} | {cycle} |"
            f" {protection} | {note} |"
        )
    return "\n".join(lines) + "\n\n" + TOUR + "\n" + "\n".join(layers_table())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    text = render()
    if args.check:
        if not OUT.exists() or OUT.read_text() != text:
            print(f"{OUT} is stale: run tools/architecture.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
