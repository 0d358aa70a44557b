"""From decoded frames to named scalar channels, the same live and in replay.

Each frame becomes samples on entity paths grouped as a control engineer reads them:
/tracking, /actuator, /plant, /estimator, /timing and /bus. Every sample carries two
times: simulated time (the step, unwrapped from its 8-bit counter, times the sample
period) and wall time (the frame's receive timestamp).
"""

from __future__ import annotations

from dataclasses import dataclass

from hilrig.protocol import Frame
from hilrig.protocol.binding import Binding, values_of
from hilrig.protocol.busload import frame_bits
from hilrig.protocol.steps import STEP_MODULO, Answers, RunStart, StepClock, StreamSteps
from hilrig.protocol.vocabulary import RunControlCommand, RunControlMode
from hilrig.safety import missed

#: Entity path -> (label, colour) for the static styling and the blueprint.
CHANNELS: dict[str, tuple[str, tuple[int, int, int]]] = {
    "/tracking/yaw_angle": ("yaw angle (encoder), deg", (31, 119, 180)),
    "/tracking/reference": ("reference phi_d, deg", (214, 39, 40)),
    "/tracking/error": ("true yaw - reference, deg", (0, 0, 0)),
    "/tracking/yaw_rate": ("yaw rate (gyro), deg/s", (148, 103, 189)),
    "/tracking/reference_rate": ("reference rate, deg/s", (227, 119, 194)),
    "/actuator/command": ("servo command, deg", (44, 160, 44)),
    "/actuator/dry_run_command": ("dry run: the command it would have sent, deg", (23, 190, 207)),
    "/actuator/feedback": ("servo position, deg", (255, 127, 14)),
    "/actuator/failsafe": ("failsafe active", (214, 39, 40)),
    "/plant/true_angle": ("true yaw angle, deg", (31, 119, 180)),
    "/plant/true_rate": ("true yaw rate, deg/s", (148, 103, 189)),
    "/plant/disturbance": ("disturbance d(t), deg/s^2", (140, 86, 75)),
    "/estimator/ppd": ("PPD estimate", (31, 119, 180)),
    "/estimator/dd_hat": ("disturbance-increment estimate", (140, 86, 75)),
    "/estimator/observer_error": ("observer error e_o, deg", (214, 39, 40)),
    "/estimator/filtered_error": ("filtered error F(z) e_o, deg", (255, 127, 14)),
    "/estimator/rate_limited": ("rate bound hit", (127, 127, 127)),
    "/estimator/saturated": ("output limit hit", (188, 189, 34)),
    "/estimator/mode": ("controller mode", (23, 190, 207)),
    "/timing/latency_us": ("sensor -> command latency, us", (31, 119, 180)),
    "/timing/period_jitter_us": ("sensor period jitter, us", (255, 127, 14)),
    "/timing/compute_us": ("controller compute, us", (44, 160, 44)),
    "/timing/deadline_misses": ("deadline misses (total)", (214, 39, 40)),
    "/bus/frames_per_s": ("frames per second", (31, 119, 180)),
    "/bus/load_percent": ("bus load at the configured bitrate, %", (255, 127, 14)),
    "/bus/e2e_errors": ("E2E errors (total)", (214, 39, 40)),
    "/bus/frames_lost": ("frames lost (total)", (148, 103, 189)),
}

PANELS: tuple[tuple[str, str], ...] = (
    ("/tracking", "Tracking"),
    ("/actuator", "Actuator"),
    ("/plant", "Plant (truth)"),
    ("/estimator", "Estimator"),
    ("/timing", "Timing"),
    ("/bus", "Bus health"),
)


#: The entity of each bound role: a rig's own frames show where hilrig's own would.
BOUND_PATHS = {
    "yaw_angle": "/tracking/yaw_angle",
    "yaw_rate": "/tracking/yaw_rate",
    "servo_command": "/actuator/command",
    "servo_feedback": "/actuator/feedback",
    "reference": "/tracking/reference",
    "reference_rate": "/tracking/reference_rate",
}


