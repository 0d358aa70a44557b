"""The controller node in real time: a late frame it already covered sets its timer, not just the stale
count; a conductor's run bounds how long it stays armed in the run's steps.

The node runs in this process on python-can's virtual bus, fed frames through the real
codec; the frames' arrival times are made up (a late platform cannot be had on demand).
Its real-time set-up (garbage collector off, CPU pinning) is skipped: it would act on
the test process, and is not what is tested.
"""

from __future__ import annotations

import dataclasses
import math
import time

import can
import numpy as np
import pytest
import yaml

import hilrig.nodes.controller as controller_module
from firmware_model.failsafe import LossState
from hilrig.bus import BusConfig
from hilrig.errors import EXIT_OK, EXIT_PEER_LOST
from hilrig.nodes.common import now
from hilrig.nodes.controller import ControllerNode
from hilrig.protocol import Codec, Frame
from hilrig.protocol.binding import BINDING_DIR, HILRIG_DBC, load_binding
from hilrig.protocol.vocabulary import RunControlCommand, RunControlMode
from hilrig.scenario import ARMED_MARGIN_S, build_controller, load_scenario
from hilrig.verdict.attribution import Cause, Spans, attribute, read_events, records
from hilrig.verdict.reports import MISSES, STEPS, DeadlineMiss, Outcome

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)


@pytest.fixture
def node(monkeypatch):
    monkeypatch.setattr(controller_module, "realtime_setup", lambda cpu=None: "skipped in this test process")
    sc = load_scenario("paper_fig4")
    n = ControllerNode(sc, build_controller(sc, None), BusConfig(interface="virtual", channel="timer-test"), None)
    yield n
    n.close()


def frame(codec: Codec, name: str, arrived: float | None = None, offset: float = 0.0, **signals: float) -> Frame:
    f = codec.decode(codec.encode(name, signals))
    return f if arrived is None else dataclasses.replace(f, timestamp=arrived + offset)


def test_a_late_frame_of_a_step_the_timer_ran_sets_the_timer_from_its_arrival(node):
    codec, dt = Codec(), node.sc.sample_time
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    node.handle(frame(codec, "Sensor", Status=0, Step=0, YawAngle=5.0, YawRate=0.0))
    assert node.report.commands == 1
    t0 = node._expected - dt  # when frame 0 was taken
    # Frame 1 is half a period late: the timer runs step 1 without it, as an ECU's would.
    node._missed_realtime(t0 + 1.5 * dt)
    assert node.report.commands == 2 and node._expected == pytest.approx(t0 + 2 * dt, abs=1e-6)
    # Then it comes, 0.9 periods late: too late for its step (stale), but the platform now
    # runs that late, and its next frame is due a period after this one.
    late = t0 + 1.9 * dt
    node.handle(frame(codec, "Sensor", late, node.clock_offset, Status=0, Step=1, YawAngle=5.0, YawRate=0.0))
    assert node.port.health.stale == 1 and node.report.commands == 2
    # The timer now waits for frame 2 (due at late + dt) before it would run its step
    # without it; left on its own grid it would fire at t0 + 2.5 dt, before every frame.
    assert node._expected == pytest.approx(late + dt, abs=1e-6)
    node.handle(frame(codec, "Sensor", late + dt, node.clock_offset, Status=0, Step=2, YawAngle=5.0, YawRate=0.0))
    assert node.port.health.stale == 1 and node.report.commands == 3, "frame 2 is taken, not stale"


def test_a_replayed_old_frame_does_not_move_the_timer(node):
    codec, dt = Codec(), node.sc.sample_time
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    for k in range(3):
        node.handle(frame(codec, "Sensor", Status=0, Step=k, YawAngle=5.0, YawRate=0.0))
    expected = node._expected
    node._missed_realtime(expected + 0.5 * dt)  # step 3 runs on the timer
    # A frame of step 1 again (a replay): stale, and no word on when the platform's frames come.
    node.handle(
        frame(codec, "Sensor", expected + 0.9 * dt, node.clock_offset, Status=0, Step=1, YawAngle=5.0, YawRate=0.0)
    )
    assert node.port.health.stale == 1 and node._expected == pytest.approx(expected + dt, abs=1e-6)


