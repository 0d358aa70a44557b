"""A node's end of the bus: the frames it reads, the frames it sent, and the health of what it got.

Every node talks through one Port, so three rules live in one place:
- it reads only the IDs it listens to (in the kernel on SocketCAN, here elsewhere);
- it never acts on a frame that fails to decode or fails its E2E check, and counts it;
- it logs what it sent, by message: a frame on the bus carries no sender, so this log is
  what shows that every node sends only what the DBC says it transmits.
"""

from __future__ import annotations

import time
from collections import Counter, deque
from collections.abc import Collection, Iterator, Mapping, Sequence

import can

from hilrig.bus import BusConfig, FrameKey, enlarge_receive_buffer, open_bus
from hilrig.errors import ProtocolError
from hilrig.nodes.runqueue import Mark, RunQueue
from hilrig.protocol import Codec, Frame
from hilrig.protocol.health import FrameHealth

#: What every node acts on before anything queued with it.
URGENT = frozenset({"EmergencyStop"})
#: Frames one drain reads at most (a few ms here): a flood cannot hold a node there, and an
#: E-stop behind more is found by the next recv's.
DRAIN_MAX = 256
#: Run-queue marks kept (Port.mark_before): one before each read, several reads a period.
MARKS = 64


class Port:
    def __init__(
        self,
        bus_cfg: BusConfig,
        codec: Codec,
        listens: Collection[int | FrameKey],
        large_buffer: bool = False,
        probe: RunQueue | None = None,
    ) -> None:
        """*listens*: the frames it reads, as (ID, extended), or a bare ID for an 11-bit one.

        *probe*: marked before each read from the bus; mark_before() finds the one before a frame came.
        """
        self.codec = codec
        self.accept: frozenset[FrameKey] = frozenset(
            (int(i), False) if isinstance(i, int) else (int(i[0]), bool(i[1])) for i in listens
        )
        self.health = FrameHealth()
        self.sent: dict[str, int] = {}
        self.probe = probe
        self._marks: deque[Mark] = deque(maxlen=MARKS)
        #: Messages recv returns before any frame queued with them.
        self.urgent: frozenset[str] = URGENT
        #: Messages whose frames are returned even when their E2E check fails (status not
        #: valid): lockstep must step past a cycle whose frame came but cannot be used.
        self.pass_invalid: frozenset[str] = frozenset()
        #: Frames kept unread until the node asks for them (decode_deferred): what it needs
        #: only once the run is over costs it no decoding while the loop runs.
        self.defer: frozenset[FrameKey] = frozenset()
        self._deferred: list[can.Message] = []
        #: Frames already read (drained), returned by recv in the order they came; urgent ones apart, first.
        self._ahead: deque[Frame] = deque()
        self._urgent: deque[Frame] = deque()
        self._waiting: Counter[str] = Counter()  # of _ahead, by message
        self.bus: can.BusABC = open_bus(bus_cfg, filters=self.accept)
        if large_buffer:
            enlarge_receive_buffer(self.bus)  # falling behind must cost time, never frames

    def send(self, name: str, signals: Mapping[str, float]) -> None:
        """Encode one frame of message *name* and send it."""
        self.transmit(name, (self.codec.encode(name, signals),))

    def transmit(self, name: str, frames: Sequence[can.Message]) -> None:
        """Send frames of message *name* already encoded (and perhaps broken by a fault)."""
        for m in frames:
            self.bus.send(m)
        self.sent[name] = self.sent.get(name, 0) + len(frames)

    def mark_before(self, t: float) -> Mark | None:
        """The last run-queue mark taken at or before host time *t* (else the oldest kept); None without a probe."""
        before = [m for m in self._marks if m.t <= t]
        return before[-1] if before else (self._marks[0] if self._marks else None)

    def recv(self, timeout: float) -> Frame | None:
        """The next frame whose data may be used, within *timeout*; every frame read is counted.

        An urgent frame (an EmergencyStop, hilrig's or the rig's own) comes before any frame
        queued with it: the socket is drained and scanned first. One socket, not a second for
        the E-stop: it works on every python-can interface, and a real adapter's channel often
        cannot be opened twice. Frames not listened to are dropped unread; undecodable frames
        and frames that fail their E2E check are counted and skipped.
        """
        if self.urgent and not self._drain():
            return self._urgent.popleft() if self._urgent else None  # more queued: checks first, then more
        if self._urgent:
            return self._urgent.popleft()
        if self._ahead:
            f = self._ahead.popleft()
            self._waiting[f.name] -= 1
            return f
        return self._read(timeout)

    def waiting(self, names: Collection[str]) -> bool:
        """Whether a frame of one of *names* was read and waits for recv (no look at the socket)."""
        return any(self._waiting[n] > 0 for n in names)

    def ready(self, names: Collection[str]) -> bool:
        """Whether a frame of one of *names* waits, read or still in the socket (a look, not a wait)."""
        self._drain()
        return self.waiting(names)

    def queued(self, name: str) -> bool:
        """Whether a frame of message *name* whose data may be used is already waiting, unread.

        Looks without waiting. What it reads to see is kept, and recv returns it, in the
        order it came, before anything read after it: a look changes no frame's turn.
        """
        self._drain()
        return self._waiting[name] > 0 or any(f.name == name for f in self._urgent)

    def _read(self, timeout: float) -> Frame | None:
        """The next usable frame within *timeout*; None at the timeout, even while unusable frames keep coming.

        A flood of frames that fail their check (bad CRCs on a listened ID) must not hold the
        node in here past its timeout: its loss checks run when this returns.
        """
        deadline = time.perf_counter() + max(timeout, 0.0)
        while True:
            look = self.probe.mark() if self.probe is not None else None
            wait = max(deadline - time.perf_counter(), 0.0)
            if look is not None:
                look.until = look.t + wait
                self._marks.append(look)
            msg = self.bus.recv(wait)
            if look is not None:
                look.returned = time.perf_counter()
            if msg is None:
                return None
            if (f := self._accept(msg)) is not None:
                return f
            if time.perf_counter() >= deadline:
                return None

    def _drain(self) -> bool:
        """What the socket holds, read into the frames ahead; whether it is empty now.

        At most DRAIN_MAX frames a call: a flood cannot hold a node here, and recv returns
        nothing but an urgent frame until a drain has emptied the socket, so an E-stop behind
        thousands of frames still comes before any of them. One run-queue mark before it: it
        waits for nothing, so no wait of it passes for a blocked one.
        """
        look = self.probe.mark() if self.probe is not None else None
        if look is not None:
            look.until = look.t
            self._marks.append(look)
        try:
            for _ in range(DRAIN_MAX):
                msg = self.bus.recv(0.0)
                if msg is None:
                    return True
                if (f := self._accept(msg)) is None:
                    continue
                if f.name in self.urgent:
                    self._urgent.append(f)
                else:
                    self._ahead.append(f)
                    self._waiting[f.name] += 1
            return False
        finally:
            if look is not None:
                look.returned = time.perf_counter()

    def _accept(self, msg: can.Message) -> Frame | None:
        """*msg*, counted, as a frame this node may use; None if it is not one."""
        if msg.is_error_frame:
            self.health.error_frames += 1
            return None
        key = (msg.arbitration_id, msg.is_extended_id)
        if key not in self.accept:
            return None
        if key in self.defer:
            self._deferred.append(msg)
            return None
        f = self._decode(msg)
        return f if f is not None and (f.status.valid or f.name in self.pass_invalid) else None

    def _decode(self, msg: can.Message) -> Frame | None:
        """*msg* decoded and counted; None (counted as undecodable) if it does not fit the DBC."""
        try:
            f = self.codec.decode(msg)
        except ProtocolError:
            self.health.undecodable += 1
            return None
        self.health.count(f.name, f.status, f.lost)
        return f

    @property
    def deferred(self) -> int:
        """How many frames are kept unread."""
        return len(self._deferred)

    def decode_deferred(self) -> Iterator[Frame]:
        """The deferred frames whose data may be used, in the order they came, each counted as recv counts it."""
        frames, self._deferred = self._deferred, []
        for msg in frames:
            f = self._decode(msg)
            if f is not None and f.status.valid:
                yield f

    def recv_batched(self, timeout: float, batch_s: float) -> Frame | None:
        """As recv, but sleeping *batch_s* between looks at the queue instead of blocking on it.

        A process blocked in recv is woken by every frame; one that sleeps is woken once a
        batch, and reads what queued meanwhile (the kernel's buffer holds it). For a node
        off the critical path, that is the difference between waking at each of the rig's
        720 frames a second and waking 100 times, on cores the control loop needs.
        """
        deadline = time.perf_counter() + max(timeout, 0.0)
        while True:
            f = self.recv(0.0)
            left = deadline - time.perf_counter()
            if f is not None or left <= 0.0:
                return f
            time.sleep(min(batch_s, left))

    def discard_backlog(self) -> None:
        """Drop the frames queued before this node listened: they describe the past.

        A heartbeat queued for seconds does not show that a peer is alive now, and a
        receive queue that overflowed meanwhile (socketcan's holds a few hundred frames)
        would show up as a counter jump in the first fresh frame.
        """
        self.health.discarded_backlog += len(self._ahead) + len(self._urgent)
        self._ahead.clear()
        self._urgent.clear()
        self._waiting.clear()
        while self.bus.recv(0.0) is not None:
            self.health.discarded_backlog += 1

    def shutdown(self) -> None:
        self.bus.shutdown()
