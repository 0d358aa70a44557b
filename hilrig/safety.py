"""The rig's safety rules as small state machines: no I/O, no clock of their own.

Each takes the time as an argument, as the nodes pass it in, so a unit test drives it
with a fake clock and no process; the node loops only feed them what they read from
the bus and act on what they answer.

- `Arming`: may the controller command the servo? Disarmed until an explicit arm; an
  emergency stop latches until it is cleared by hand, and a loss of the sensors past the
  hold latches its failsafe (the safe command only) until it is re-armed by hand; it says
  how long it has been armed, for the maximum run time.
- `ArmSwitch`: a rig's own arm switch, where the binding names one: a permit to arm,
  and a move from SAFE to ARM is an arming by hand.
- `CommandWatchdog`: the platform's own rule, the one the controller keeps for its
  sensors: with no valid command the servo holds the last one for the timeout, then its
  failsafe latches until the platform is re-armed.
- `CycleWatch`: a peer that leaves N of our cycles unanswered is lost. Counted in cycles,
  not wall time, so that a stall of this process does not blame the peer; a peer whose
  answers come, but late, is as far behind as its newest answer.
- `SilenceWatch`: a peer that has not been heard for a time is lost (for a node that
  has no cycle of its own to count, such as the controller waiting for sensor frames).
- `DeadlinePolicy`: what a late answer costs: a count, and then warn, failsafe or abort.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from firmware_model.failsafe import LossLatch, LossState

#: Times equal on paper (30 ms after a command, at a 10 ms step) are not split by float rounding.
EPS = 1e-9


class ArmState(enum.Enum):
    DISARMED = "disarmed"
    ARMED = "armed"
    #: Latched on a loss of its sensors past the hold: it commands its safe command (trim)
    #: and nothing else, until it is re-armed by hand or disarmed.
    FAILSAFE = "failsafe"
    ESTOPPED = "estopped"  # latched: only clear_estop() leaves it


@dataclass(frozen=True, slots=True)
class ArmEvent:
    """Who changed the arming state, when, and to what: the controller logs every one."""

    t: float
    state: ArmState
    source: str


@dataclass
class Arming:
    state: ArmState = ArmState.DISARMED
    events: list[ArmEvent] = field(default_factory=list)
    _armed_at: float = 0.0

    @property
    def armed(self) -> bool:
        """Whether it commands the servo: its law when ARMED, its safe command when latched in FAILSAFE."""
        return self.state in (ArmState.ARMED, ArmState.FAILSAFE)

    def arm(self, t: float, source: str, by_hand: bool = False) -> bool:
        """Arm, unless an emergency stop is latched; out of a latched failsafe only *by_hand*. Whether armed now."""
        if self.state is ArmState.DISARMED or (self.state is ArmState.FAILSAFE and by_hand):
            self._armed_at = t
            self._set(t, ArmState.ARMED, source)
        return self.armed

    def latch_failsafe(self, t: float, source: str) -> None:
        """A loss past the hold: what the E-stop, a bus failure and an adapter unplugged also lead to, a latch."""
        if self.state is ArmState.ARMED:
            self._set(t, ArmState.FAILSAFE, source)

    def disarm(self, t: float, source: str) -> None:
        if self.armed:
            self._set(t, ArmState.DISARMED, source)

    def armed_for(self, t: float) -> float:
        """How long it has been armed at time *t*, a latched failsafe included; 0 when it is not armed."""
        return t - self._armed_at if self.armed else 0.0

    def estop(self, t: float, source: str) -> None:
        if self.state is not ArmState.ESTOPPED:
            self._set(t, ArmState.ESTOPPED, source)

    def clear_estop(self, t: float, source: str) -> None:
        """The hand reset after an emergency stop: back to disarmed, never straight to armed."""
        if self.state is ArmState.ESTOPPED:
            self._set(t, ArmState.DISARMED, source)

    def _set(self, t: float, state: ArmState, source: str) -> None:
        self.state = state
        self.events.append(ArmEvent(t, state, source))


class SwitchAction(enum.Enum):
    ARM = "arm"  # moved from SAFE to ARM: arm, by hand
    DISARM = "disarm"  # moved to SAFE: disarm


@dataclass
class ArmSwitch:
    """The rig's own arm switch, read from its frames: a permit, and an arming by hand.

    The controller may be armed (by the conductor, an operator, or the switch) only while
    the switch is at ARM, and is disarmed when it goes to SAFE. A switch already at ARM
    when the controller first hears it arms nothing: it must be seen at SAFE first, so that
    nothing moves a servo on start-up. Moving it from SAFE to ARM is an arming by hand: it
    also re-arms a failsafe that a loss latched.

    A panel not heard for *max_age_s* has gone silent: the switch no longer permits, a
    controller armed is disarmed, and the switch is as one never heard, so that a panel
    coming back at ARM arms nothing until it is seen at SAFE again.
    """

    max_age_s: float = math.inf
    #: Its position as last heard: None before any frame of it, and once it went silent.
    at_arm: bool | None = None
    #: Whether it went silent (and was not heard since).
    silent: bool = False
    #: Seen at SAFE since the controller started (or since the panel came back): a move to ARM from here arms.
    _seen_safe: bool = False
    _heard_at: float = -math.inf

    @property
    def permits(self) -> bool:
        return self.at_arm is True

    def heard(self, at_arm: bool, t: float = 0.0) -> SwitchAction | None:
        """One frame of the switch at time *t*: the action its move asks for, if it moved."""
        before, self.at_arm = self.at_arm, at_arm
        self._heard_at, self.silent = t, False
        if not at_arm:
            self._seen_safe = True
            return SwitchAction.DISARM if before is True else None
        if before is not True and self._seen_safe:
            return SwitchAction.ARM
        return None

    def check(self, t: float) -> SwitchAction | None:
        """Whether the panel has gone silent by *t*: DISARM when it was at ARM. Ask only with nothing queued."""
        if self.at_arm is None or t - self._heard_at <= self.max_age_s + EPS:
            return None
        before, self.at_arm, self.silent, self._seen_safe = self.at_arm, None, True, False
        return SwitchAction.DISARM if before else None


@dataclass(frozen=True)
class WatchdogLatch:
    """The platform's failsafe latched on a loss of commands: at run step *step*, at *t*, *silence_s* after the last."""

    step: int
    t: float  # the loop's clock: host monotonic in real time (the sentinels')
    silence_s: float


