"""The controller's own timer in real time: a late frame it already covered sets the timer, not just the stale count.

The node runs in this process on python-can's virtual bus, fed frames through the real
codec; the frames' arrival times are made up (a late platform cannot be had on demand).
Its real-time set-up (garbage collector off, CPU pinning) is skipped: it would act on
the test process, and is not what is tested.
"""

from __future__ import annotations

import dataclasses

import pytest

import hilrig.nodes.controller as controller_module
from hilrig.bus import BusConfig
from hilrig.nodes.controller import ControllerNode
from hilrig.protocol import Codec, Frame
from hilrig.protocol.vocabulary import RunControlCommand, RunControlMode
from hilrig.scenario import build_controller, load_scenario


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