def test_a_frame_lost_while_the_node_woke_late_is_still_a_missing_sample_to_the_guard(node, monkeypatch):
    # A reorder sends frame 3 before frame 2; a node that wakes after both came (the VM's
    # guest stalls it for tens of ms) reads 3 first, before its timer gave up on 2. The guard
    # steps once per period, sample or not: period 2 is a missing sample (hold) all the same,
    # and frame 2, coming after 3, is stale. (Before: period 2 was never stepped, and in CI a
    # reorder went undetected, or was credited with a later stall's hold 926 ms on.)
    codec, dt = Codec(), node.sc.sample_time
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    for k in (0, 1):
        node.handle(frame(codec, "Sensor", Status=0, Step=k, YawAngle=5.0, YawRate=0.0))
    sensor = [frame(codec, "Sensor", Status=0, Step=k, YawAngle=5.0, YawRate=0.0) for k in (2, 3)]
    due = node._expected  # frame 2's
    late = due + 1.2 * dt  # when this node got to read its socket
    monkeypatch.setattr(controller_module, "now", lambda: late)
    node.handle(dataclasses.replace(sensor[1], timestamp=late - dt / 5 + node.clock_offset))
    node.handle(dataclasses.replace(sensor[0], timestamp=late - dt / 10 + node.clock_offset))
    assert node.report.gap_periods == 1
    assert node.report.commands == 3, "periods 0, 1 and 3 commanded; period 2 is over, nothing to send"
    assert node.port.health.stale == 1, "frame 2 after frame 3"
    hold, ok = node.report.guard[-2:]
    assert (hold.state, hold.cause, ok.state) == ("hold", "missing", "ok")
    assert ok.step == hold.step + 1
    assert hold.late_ms >= 1000 * 1.2 * dt - 1, "how late period 2 was seen: the detection time counts it"


def test_a_conductors_run_stays_armed_to_its_last_step_and_margin_counted_in_steps_not_seconds(node):
    # A platform that cannot keep its rate (the VM's emulator, CPU-bound) takes longer than
    # its steps' nominal time: the run is armed to its last step and 5 s more of steps,
    # however long that takes. Only until its step 0 is placed do seconds bound it.
    codec, dt = Codec(), node.sc.sample_time
    n, s0 = 100, 2
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=n))
    limit = n + math.ceil(ARMED_MARGIN_S / dt)
    assert node.run_limit == limit
    armed_s = n * dt + ARMED_MARGIN_S
    assert not node._armed_too_long(now() + armed_s - 0.5)
    assert node._armed_too_long(now() + armed_s + 0.5), "no START yet: the seconds of the run's length bound it"
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.START, Mode=RunControlMode.REALTIME, Arg=s0))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    for k in range(s0 + limit + 10):
        node.handle(frame(codec, "Sensor", Status=0, Step=k & 0xFF, YawAngle=5.0, YawRate=0.0))
        if k == s0:
            assert node.run_origin == s0
            assert not node._armed_too_long(now() + 10 * armed_s), "run step 0 placed: seconds no longer count"
    # Commanded the lead's steps and run steps 0 .. limit - 1, then disarmed at run step *limit*.
    assert node.report.commands == s0 + limit
    assert not node.arming.armed
    assert any(f"max run time (run step {limit}" in e.source for e in node.arming.events), node.arming.events


@pytest.fixture
def timer_node(monkeypatch, tmp_path):
    """hilrig's own DBC bound with `trigger: timer`: the steps run on the node's own clock."""
    monkeypatch.setattr(controller_module, "realtime_setup", lambda cpu=None: "skipped in this test process")
    data = yaml.safe_load((BINDING_DIR / "hilrig.yaml").read_text())
    data["trigger"], data["dbc"] = "timer", str(HILRIG_DBC)
    path = tmp_path / "timer.yaml"
    path.write_text(yaml.safe_dump(data))
    sc = load_scenario("paper_fig4")
    bus = BusConfig(interface="virtual", channel="timer-trigger-test")
    n = ControllerNode(sc, build_controller(sc, None), bus, None, binding=load_binding(path))
    yield n
    n.close()


