"""Control frames with values outside their DBC tables: an E-stop still latches, the rest are ignored and counted.

EmergencyStop, RunControl and OperatorControl: the first carries no protection at all (a
one-shot sender), and any value of its signals fits their bits. The controller node runs in
this process on python-can's virtual bus, fed frames through the real codec.
"""

from __future__ import annotations

import pytest

import hilrig.nodes.controller as controller_module
from hilrig.bus import BusConfig
from hilrig.errors import EXIT_ESTOP
from hilrig.nodes.controller import ControllerNode
from hilrig.protocol import Codec, Frame
from hilrig.protocol.vocabulary import OperatorControlCommand, RunControlCommand, RunControlMode
from hilrig.safety import ArmState
from hilrig.scenario import build_controller, load_scenario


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
    assert not node.arming.armed and node.report.ignored_control == {name: 1}
    # A frame in its table after it is taken as ever.
    node.handle(_frame(name, Command=command, Mode=RunControlMode.REALTIME, **extra))
    assert node.arming.armed
