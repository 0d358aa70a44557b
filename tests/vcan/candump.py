"""Reading a `candump -L` capture and checking it against the DBC through cantools."""

from __future__ import annotations

import itertools
import re
import statistics
from dataclasses import dataclass, field
from pathlib import Path

import cantools
import e2e.p01

from hilrig.protocol import DBC_PATH

LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3,8})#([0-9A-Fa-f]*)$")


@dataclass(frozen=True)
class CapturedFrame:
    t: float
    interface: str
    frame_id: int
    data: bytes
    extended: bool  # candump -L writes a 29-bit ID as 8 hex digits, an 11-bit one as 3


def read_capture(path) -> list[CapturedFrame]:
    frames = []
    with open(path) as fh:
        lines = fh.read().splitlines()
    for line in lines:
        m = LINE.match(line.strip())
        assert m, f"not a candump -L line: {line!r}"
        frames.append(CapturedFrame(float(m[1]), m[2], int(m[3], 16), bytes.fromhex(m[4]), len(m[3]) == 8))
    return frames


@dataclass
class CaptureReport:
    counts: dict[str, int]
    #: Each message's first-to-last span over its frames' intervals: its rate on the wire, which
    #: a node on a fixed time grid keeps even when a slow guest wakes it late and it catches up.
    mean_interval_s: dict[str, float]
    median_interval_s: dict[str, float]
    crc_failures: int
    counter_breaks: int
    out_of_range: list[str]
    unknown_ids: set[int]
    #: Each message's intervals at the 10th, 50th and 90th percentile: what a failed median looked like.
    interval_spread_s: dict[str, tuple[float, ...]] = field(default_factory=dict)
    #: Each message's capture timestamps, in order.
    times: dict[str, list[float]] = field(default_factory=dict)
    #: The Step signal of each frame of the messages that have one, in capture order.
    steps: dict[str, list[int]] = field(default_factory=dict)

    def mean_interval_within(self, name: str, start: float, end: float) -> float:
        """Message *name*'s mean interval over its frames captured from *start* to *end* (first-to-last span)."""
        ts = [t for t in self.times[name] if start <= t <= end]
        assert len(ts) > 2, f"{len(ts)} {name} frames from {start} to {end}"
        return (ts[-1] - ts[0]) / (len(ts) - 1)


#: The counter signals these DBCs use: hilrig's E2E counter, a rig's bare alive counter.
COUNTERS = ("Counter", "Alive")


def check_capture(frames: list[CapturedFrame], dbcs: tuple[Path, ...] = (DBC_PATH,)) -> CaptureReport:
    """Decode every frame with cantools and check E2E and ranges, independently of hilrig's codec.

    *dbcs*: every DBC on the bus (hilrig's, and a rig's own), frames keyed by (ID, 29-bit).
    """
    by_id = {
        (m.frame_id, bool(m.is_extended_frame)): m for p in dbcs for m in cantools.database.load_file(str(p)).messages
    }
    times: dict[str, list[float]] = {}
    steps: dict[str, list[int]] = {}
    last_counter: dict[int, int] = {}
    crc_failures = counter_breaks = 0
    out_of_range: list[str] = []
    unknown: set[int] = set()
    for f in frames:
        msg = by_id.get((f.frame_id, f.extended))
        if msg is None:
            unknown.add(f.frame_id)
            continue
        sig = msg.decode(f.data, decode_choices=False)
        times.setdefault(msg.name, []).append(f.t)
        names = {s.name for s in msg.signals}
        if "Step" in names:
            steps.setdefault(msg.name, []).append(int(sig["Step"]))
        if "CRC" in names and not e2e.p01.e2e_p01_check(bytearray(f.data), f.frame_id):
            crc_failures += 1
        for counter in (c for c in COUNTERS if c in names):
            modulo = int(msg.get_signal_by_name(counter).maximum) + 1  # the DBC's range: 0..14, 0..15, 0..255
            prev = last_counter.get(f.frame_id)
            if prev is not None and (sig[counter] - prev) % modulo != 1:
                counter_breaks += 1
            last_counter[f.frame_id] = sig[counter]
        for s in msg.signals:
            v = sig[s.name]
            if s.minimum is not None and not s.minimum <= v <= s.maximum:
                out_of_range.append(f"{msg.name}.{s.name}={v}")
    means = {n: (ts[-1] - ts[0]) / (len(ts) - 1) for n, ts in times.items() if len(ts) > 2}
    intervals = {
        n: statistics.median([b - a for a, b in itertools.pairwise(ts)]) for n, ts in times.items() if len(ts) > 2
    }
    spread = {
        n: tuple(statistics.quantiles([b - a for a, b in itertools.pairwise(ts)], n=10)[i] for i in (0, 4, 8))
        for n, ts in times.items()
        if len(ts) > 10
    }
    return CaptureReport(
        {n: len(ts) for n, ts in times.items()},
        means,
        intervals,
        crc_failures,
        counter_breaks,
        out_of_range,
        unknown,
        spread,
        times,
        steps,
    )


@dataclass(frozen=True)
class Replies:
    """How one message's frames answer another's, matched by their Step signal (see match_replies)."""

    answered: int  # replies that named a request's step, in the requests' order
    orphans: int  # replies whose step no request after the last one answered had
    #: Requests after the first answered one and before the last, that no reply named.
    unanswered: int
    #: Requests from the first answered one to the end of the capture.
    from_first: int


def match_replies(rep: CaptureReport, request: str, reply: str) -> Replies:
    """Match each *reply* frame to the next *request* frame with its Step, in capture order.

    By step, not by time: a reply can precede its request on the wire (a controller whose
    timer gave up on a late sample sends its step's command before the sample comes).
    A reply whose step is not among the requests still ahead is an orphan.
    """
    requests, replies = rep.steps.get(request, []), rep.steps.get(reply, [])
    at = first = None  # the index of the last request answered, and of the first
    answered = orphans = unanswered = 0
    for step in replies:
        start = 0 if at is None else at + 1
        k = next((i for i in range(start, len(requests)) if requests[i] == step), None)
        if k is None:
            orphans += 1
            continue
        if at is None:
            first = k
        else:
            unanswered += k - at - 1
        at, answered = k, answered + 1
    return Replies(answered, orphans, unanswered, 0 if first is None else len(requests) - first)


PROBE = "7FF#"  # not in the DBC: a frame to see that candump is listening before the run starts


class Candump:
    """`candump -L IFACE` into a file, started only once it is seen to receive."""

    def __init__(self, path, interface: str = "vcan0") -> None:
        self.path, self.interface = path, interface

    def __enter__(self) -> Candump:
        import select
        import subprocess
        import threading

        self._proc = subprocess.Popen(["candump", "-L", self.interface], stdout=subprocess.PIPE, text=True)
        out = self._proc.stdout
        assert out is not None
        for _ in range(100):
            subprocess.run(["cansend", self.interface, PROBE], check=True)
            ready, _, _ = select.select([out], [], [], 0.2)
            if ready and "7FF#" in out.readline():
                break
        else:
            raise AssertionError("candump did not see the probe frame")
        self._fh = open(self.path, "w")

        def copy() -> None:
            for line in out:
                if " 7FF#" not in line:
                    self._fh.write(line)

        self._thread = threading.Thread(target=copy, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        import signal

        self._proc.send_signal(signal.SIGINT)
        self._proc.wait(timeout=10)
        self._thread.join(timeout=10)
        self._fh.close()
