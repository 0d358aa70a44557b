"""Reading a run's frame log back: the audit a third party would do, and the platform's share of the trace.

The log is candump -L text, written by the listen-only logger node; python-can,
can-utils and cantools all read it.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import can
import numpy as np

from hilrig.protocol import Codec
from hilrig.protocol.decoding import FrameDecoder, is_end_of_run
from hilrig.protocol.steps import StepClock
from hilrig.protocol.vocabulary import MessageId, RunControlCommand

NAN = float("nan")


def audit_frame_log(path: Path) -> dict[str, int]:
    """Decode a frame log with the DBC and check every counter, as a third party would."""
    out = {"logged": 0, "log_gaps": 0, "log_errors": 0}
    if not path.exists():
        return out
    dec = FrameDecoder()
    try:
        for msg in can.LogReader(str(path)):
            dec.decode(msg)
    except (OSError, ValueError):
        out["log_errors"] += 1
    health = dec.tally
    out["logged"] = health.received + health.undecodable
    out["log_gaps"] = health.unhealthy
    out["log_errors"] += health.undecodable
    return out


def plant_share_from_log(path: Path, first_raw: int) -> tuple[dict[str, np.ndarray], int]:
    """An outside platform's share of the trace, from what it put on the bus.

    A platform that is not ours writes no trace, but its Sensor frames and the commands
    answering them are in the log. Its truth is unknown, so true_angle and true_rate read
    NaN and tracking is judged on the sensors. Steps are counted from the first Sensor
    frame in the log; the run's first step is the first Sensor frame after the
    conductor's START whose 8-bit step is *first_raw*.
    """
    codec = Codec()
    rows: dict[int, list[float]] = {}
    commands: dict[int, float] = {}
    feedback: dict[int, float] = {}
    clock = StepClock()
    started = False
    first = 0
    if not path.exists():
        return {}, 0
    for msg in can.LogReader(str(path)):
        if is_end_of_run(msg):
            break
        mid = msg.arbitration_id
        if mid not in (MessageId.Sensor, MessageId.ServoCommand, MessageId.ServoFeedback, MessageId.RunControl):
            continue
        try:
            f = codec.decode(msg, check_sequence=False)
        except ValueError:
            continue
        if not f.status.valid:
            continue
        if mid == MessageId.RunControl:
            if int(f["Command"]) == RunControlCommand.START:
                started = True
            continue
        raw = int(f["Step"])
        if mid == MessageId.Sensor:
            k = clock.advance(raw)
            rows[k] = [float(k), f["YawAngle"], f["YawRate"]]
            if started and raw == first_raw and not first:
                first = k
        elif mid == MessageId.ServoCommand:
            commands[clock.near(raw)] = f["Command"]
        else:
            feedback[clock.near(raw)] = f["Position"]
    steps = sorted(rows)
    if not steps:
        return {}, 0
    a = np.array([rows[s] for s in steps], dtype=float)
    cmd = np.array([commands.get(s, NAN) for s in steps])
    pos = np.array([feedback.get(s, NAN) for s in steps])
    share = {
        "step": a[:, 0],
        "t": a[:, 0],
        "angle": a[:, 1],
        "rate": a[:, 2],
        "true_angle": np.full(len(steps), NAN),
        "true_rate": np.full(len(steps), NAN),
        "command": cmd,
        "servo_position": pos,
        "disturbance": np.full(len(steps), NAN),
    }
    return share, first


def sensor_gaps_s(path: Path) -> list[float]:
    """The gaps between consecutive Sensor frames in a frame log: one lockstep step each.

    Read from the log's receive timestamps, so process start-up, which a run's wall time
    includes, is left out.
    """
    times = [m.timestamp for m in can.LogReader(str(path)) if m.arbitration_id == MessageId.Sensor]
    return [b - a for a, b in itertools.pairwise(times)]