@dataclass(frozen=True, slots=True)
class Sample:
    path: str
    sim_time: float
    wall_time: float
    value: float


class ChannelMapper:
    def __init__(
        self,
        sample_time: float,
        deadline_s: float | None = None,
        bitrate: int = 500_000,
        window_s: float = 0.1,
        binding: Binding | None = None,
    ) -> None:
        """*binding*: a rig's own DBC bound to hilrig's roles; its frames go to the same entities."""
        self.dt = sample_time
        self.binding = binding
        #: A rig's own messages (not hilrig's DBC, whose frames have branches of their own).
        self.bound = {m.name for m in binding.messages.values()} if binding is not None and binding.foreign else set()
        #: Whether hilrig's ServoFeedback carries the position shown: not where the rig's own feedback
        #: does (the emulator playing a rig sends both, and one servo is one series).
        fb = binding.servo_feedback if binding is not None else None
        self._hilrig_position = fb is None or fb.message.name not in self.bound
        stream = binding.stream if binding is not None else None
        self.stream = StreamSteps(stream.step if stream is not None else "Step")
        self.start = RunStart(self.stream.counted)
        self._deadline = deadline_s
        self.deadline: float | None = None  # applies once the ARM frame says the run is real time
        self.bitrate = bitrate
        self.window_s = window_s
        self.clock = StepClock()
        self._origin = 0  # the platform step (mod 256) of run step 0
        self._answers = Answers()  # each sensor frame and the command answering it, by stamp
        self._ref: dict[int, float] = {}
        self._last_sensor_wall: float | None = None
        self.deadline_misses = 0
        self.e2e_errors = 0
        self.frames_lost = 0
        self._win_start: float | None = None
        self._win_frames = 0
        self._win_bits = 0

    def feed(self, f: Frame, wall: float, data_len: int = 8) -> list[Sample]:
        out: list[Sample] = []
        self._win_frames += 1
        self._win_bits += frame_bits(data_len)
        if not f.status.healthy:
            self.e2e_errors += 1
        self.frames_lost += f.lost
        s = f.signals
        name = f.name

        def emit(step: int, path: str, value: float) -> None:
            out.append(Sample(path, step * self.dt, wall, float(value)))

        if name == "RunControl" and int(s["Command"]) == RunControlCommand.ARM:  # the mode decides what timing means
            self.deadline = self._deadline if int(s["Mode"]) == RunControlMode.REALTIME else None
        elif name == "RunControl" and int(s["Command"]) == RunControlCommand.START and self.deadline is not None:
            # Real time: the platform step of run step 0 (lockstep: 0), in the conductor's count
            # of a stream that numbers no frames (which this node takes on from START, as all do).
            self._origin = int(s["Arg"]) & 0xFF
            self.start.started(int(s["Arg"]))
        elif name in self.bound:
            out.extend(self._bound(f, wall, data_len))
        elif name == "Sensor":
            k = self.clock.advance(int(s["Step"]))
            emit(k, BOUND_PATHS["yaw_angle"], s["YawAngle"])
            emit(k, BOUND_PATHS["yaw_rate"], s["YawRate"])
            out.extend(self._sent(k, wall))
            if self._last_sensor_wall is not None and self.deadline is not None:  # real time only
                emit(k, "/timing/period_jitter_us", abs(wall - self._last_sensor_wall - self.dt) * 1e6)
            self._last_sensor_wall = wall
            out.extend(self._bus_window(k, wall))
        elif name == "Reference":
            k = self.clock.near((int(s["Step"]) + self._origin) % STEP_MODULO)  # its Step is the run step
            self._ref[k] = s["RefAngle"]
            self._ref.pop(k - 4, None)
            emit(k, BOUND_PATHS["reference"], s["RefAngle"])
            emit(k, BOUND_PATHS["reference_rate"], s["RefRate"])
        elif name in ("ServoCommand", "DryRunCommand"):
            k = self.clock.near(int(s["Step"]))
            # A dry run's command is what the controller would have sent: shown, never applied.
            emit(
                k, BOUND_PATHS["servo_command"] if name == "ServoCommand" else "/actuator/dry_run_command", s["Command"]
            )
            out.extend(self._latency(k, wall, self._answers.answer(k, wall)))
        elif name == "ServoFeedback":
            k = self.clock.near(int(s["Step"]))
            if self._hilrig_position:
                emit(k, BOUND_PATHS["servo_feedback"], s["Position"])
            emit(k, "/actuator/failsafe", int(s["Status"]) & 1)
        elif name == "PlantTelemetry":
            k = max(self.clock.current, 0)
            emit(k, "/plant/true_angle", s["TrueAngle"])
            emit(k, "/plant/true_rate", s["TrueRate"])
            emit(k, "/plant/disturbance", s["Disturbance"])
            ref = self._ref.get(k)
            if ref is not None:
                emit(k, "/tracking/error", s["TrueAngle"] - ref)
        elif name == "ControllerTelemetry":
            k = self.clock.near(int(s["Step"]))
            emit(k, "/estimator/ppd", s["PPD"])
            emit(k, "/estimator/observer_error", s["ObserverError"])
            emit(k, "/estimator/mode", s["Mode"])
        elif name == "ControllerTelemetry2":
            k = self.clock.near(int(s["Step"]))
            flags = int(s["Flags"])
            emit(k, "/estimator/dd_hat", s["DdHat"])
            emit(k, "/estimator/filtered_error", s["FilteredError"])
            emit(k, "/estimator/rate_limited", flags & 1)
            emit(k, "/estimator/saturated", (flags >> 1) & 1)
            emit(k, "/timing/compute_us", s["ComputeUs"])
        return out

    def _bound(self, f: Frame, wall: float, data_len: int) -> list[Sample]:
        """A frame of a rig's own DBC: its roles, under the entities hilrig's own frames use."""
        assert self.binding is not None
        out: list[Sample] = []
        if f.name == self.binding.stream.name:
            k = self.clock.advance(self.stream.next_raw(f.signals, f.lost, self.start))
            out.extend(self._sent(k, wall))
            out.extend(self._bus_window(k, wall))
        k = max(self.clock.current, 0)  # a frame with no step of its own belongs to the last sensor frame's
        for role, value in values_of(self.binding, dict(f.signals), f.name).items():
            out.append(Sample(BOUND_PATHS[role], k * self.dt, wall, value))
            if role == "servo_command":
                out.extend(self._latency(k, wall, self._answers.answer(k, wall)))
        return out

    def _sent(self, k: int, wall: float) -> list[Sample]:
        """Sensor frame *k* read: its latency, if its command was read before it (stamped after it)."""
        self._answers.expire(k - 4)
        return self._latency(k, wall, self._answers.trigger(k, wall))

    def _latency(self, k: int, wall: float, latency: float | None) -> list[Sample]:
        if latency is None or latency < 0.0:  # not answered yet, or commanded on a timer before it came
            return []
        if self.deadline is not None and missed(latency, self.deadline):
            self.deadline_misses += 1
        t = k * self.dt
        return [
            Sample("/timing/latency_us", t, wall, latency * 1e6),
            Sample("/timing/deadline_misses", t, wall, float(self.deadline_misses)),
        ]

    def _bus_window(self, k: int, wall: float) -> list[Sample]:
        if self._win_start is None:
            self._win_start = wall
            return []
        span = wall - self._win_start
        if span < self.window_s:
            return []
        t = k * self.dt
        out = [
            Sample("/bus/frames_per_s", t, wall, self._win_frames / span),
            Sample("/bus/load_percent", t, wall, 100.0 * self._win_bits / span / self.bitrate),
            Sample("/bus/e2e_errors", t, wall, float(self.e2e_errors)),
            Sample("/bus/frames_lost", t, wall, float(self.frames_lost)),
        ]
        self._win_start, self._win_frames, self._win_bits = wall, 0, 0
        return out