def test_on_its_own_timer_a_step_runs_at_the_tick_with_the_freshest_values(timer_node):
    node, codec, dt = timer_node, Codec(), timer_node.sc.sample_time
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    t0 = controller_module.now() - 0.5  # made-up arrivals, in the recent past (host_time takes those)

    def sensor(step: int, at: float) -> None:
        node.handle(frame(codec, "Sensor", at, node.clock_offset, Status=0, Step=step, YawAngle=5.0, YawRate=0.0))

    # A frame runs no step; the timer starts half a period after it, and the tick runs it.
    sensor(0, t0)
    assert node.report.commands == 0 and node._expected == pytest.approx(t0 + 0.5 * dt)
    node._tick(t0 + 0.5 * dt)
    assert node.report.commands == 1 and node._last_step == 0
    # No newer frame by the next tick: the next step, on the values still within their age.
    node._tick(t0 + 1.5 * dt)
    assert node.report.commands == 2 and node._last_step == 1 and node.guard.bad_samples == 0
    # Frame 1 comes late, after its step ran: it runs nothing and is no fault.
    sensor(1, t0 + 1.7 * dt)
    assert node.report.commands == 2 and node.port.health.stale == 0
    # Two frames between ticks: the freshest is taken.
    sensor(2, t0 + 2.0 * dt)
    sensor(3, t0 + 2.4 * dt)
    node._tick(t0 + 2.5 * dt)
    assert node._last_step == 3 and node.report.ticks == 3
    assert node.report.tick_miss_count == 0
    # A tick that fires three periods late (the host stalled, or the law overran): a deadline
    # miss, put down to how late it woke, and the grid starts again from now rather than running
    # three in a burst. The two ticks it passed over sent nothing: misses too.
    late = t0 + 6.5 * dt
    node._tick(late)
    assert node.report.tick_miss_count == 3
    assert [m.wake_late_s for m in node.report.tick_misses] == pytest.approx([2 * dt, dt, 3 * dt], abs=1e-6)
    assert node._expected == pytest.approx(late + dt)
    # The values are past their age by then (2.5 periods): the step ran with no sample.
    assert node.guard.bad_samples == 1


def test_on_its_own_timer_the_controller_will_not_arm_in_lockstep(timer_node):
    codec = Codec()
    timer_node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.LOCKSTEP, Arg=9))
    assert not timer_node.arming.armed


@pytest.mark.parametrize(("stop_after_s", "outcome"), [(0.01, Outcome.COMPLETED), (0.3, Outcome.PLANT_LOST)])
def test_at_stop_the_platforms_silence_is_judged_on_when_the_frames_came_not_when_they_were_read(
    node, monkeypatch, stop_after_s, outcome
):
    # A stall latched the failsafe mid-run; the platform streamed on to the end. The host
    # then did not run this node for 0.5 s, and it reads the last sensor frame and STOP
    # together: the platform was not silent when STOP came (the VM's guest: such runs were
    # said to end with the platform lost). STOP 0.3 s after the last frame is a silence.
    codec, dt = Codec(), node.sc.sample_time
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    node.handle(frame(codec, "Sensor", Status=0, Step=0, YawAngle=5.0, YawRate=0.0))
    due = node._expected
    for i in range(6):  # the platform's frames stop: periods run without them, past the hold
        node._missed_realtime(due + (i + 0.5) * dt)
    assert node.guard.state is LossState.LATCHED and node.plant_lost_at is not None
    came = now()
    monkeypatch.setattr(controller_module, "now", lambda: came + 0.5)  # when this node got to read them
    node.handle(frame(codec, "Sensor", came, node.clock_offset, Status=0, Step=7, YawAngle=5.0, YawRate=0.0))
    stop = frame(
        codec, "RunControl", came + stop_after_s, node.clock_offset, Command=RunControlCommand.STOP, Mode=0, Arg=0
    )
    code = node.handle(stop)
    assert node.outcome is outcome
    assert code == (EXIT_OK if outcome is Outcome.COMPLETED else EXIT_PEER_LOST)