class CommandWatchdog:
    """The platform's rule for lost commands, firmware_model.failsafe.LossLatch: the controller's rule too.

    With no valid command for up to *timeout* seconds, the servo holds the last one; past
    it, the failsafe latches, and only a re-arm (the conductor's or an operator's ARM)
    releases it. It starts latched: a platform that was never armed holds its failsafe.
    """

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self._rule = LossLatch(timeout)
        self.latches = 0  # times a loss latched the failsafe after the platform was armed

    def rearm(self, t: float) -> None:
        self._rule.rearm(t)

    def feed(self, t: float) -> None:
        self._rule.feed(t)

    @property
    def latched(self) -> bool:
        """Whether the failsafe is latched now, without judging any time: a question with no side effect."""
        return self._rule.latched

    def expired(self, t: float) -> bool:
        """Judge time *t* (the loop's decision point): a loss past the timeout latches here."""
        was = self._rule.latched
        latched = self._rule.state(t) is LossState.LATCHED
        self.latches += latched and not was
        return latched

    def silence(self, t: float) -> float:
        """How long before *t* the last valid command (or the re-arm) came."""
        last = self._rule.last
        return math.inf if last is None else t - last


class StatusWatch:
    """The spans a platform's status frames said failsafe, and went silent for over *silent_s*,
    on the clock the caller passes in: a silence is a span the status cannot tell."""

    def __init__(self, silent_s: float) -> None:
        self.silent_s = silent_s
        self.frames = 0
        self.spans: list[tuple[float, float | None]] = []
        self.silences: list[tuple[float, float]] = []
        self.last: float | None = None

    def end(self, t: float) -> None:
        """The run ended at *t*: a status silent since its last frame is silent to the end."""
        if self.last is not None and t - self.last > self.silent_s:
            self.silences.append((self.last, t))

    def heard(self, t: float, failsafe: bool) -> None:
        since = 0.0 if self.last is None else self.last  # silent from the run's start, too
        if t - since > self.silent_s:
            self.silences.append((since, t))
        self.last = t
        self.frames += 1
        open_span = bool(self.spans) and self.spans[-1][1] is None
        if failsafe and not open_span:
            self.spans.append((t, None))
        elif not failsafe and open_span:
            self.spans[-1] = (self.spans[-1][0], t)


class CycleWatch:
    """A peer is lost when *periods* of our cycles in a row pass with no answer from it.

    A peer that answers every cycle, but some cycles behind, is as far behind as its newest
    answer, not one cycle further each time: it is late, not silent, and its lateness is its
    answers' (deadline misses), not a loss. A 1 kHz run here had the controller answer each
    sensor frame 4 to 66 ms after it came, every frame answered, on CPUs 100 % busy; counted
    as silence, the controller was declared lost after 251 frames, at run step 251 of 10000.
    """

    def __init__(self, periods: float) -> None:
        self.periods = periods
        self.unanswered = 0

    def cycle(self, answered: bool, behind: int | None = None) -> bool:
        """Record one of our cycles; returns whether the peer is now lost.

        *behind*: how many cycles its newest answer is behind this one (None: not known).
        """
        unanswered = 0 if answered else self.unanswered + 1
        self.unanswered = unanswered if behind is None else min(unanswered, max(behind, 0))
        return self.unanswered >= self.periods


class SilenceWatch:
    """A peer is lost when it has not been heard for *timeout* seconds since it was first heard.

    `lost` is asked only when nothing is queued: if this process stalled, the frames that
    arrived meanwhile are read first, and the peer is not blamed for our stall.
    """

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.last: float | None = None

    def heard(self, t: float) -> None:
        self.last = t

    def silence(self, t: float) -> float:
        return 0.0 if self.last is None else t - self.last

    def lost(self, t: float) -> bool:
        return self.last is not None and t - self.last > self.timeout + EPS


class DeadlineAction(enum.Enum):
    APPLY = "apply"  # on time: apply the command
    HOLD = "hold"  # late, policy warn: count it, the servo holds the previous command
    FAILSAFE = "failsafe"  # late, policy failsafe: servo to failsafe for this period
    ABORT = "abort"  # late, policy abort: end the run


def missed(latency: float | None, deadline_s: float) -> bool:
    """The one miss rule: no answer, or one later than the deadline (an answer at it is on time)."""
    return latency is None or latency > deadline_s


class DeadlinePolicy:
    def __init__(self, deadline_s: float, policy: str) -> None:
        self.deadline_s = deadline_s
        self.policy = policy
        self.misses = 0

    def judge(self, latency: float | None) -> DeadlineAction:
        """*latency*: sensor frame to command, or None when no command came within the deadline."""
        if not missed(latency, self.deadline_s):
            return DeadlineAction.APPLY
        self.misses += 1
        if self.policy == "abort":
            return DeadlineAction.ABORT
        if self.policy == "failsafe":
            return DeadlineAction.FAILSAFE
        # warn: a command that came late still acts from when it landed; none at all holds the last
        return DeadlineAction.APPLY if latency is not None else DeadlineAction.HOLD
