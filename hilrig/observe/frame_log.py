"""Reading a run's frame log back: the audit a third party would do, and the platform's share of the trace.

The log is candump -L text, written by the listen-only logger node; python-can,
can-utils and cantools all read it.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path

import can
import numpy as np

from hilrig.errors import FrameLogError
from hilrig.protocol import Codec
from hilrig.protocol.decoding import FrameDecoder, is_end_of_run
from hilrig.protocol.steps import StepClock
from hilrig.protocol.vocabulary import MessageId, RunControlCommand

NAN = float("nan")
FORMATS = "candump -L text (.log), Vector ASC (.asc), BLF (.blf), CSV (.csv), PEAK TRC (.trc), MF4 (.mf4)"


def read_frame_log(path: str | Path) -> Iterator[can.Message]:
    """The frames of a log, or a FrameLogError that names the file and the formats hilrig reads.

    python-can's readers pick the format by suffix and raise whatever their parser meets on
    a binary or truncated file (UnicodeDecodeError, struct.error, ValueError, ...): here
    that becomes one error with the file, the frame it stopped at and the fix.
    """
    p = Path(path)
    if not p.is_file():
        raise FrameLogError(f"{p}: no such frame log")
    n = 0
    try:
        for msg in can.LogReader(str(p)):
            n += 1
            yield msg
    except Exception as exc:
        where = f"after {n} frames" if n else "at its start"
        raise FrameLogError(
            f"{p}: not a frame log hilrig can read ({type(exc).__name__} {where}: {exc}). It reads {FORMATS},"
            " chosen by the file's suffix; convert others with `python -m can.logconvert`."
        ) from None
    if n == 0 and p.stat().st_size > 0:
        raise FrameLogError(
            f"{p}: no frame could be read from it ({p.stat().st_size} bytes). hilrig reads {FORMATS},"
            " chosen by the file's suffix: is the suffix the file's format?"
        )


def audit_frame_log(path: Path) -> dict[str, int]:
    """Decode a frame log with the DBC and check every counter, as a third party would."""
    out = {"logged": 0, "log_gaps": 0, "log_errors": 0}
    if not path.exists():
        return out
    dec = FrameDecoder()
    try:
        for msg in read_frame_log(path):
            dec.decode(msg)
    except FrameLogError:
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
    for msg in read_frame_log(path):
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
    times = [m.timestamp for m in read_frame_log(path) if m.arbitration_id == MessageId.Sensor]
    return [b - a for a, b in itertools.pairwise(times)]