def test_a_controller_behind_sends_no_command_for_a_late_sample_when_the_next_one_is_already_queued(node):
    """The queued frame is real, sent by a second virtual bus on the node's channel; the commands are read off it."""
    codec, deadline = Codec(), node.sc.timing.deadline_s
    platform = can.Bus(interface="virtual", channel="timer-test")
    try:
        node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
        for k in range(1, 9):
            node.handle(frame(codec, "Reference", Status=0, Step=k, RefAngle=10.0, RefRate=0.0))

        def sensor(step: int, arrived: float | None = None) -> Frame:
            return frame(codec, "Sensor", arrived, node.clock_offset, Status=0, Step=step, YawAngle=5.0, YawRate=0.0)

        node.handle(sensor(0))
        # Step 1's frame read two deadlines after it came, with step 2's already in the socket:
        # its answer would come late and be overridden at once. The law takes the sample; no
        # frame goes out for it.
        platform.send(codec.encode("Sensor", {"Status": 0, "Step": 2, "YawAngle": 5.0, "YawRate": 0.0}))
        node.handle(sensor(1, now() - 2 * deadline))
        assert (node.report.commands, node.report.superseded, node._last_step) == (1, 1, 1)
        # The frame it looked at is still the next one read, and is answered.
        queued = node.port.recv(0.0)
        assert queued is not None and queued.name == "Sensor" and int(queued["Step"]) == 2
        node.handle(queued)
        assert node.report.commands == 2 and node.report.gap_periods == 0, "a sample taken is no gap"
        # Late with nothing newer queued: the freshest sample there is, answered late.
        node.handle(sensor(3, now() - 2 * deadline))
        assert (node.report.commands, node.report.superseded) == (3, 1)
        # Late with the next one queued, but no command for a period: answered, late as it is,
        # for a late command still keeps the platform's watchdog fed.
        node._commanded_at = now() - 1.5 * node.sc.sample_time
        platform.send(codec.encode("Sensor", {"Status": 0, "Step": 5, "YawAngle": 5.0, "YawRate": 0.0}))
        node.handle(sensor(4, now() - 2 * deadline))
        assert (node.report.commands, node.report.superseded) == (4, 1)
        node.handle(node.port.recv(0.0))  # step 5, on time
        assert (node.report.commands, node.report.superseded) == (5, 1)
        # On time, with the next frame already queued (a platform that runs fast): answered.
        platform.send(codec.encode("Sensor", {"Status": 0, "Step": 7, "YawAngle": 5.0, "YawRate": 0.0}))
        node.handle(sensor(6))
        assert (node.report.commands, node.report.superseded) == (6, 1)
        node.handle(node.port.recv(0.0))  # step 7
        steps = []
        while (m := platform.recv(0.0)) is not None:
            f = codec.decode(m)
            if f.name == "ServoCommand":
                steps.append(int(f["Step"]))
        assert steps == [0, 2, 3, 4, 5, 6, 7], "no command for the step whose sample was superseded"
    finally:
        platform.shutdown()


def test_a_tick_is_judged_to_its_command_not_to_the_telemetry_after_it(timer_node, monkeypatch):
    """A slow telemetry write cannot be had on demand: the node's telemetry is made to spin 3 ms
    (a stand-in for a slow host's two writes); the law's slowness is the node's own fault injection."""
    node, codec, dt = timer_node, Codec(), timer_node.sc.sample_time
    deadline = node.sc.timing.deadline_s
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    t0 = controller_module.now() - 0.5
    node.handle(frame(codec, "Sensor", t0, node.clock_offset, Status=0, Step=0, YawAngle=5.0, YawRate=0.0))
    telemetry = node._telemetry

    def slow_telemetry(*args, **kwargs):
        telemetry(*args, **kwargs)
        end = controller_module.now() + 1.5 * deadline
        while controller_module.now() < end:
            pass

    monkeypatch.setattr(node, "_telemetry", slow_telemetry)
    node._tick(t0 + 0.5 * dt)  # on time, its command out at once, then 3 ms of telemetry
    assert (node.report.commands, node.report.tick_miss_count) == (1, 0)
    node.slow_s = 1.5 * deadline  # a law slower than the deadline: its command goes out late
    node._tick(t0 + 1.5 * dt)
    assert (node.report.commands, node.report.tick_miss_count) == (2, 1)
    assert node.report.tick_misses[0].latency_s > deadline


