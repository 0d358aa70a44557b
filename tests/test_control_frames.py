"""Control frames with values outside their DBC tables: an E-stop still latches, the rest are ignored and counted.

EmergencyStop, RunControl and OperatorControl: the first carries no protection at all (a
one-shot sender), and any value of its signals fits their bits. The controller node runs in
this process on python-can's virtual bus, fed frames through the real codec.
"""

from __future__ import annotations

import can
import pytest

import hilrig.nodes.controller as controller_module
from hilrig.bus import BusConfig
from hilrig.errors import EXIT_ESTOP
from hilrig.nodes.controller import ControllerNode
from hilrig.protocol import Codec, Frame
from hilrig.protocol.vocabulary import MessageId, OperatorControlCommand, RunControlCommand, RunControlMode
from hilrig.safety import ArmState
from hilrig.scenario import build_controller, load_scenario

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)


@pytest.fixture
def node(monkeypatch):
    monkeypatch.setattr(controller_module, "realtime_setup", lambda cpu=None: "skipped in this test process")
    sc = load_scenario("paper_fig4")
    n = ControllerNode(sc, build_controller(sc, None), BusConfig(interface="virtual", channel="control-test"), None)
    yield n
    n.close()


def _frame(name: str, **signals: float) -> Frame:
    codec = Codec()
    return codec.decode(codec.encode(name, signals))


def test_an_emergency_stop_with_a_source_outside_its_table_still_latches(node):
    node.handle(_frame("RunControl", Command=RunControlCommand.ARM, Mode=RunControlMode.REALTIME, Arg=100))
    assert node.arming.armed
    assert node.handle(_frame("EmergencyStop", Source=7, Reason=0)) == EXIT_ESTOP
    assert node.arming.state is ArmState.ESTOPPED
    (estop,) = [e for e in node.arming.events if e.state is ArmState.ESTOPPED]
    assert estop.source == "source 7 (not in the DBC's table)", estop


@pytest.mark.parametrize("name", ["RunControl", "OperatorControl"])
def test_an_arm_with_a_mode_outside_its_table_is_ignored_and_counted(node, name):
    command = RunControlCommand.ARM if name == "RunControl" else OperatorControlCommand.ARM
    extra = {"Arg": 100} if name == "RunControl" else {"Session": 1}
    assert node.handle(_frame(name, Command=command, Mode=9, **extra)) is None
    # NONE is in the table, but names no mode to run in: nothing is armed in it.
    assert node.handle(_frame(name, Command=command, Mode=RunControlMode.NONE, **extra)) is None
    # A command outside the table is no command.
    assert node.handle(_frame(name, Command=13, Mode=RunControlMode.REALTIME, **extra)) is None
    assert not node.arming.armed and node.report.ignored_control == {name: 3}
    # A frame in its table after it is taken as ever.
    node.handle(_frame(name, Command=command, Mode=RunControlMode.REALTIME, **extra))
    assert node.arming.armed


def test_a_flood_of_unusable_frames_holds_a_read_no_longer_than_its_timeout():
    """10 000 Sensor frames with a wrong CRC queued on a listened ID: a read gives up at its timeout,
    having read at most a drain's worth, so the node's loss checks run (before, it read them all)."""
    from hilrig.nodes.port import DRAIN_MAX, Port

    codec = Codec()
    good = codec.encode("Sensor", {"Status": 0, "Step": 1, "YawAngle": 5.0, "YawRate": 0.0})
    broken = bytes([good.data[0] ^ 0xFF, *good.data[1:]])  # its CRC
    bad = can.Message(arbitration_id=good.arbitration_id, data=broken, is_extended_id=False)
    listens = [MessageId.Sensor, MessageId.EmergencyStop]
    port = Port(BusConfig(interface="virtual", channel="flood-test"), codec, listens)
    sender = can.Bus(interface="virtual", channel="flood-test")
    try:
        for _ in range(10_000):
            sender.send(bad)
        assert port.recv(0.0) is None
        assert 1 <= port.health.crc_errors <= DRAIN_MAX + 1, port.health.crc_errors
        # Behind more usable frames than a drain reads: the E-stop still comes before every one of them.
        for k in range(DRAIN_MAX + 50):
            sender.send(codec.encode("Sensor", {"Status": 0, "Step": k & 0xFF, "YawAngle": 5.0, "YawRate": 0.0}))
        sender.send(codec.encode("EmergencyStop", {"Source": 1, "Reason": 0}))
        reads = 0
        while (f := port.recv(0.0)) is None and reads < 100:
            reads += 1  # each read drains up to DRAIN_MAX more: the E-stop behind the flood is reached
        assert f is not None and f.name == "EmergencyStop", reads
    finally:
        sender.shutdown()
        port.shutdown()
