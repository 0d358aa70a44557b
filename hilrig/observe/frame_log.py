"""Reading a run's frame log back: the audit a third party would do, and the platform's share of the trace.

The log is candump -L text, written by the listen-only logger node; python-can,
can-utils and cantools all read it.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np

from hilrig.errors import FrameLogError
from hilrig.protocol import Codec
from hilrig.protocol.binding import Binding, frame_key, hilrig_binding, values_of
from hilrig.protocol.decoding import FrameDecoder, is_end_of_run
from hilrig.protocol.steps import RunStart, StepClock, StreamSteps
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


@dataclass(frozen=True)
class LogAudit:
    """A frame log decoded as a third party would: its frames, its counter breaks and what they were."""

    logged: int = 0
    log_gaps: int = 0
    log_errors: int = 0
    #: "Message:STATUS" -> count, for each frame whose counter or CRC did not follow: names the message.
    anomalies: dict[str, int] = field(default_factory=dict)


def audit_frame_log(path: Path, binding: Binding | None = None) -> LogAudit:
    """Decode a frame log with the DBC (and a binding's) and check every counter, as a third party would."""
    if not path.exists():
        return LogAudit()
    dec = FrameDecoder(binding)
    errors = 0
    try:
        for msg in read_frame_log(path):
            dec.decode(msg)
    except FrameLogError:
        errors += 1
    health = dec.tally
    return LogAudit(
        logged=health.received + health.undecodable,
        log_gaps=health.unhealthy,
        log_errors=errors + health.undecodable,
        anomalies=dict(health.anomalies),
    )


def plant_share_from_log(
    path: Path, first_raw: int, binding: Binding | None = None
) -> tuple[dict[str, np.ndarray], int]:
    """An outside platform's share of the trace, from what it put on the bus.

    A platform that is not ours writes no trace, but its sensor frames and the commands
    answering them are in the log (in its own DBC, through *binding*). Its truth is
    unknown, so true_angle and true_rate read NaN and tracking is judged on the sensors.
    Steps are counted from the first sensor frame in the log as the nodes count them
    (hilrig.protocol.steps); the run's first step is the first after the conductor's
    START whose 8-bit step is *first_raw*.
    """
    b = binding or hilrig_binding()
    codec = Codec(binding=b)
    stream = StreamSteps(b.stream.step)
    start = RunStart(stream.counted)
    cmd, fb = b.servo_command, b.servo_feedback
    bound = {frame_key(m): m for m in b.messages.values()}
    run_control = (int(MessageId.RunControl), False)
    rows: dict[int, list[float]] = {}
    commands: dict[int, float] = {}
    feedback: dict[int, float] = {}
    latest: dict[str, float] = {}
    clock = StepClock()
    started = False
    first: int | None = None  # step 0 can be the run's first (a log begun at START)
    if not path.exists():
        return {}, 0
    for msg in read_frame_log(path):
        if is_end_of_run(msg):
            break
        key = (msg.arbitration_id, msg.is_extended_id)
        if key != run_control and key not in bound:
            continue
        try:
            f = codec.decode(msg, check_sequence=False)
        except ValueError:
            continue
        if not f.status.valid:
            continue
        if key == run_control:
            if int(f["Command"]) == RunControlCommand.START:
                started = True
                start.started(int(f["Arg"]))
            continue
        m = bound[key]
        latest.update(values_of(b, dict(f.signals), m.name))
        if m.name == b.stream.name:
            raw = stream.next_raw(f.signals, 0, start)
            k = clock.advance(raw)
            rows[k] = [float(k), latest.get("yaw_angle", NAN), latest.get("yaw_rate", NAN)]
            if started and raw == first_raw and first is None:
                first = k
            continue
        # A frame with no step of its own belongs to the last sensor frame's step.
        k = clock.near(int(f[m.step])) if m.step else clock.current
        if m.name == cmd.message.name and "servo_command" in latest:
            commands[k] = latest["servo_command"]
        if fb is not None and m.name == fb.message.name and "servo_feedback" in latest:
            feedback[k] = latest["servo_feedback"]
    steps = sorted(rows)
    if not steps:
        return {}, 0
    a = np.array([rows[s] for s in steps], dtype=float)
    cmd_col = _held(commands, steps)
    pos = _held(feedback, steps)
    share = {
        "step": a[:, 0],
        "t": a[:, 0],
        "angle": a[:, 1],
        "rate": a[:, 2],
        "true_angle": np.full(len(steps), NAN),
        "true_rate": np.full(len(steps), NAN),
        "command": cmd_col,
        "servo_position": pos,
        "disturbance": np.full(len(steps), NAN),
    }
    return share, first or 0


def _held(values: dict[int, float], steps: list[int]) -> np.ndarray:
    """*values* by step, a step without one holding the last before it (NaN before the first).

    A servo acts on its last command until the next lands, and a feedback reading stands
    until the next. A command whose message carries no step belongs to the sensor frame
    before it in the log, as the platform takes it; on a loaded host a step can have none:
    the controller's timer ran the step before its late sensor frame came, and that frame
    went unanswered (a reproduction under load: the frame 8 ms late, the timer's command
    2 ms before it), or a command was held up past the next sensor frame. The step ran on
    the command before.
    """
    out = np.full(len(steps), NAN)
    last = NAN
    for i, s in enumerate(steps):
        last = values.get(s, last)
        out[i] = last
    return out


def sensor_gaps_s(path: Path) -> list[float]:
    """The gaps between consecutive Sensor frames in a frame log: one lockstep step each.

    Read from the log's receive timestamps, so process start-up, which a run's wall time
    includes, is left out.
    """
    times = [m.timestamp for m in read_frame_log(path) if m.arbitration_id == MessageId.Sensor]
    return [b - a for a, b in itertools.pairwise(times)]