@pytest.fixture
def timed_node(monkeypatch, tmp_path):
    """The controller with a run directory: its slow steps go to their evidence file."""
    monkeypatch.setattr(controller_module, "realtime_setup", lambda cpu=None: "skipped in this test process")
    sc = load_scenario("paper_fig4")
    n = ControllerNode(sc, build_controller(sc, None), BusConfig(interface="virtual", channel="timed-test"), tmp_path)
    yield n
    n.close()


def _warm_up(node, codec: Codec, steps: int) -> None:
    """Armed, with a reference, and *steps* quick steps."""
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=1000))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    for k in range(steps):
        node.handle(frame(codec, "Sensor", Status=0, Step=k, YawAngle=5.0, YawRate=0.0))


def _steps(node) -> np.ndarray:
    node.close()
    got = read_events(STEPS.path(node.out, "controller"), STEPS)
    assert got is not None and len(got) == node.report.slow_steps
    return got


@pytest.mark.parametrize("how", ["burn", "block"])
def test_a_law_slow_on_one_step_is_timed_once_and_its_miss_is_the_controllers(timed_node, monkeypatch, how):
    """Slow on one input only, so that a second run would be quick: burned or blocked, the law's time is its own."""
    node, codec, deadline = timed_node, Codec(), timed_node.sc.timing.deadline_s
    _warm_up(node, codec, 5)
    law = node._law

    def slow_once(guard, sample, ref):
        if sample is not None and sample[0] == 7.0:
            if how == "block":
                time.sleep(1.5 * deadline)
            else:
                end = time.thread_time() + 1.5 * deadline
                while time.thread_time() < end:
                    pass
        return law(guard, sample, ref)

    monkeypatch.setattr(node, "_law", slow_once)
    peer = can.Bus(interface="virtual", channel="timed-test")
    try:  # through its port, as on a rig: read from the bus, with a run-queue mark before each read
        peer.send(codec.encode("Sensor", {"Status": 0, "Step": 5, "YawAngle": 7.0, "YawRate": 0.0}))
        f = node.port.recv(1.0)
    finally:
        peer.shutdown()
    assert f is not None and node.port.mark_before(controller_module.now()) is not None
    node.handle(f)
    (step,) = [s for s in _steps(node) if s["step"] == 5]
    assert step["arrived"] <= step["law_begin"] < step["law_end"] <= step["sent"]
    assert step["law_end"] - step["law_begin"] >= 1.5 * deadline
    # The conductor saw the command 0.2 ms after it went.
    miss = DeadlineMiss(step=5, t_sent=step["arrived"], latency_s=step["sent"] - step["arrived"] + 2e-4, wake_late_s=0)
    att = attribute(records([miss], MISSES), np.array([step]), Spans(), deadline, node.sc.sample_time)
    # The law's own 1.5 deadlines are no wait for the CPU: whatever the host took of the step
    # besides (a loaded machine's, counted), less it the response still misses.
    assert not np.isnan(step["runq_s"]), "the kernel's count was read"
    assert att.causes == [Cause.CONTROLLER]


