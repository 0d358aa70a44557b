"""The loop's timing as the bus shows it: the conductor's view, the one the real-time verdict judges.

On the real rig there is no emulator to say when it sent a sensor frame and when the
command came back; there is the bus, and the conductor listening to it. So the deadline
is judged where a test sequencer on that rig would judge it: for each run step, from the
Sensor frame's arrival to the first ServoCommand answering it, both on the conductor's
socket.

**Receive timestamps, not wake-ups.** The times are the frames' own receive timestamps
(the kernel's, on SocketCAN and udp_multicast), so the conductor reading its queue once a
period, or the emulator being scheduled late to read the answer, does not add to the
response. What is left is what the controller and the transport took. A real adapter's
hardware timestamps serve as well for the response (a difference of two stamps of one
clock); a host stall is then placed by the host clock at which the frame was read.

**A command that comes before its sensor frame** answers a frame the platform sent late:
the controller, finding no sample half a period after it was due, commanded on its own
timer (hilrig.nodes.controller). The step is the platform's lateness, counted apart, and
not judged: seen here when the emulator was stalled by the host.

**A step the rig broke is not judged** (a fault on the Sensor or ServoCommand frames of
that step): the fault's own record tells what happened there, as on the emulator.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from hilrig.nodes.bounded import keep
from hilrig.protocol import Frame
from hilrig.protocol.steps import Answers
from hilrig.safety import DeadlinePolicy, missed
from hilrig.verdict.evidence import EventFile
from hilrig.verdict.reports import BusResponses, DeadlineMiss, Stats

#: A step still unanswered when the sensor frame this many steps later arrives was missed.
SETTLE_STEPS = 2


#: A frame's kernel stamp is when it came, for timing a deadline, however long it sat queued
#: up to this: a controller or a conductor the host did not run for seconds still times it.
MAX_QUEUED_S = 3600.0


def host_time(f: Frame, offset: float, read_at: float, max_age_s: float = 1.0) -> float:
    """When *f* arrived, on the host's monotonic clock (time.perf_counter).

    *offset* is time.time() - time.perf_counter(), taken once; a frame without a
    timestamp, or one from a clock that is not the host's (beyond *max_age_s* before, or a
    second after, when it was read), counts from when it was read.
    """
    t = f.timestamp - offset
    return t if f.timestamp > 0.0 and -1.0 < read_at - t < max_age_s else read_at


#: Readings of the two clocks that clock_offset brackets, keeping the tightest.
OFFSET_SAMPLES = 50


def clock_offset(samples: int = OFFSET_SAMPLES) -> float:
    """time.time() - time.perf_counter(): frames' kernel receive stamps onto the host's monotonic clock.

    Each process takes its own, and a frame's arrival in one is set beside its arrival in
    another: the same datagram carries the same kernel stamp in every socket (3000 of 3000
    here). One reading preempted between its two calls would be off by the preemption, for
    the whole run, and so would every time in the socket measured with it (such stalls
    last 1 to 7 ms here). So it brackets time.time() between two perf_counter readings and
    keeps the tightest of *samples*.
    """
    best_width, best = math.inf, 0.0
    for _ in range(samples):
        before = time.perf_counter()
        wall = time.time()
        after = time.perf_counter()
        if after - before < best_width:
            best_width, best = after - before, wall - (before + after) / 2
    return best


class ResponseWatch:
    """Each run step's response time on the bus; a miss when it exceeds the deadline or never comes.

    Fed the platform step (unwrapped) and the arrival time of each Sensor frame and each
    ServoCommand of the run; *origin* is the platform step of run step 0, *broken* says
    whether the rig's own fault broke run step j. No I/O and no clock of its own: a unit
    test drives it with made-up times.
    """

    def __init__(
        self, deadline_s: float, origin: int, broken: Callable[[int], bool], file: EventFile | None = None
    ) -> None:
        self.policy = DeadlinePolicy(deadline_s, "warn")  # one rule for what a miss is
        self.origin = origin
        self.broken = broken
        self.stats = Stats()
        self.report = BusResponses()
        #: Where every miss goes too, past the report's first MAX_EVENTS (hilrig.verdict.evidence); closed by finish().
        self.file = file
        self._answers = Answers()  # platform step -> its Sensor frame's arrival, and the first command to it
        #: When the controller said it had disarmed (None while it says it is armed).
        self._disarmed_at: float | None = None

    def controller_armed(self, armed: bool, t: float) -> None:
        """The controller's heartbeat at *t* said whether it is armed: from its disarm on, it commands nothing.

        A step it leaves unanswered then is not a miss: no compute ran late, no frame was
        held up. The first heartbeat that says so counts, until one says it is armed again.
        """
        if armed:
            self._disarmed_at = None
        elif self._disarmed_at is None:
            self._disarmed_at = t

    def sensor(self, k: int, t: float) -> None:
        for old, t_sensor in self._answers.expire(k - SETTLE_STEPS + 1).items():
            self._judge(old, t_sensor, None)
        response = self._answers.trigger(k, t)
        if self.broken(k - self.origin):
            self._answers.forget(k)
            self.report.unjudged += 1
        elif response is not None and response < 0.0:
            self.report.sensor_late += 1
        elif response is not None:  # read after its command, though sent before it
            self._answered(k, t, response)

    def command(self, k: int, t: float) -> None:
        """A ServoCommand answering platform step *k* arrived at *t*: only the first one counts."""
        response = self._answers.answer(k, t)
        if response is not None:  # read after its sensor frame: never negative, as before (stamps of two clocks)
            self._answered(k, t - response, max(response, 0.0))

    def _answered(self, k: int, t_sensor: float, latency: float) -> None:
        self.stats.add(latency)
        self._judge(k, t_sensor, latency)

    def finish(self, t: float) -> BusResponses:
        """The run ended at *t*: a step unanswered for longer than the deadline was missed."""
        for k, t_sensor in sorted(self._answers.expire(self._answers.last + 1).items()):
            if missed(t - t_sensor, self.policy.deadline_s):  # unanswered past its deadline
                self._judge(k, t_sensor, None)
        self.report.response_us = self.stats.summary(1e6)
        if self.file is not None:
            self.file.close()
        return self.report

    def _judge(self, k: int, t_sensor: float, latency: float | None) -> None:
        r = self.report
        stopped = self._disarmed_at
        if latency is None and stopped is not None and t_sensor + self.policy.deadline_s > stopped:
            r.after_disarm += 1  # its deadline had not passed when the controller disarmed
            return
        r.judged += 1
        before = self.policy.misses
        self.policy.judge(latency)
        if self.policy.misses > before:
            r.deadline_misses += 1
            # wake_late_s 0: whether the platform's loop woke late does not enter a time
            # measured from its frame's arrival.
            miss = DeadlineMiss(step=k, t_sent=t_sensor, latency_s=latency, wake_late_s=0.0)
            keep(r.misses, miss, file=self.file)
