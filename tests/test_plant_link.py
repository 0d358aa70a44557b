"""The emulator's side of a step in real time, on a command stream with no step numbers (the rig's ServoCmd).

The plant node runs in this process on python-can's virtual bus, with the rig_example
binding; a second virtual bus on the same channel plays the controller, through the real
codec. Nothing is mocked: the frames go through the node's own port, E2E check and link.
"""

from __future__ import annotations

import threading

import can
import pytest

from hilrig.bus import BusConfig
from hilrig.model.emulator import SensorSample
from hilrig.nodes.plant_emulator import PlantEmulatorNode
from hilrig.protocol import Codec
from hilrig.protocol.binding import load_binding
from hilrig.protocol.steps import RunStart
from hilrig.scenario import load_scenario

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

CHANNEL = "plant-link-test"


@pytest.fixture
def rig(tmp_path):
    """The emulator on the rig's DBC, judging from step 0, and the controller's end of the bus."""
    binding = load_binding("rig_example")
    # A period and a deadline long enough that the answering thread meets it on a host that
    # stalls: at the paper's 10 ms (a 5 ms window while no command has come yet) a run of
    # the suite here missed it once. What is tested is which command answers, not how fast.
    sc = load_scenario("paper_fig4", {"sample_time": 0.1, "timing": {"deadline_s": 0.05}})
    node = PlantEmulatorNode(sc, BusConfig(interface="virtual", channel=CHANNEL), "realtime", tmp_path, binding)
    node.link.judge_from = 0
    controller = can.Bus(interface="virtual", channel=CHANNEL)
    yield node, controller, Codec(binding=binding)
    controller.shutdown()
    node.close()


def command(node: PlantEmulatorNode, codec: Codec, servo_deg: float) -> can.Message:
    return codec.encode("ServoCmd", node.binding.command_signals(servo_deg))


def answer_the_sensor_frame(bus: can.BusABC, msg: can.Message, trigger_id: int) -> threading.Thread:
    """Send *msg* once the platform's angle frame is on the bus, as a controller answers it."""

    def run() -> None:
        while (f := bus.recv(5.0)) is not None:
            if f.arbitration_id == trigger_id:
                bus.send(msg)
                return

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


SAMPLE = SensorSample(t=0.0, angle=5.0, rate=0.0, servo_position=9.16, true_angle=5.0, true_rate=0.0, disturbance=0.0)


def test_a_command_left_from_an_earlier_step_does_not_answer_this_ones_sensor_frame(rig):
    # The controller stalled: its command for the last step came after the platform had
    # stopped waiting for it. Taken as the answer to the next sensor frame, it put every
    # command a step behind from then on (the rig binding's loop diverged under stalls).
    node, controller, codec = rig
    controller.send(command(node, codec, 8.0))  # the late one, in the socket before this step's frames go out
    trigger = node.binding.stream.frame_id
    responder = answer_the_sensor_frame(controller, command(node, codec, 11.0), trigger)
    reply = node.link.exchange(5, SAMPLE)
    responder.join()
    assert reply.command == pytest.approx(11.0, abs=0.006)  # PosMrad: 0.1 mrad = 0.0057 deg
    assert node.frames.stale == 1  # the old one, counted
    assert node.link.deadline.misses == 0


def test_with_no_answer_the_servo_takes_the_late_command_and_the_deadline_is_missed(rig):
    node, controller, codec = rig
    controller.send(command(node, codec, 8.0))
    reply = node.link.exchange(5, SAMPLE)
    assert reply.command == pytest.approx(8.0, abs=0.006)  # the freshest command there is lands now
    assert node.link.deadline.misses == 1  # but it answered no frame of this step


def test_a_platform_running_behind_its_ticks_arms_its_watchdog_when_start_comes(rig):
    # Under the VM's emulation the loop ran seconds behind its own ticks, and its watchdog,
    # armed at run step 0's tick, had latched before the first command could come: the
    # platform in failsafe for the whole run. Armed at START's arrival, it waits its timeout.
    node, _, _ = rig
    t = node.now()
    node._t0 = t - 5.0  # its ticks 5 s behind: this is step 50 at 10 Hz, and it has sent step 0
    node.link.last_sent = (0, t - 5.0)
    node._start(RunStart.arg(node.start.counted, 1, 1), arrived=t)  # run step 0: the next frame, step 1
    assert node.loop.run_origin == 1
    assert not node.loop.watchdog.expired(t + 0.5 * node.sc.timing.watchdog_s)
    assert node.loop.watchdog.expired(t + 2.0 * node.sc.timing.watchdog_s), "and no longer"