def test_frames_taken_back_to_back_after_they_waited_are_the_controllers_without_evidence_of_the_host(timed_node):
    """Three frames a period apart, read back to back 30 ms after the last came: nothing shows that the
    host held the process (there was no stall: the arrival times are made up), so the wait is the controller's."""
    node, codec, dt = timed_node, Codec(), timed_node.sc.sample_time
    deadline = node.sc.timing.deadline_s
    _warm_up(node, codec, 3)
    t0 = controller_module.now() - 0.03 - 2 * dt
    for k in range(3):
        node.handle(
            frame(codec, "Sensor", t0 + k * dt, node.clock_offset, Status=0, Step=3 + k, YawAngle=5.0, YawRate=0.0)
        )
    steps = _steps(node)
    late = steps[steps["step"] >= 3]
    assert len(late) == 3 and all(late["arrived"] < late["law_begin"] - 0.03)
    ends = np.where(np.isnan(late["sent"]), late["law_end"], late["sent"])
    misses = [
        DeadlineMiss(step=int(s["step"]), t_sent=float(s["arrived"]), latency_s=float(e - s["arrived"]), wake_late_s=0)
        for s, e in zip(late, ends, strict=True)
    ]
    att = attribute(records(misses, MISSES), late, Spans(), deadline, dt)
    assert att.causes == [Cause.CONTROLLER] * 3


def test_on_its_own_timer_the_ticks_a_late_tick_passed_over_are_misses_and_its_own(tmp_path, monkeypatch):
    """A tick 2.7 periods late restarts the grid: the two ticks it passed over sent nothing, and
    are misses as the late one is, each recorded and, with no evidence of the host's, the controller's."""
    monkeypatch.setattr(controller_module, "realtime_setup", lambda cpu=None: "skipped in this test process")
    data = yaml.safe_load((BINDING_DIR / "hilrig.yaml").read_text())
    data["trigger"], data["dbc"] = "timer", str(HILRIG_DBC)
    (tmp_path / "timer.yaml").write_text(yaml.safe_dump(data))
    sc = load_scenario("paper_fig4")
    bus = BusConfig(interface="virtual", channel="timer-skip-test")
    node = ControllerNode(sc, build_controller(sc, None), bus, tmp_path, binding=load_binding(tmp_path / "timer.yaml"))
    codec, dt = Codec(), sc.sample_time
    node.handle(frame(codec, "RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
    node.handle(frame(codec, "Reference", Status=0, Step=1, RefAngle=10.0, RefRate=0.0))
    t0 = controller_module.now() - 0.5
    node.handle(frame(codec, "Sensor", t0, node.clock_offset, Status=0, Step=0, YawAngle=5.0, YawRate=0.0))
    node._tick(t0 + 0.5 * dt)
    node._tick(t0 + 4.2 * dt)  # due at 1.5 periods: the ticks due at 2.5 and 3.5 are passed over
    assert node.report.tick_miss_count == 3 and node.report.tick_regrids == 1
    assert [m.latency_s is None for m in node.report.tick_misses] == [True, True, False]
    steps = _steps(node)
    misses = records(node.report.tick_misses, MISSES)
    att = attribute(misses, steps, Spans(), sc.timing.deadline_s, dt, timer=True)
    assert att.causes == [Cause.CONTROLLER] * 3
    # On its timer no bus carries its ticks: a miss it kept no record of is its own, not the transport's.
    none = attribute(misses, steps[:0], Spans(), sc.timing.deadline_s, dt, timer=True)
    assert none.causes == [Cause.CONTROLLER] * 3


def test_a_frame_queued_for_over_a_second_is_timed_from_its_arrival(timed_node):
    """A law that blocked for seconds (a flush, a lock): the frames queued meanwhile are timed from
    when they came, by their kernel stamps, not from their reads, and so are the controller's."""
    node, codec, deadline = timed_node, Codec(), timed_node.sc.timing.deadline_s
    _warm_up(node, codec, 3)
    came = controller_module.now() - 1.2
    node.handle(frame(codec, "Sensor", came, node.clock_offset, Status=0, Step=3, YawAngle=5.0, YawRate=0.0))
    (step,) = [s for s in _steps(node) if s["step"] == 3]
    assert step["arrived"] == pytest.approx(came, abs=1e-3)
    miss = DeadlineMiss(step=3, t_sent=came, latency_s=float(step["sent"] - came), wake_late_s=0.0)
    att = attribute(records([miss], MISSES), np.array([step]), Spans(), deadline, node.sc.sample_time)
    assert att.causes == [Cause.CONTROLLER]
