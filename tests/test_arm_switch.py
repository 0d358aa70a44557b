"""A rig's own arm switch, bound by the binding: the controller arms only while it is at ARM.

Real processes on a real bus: the emulator plays the example rig in its own frames, the
controller is bound to it with the panel's RigPanel.ArmSwitch, and this test is the
panel, sending the switch's frames as the rig's DBC lays them out.
"""

from __future__ import annotations

import json
import signal
from dataclasses import dataclass

import can
import cantools
import pytest
import yaml
from helpers import RIG_DBC, arming_log, start

from hilrig.bus import BusConfig, open_bus
from hilrig.nodes.common import HeartbeatState
from hilrig.protocol import Codec
from hilrig.protocol.binding import BINDING_DIR

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

#: Heartbeats (10 Hz) that must all say the same before the test takes it as the state.
SETTLED = 5


def _switch_binding(tmp_path):
    binding = yaml.safe_load((BINDING_DIR / "rig_example.yaml").read_text())
    binding["dbc"] = str(RIG_DBC)
    binding["messages"]["RigPanel"] = {"protection": "none"}
    binding["arm"] = {"message": "RigPanel", "signal": "ArmSwitch", "armed": "ARM"}
    path = tmp_path / "switch.yaml"
    path.write_text(yaml.safe_dump(binding))
    return path


class Panel:
    """The rig's operator panel: its RigPanel frames every 100 ms, and the controller's heartbeats read back."""

    def __init__(self, bus_yaml) -> None:
        self.bus = open_bus(BusConfig.model_validate(yaml.safe_load(bus_yaml.read_text())))
        self.panel = cantools.database.load_file(str(RIG_DBC)).get_message_by_name("RigPanel")
        self.codec = Codec()
        self.hb = self.codec.frame_id("ControllerHeartbeat")
        self.task: can.broadcastmanager.CyclicSendTaskABC | None = None

    def switch(self, position: str) -> None:
        """The key at *position*: sent at once, as a panel sends a change, then every cycle.

        The cycle is python-can's cyclic task, at RigPanel's GenMsgCycleTime.
        """
        msg = can.Message(
            arbitration_id=self.panel.frame_id, data=self.panel.encode({"ArmSwitch": position}), is_extended_id=True
        )
        if self.task is None:
            self.task = self.bus.send_periodic(msg, self.panel.cycle_time / 1000)
        else:
            self.task.modify_data(msg)
            self.bus.send(msg)

    def silence(self) -> None:
        """The panel stops sending (unplugged, or its node died)."""
        assert self.task is not None
        self.task.stop()
        self.task = None

    def settles_at(self, state: HeartbeatState, limit: int = 50) -> bool:
        """Whether the controller's heartbeat comes to say *state*, SETTLED times in a row, within *limit* of them.

        What queued up before is read away first: it tells of the state before the last move.
        """
        while self.bus.recv(0.0) is not None:
            pass
        run = 0
        for _ in range(limit):
            msg = self.bus.recv(5.0)
            while msg is not None and msg.arbitration_id != self.hb:
                msg = self.bus.recv(5.0)
            assert msg is not None, "no controller heartbeat"
            run = run + 1 if int(self.codec.decode(msg, check_sequence=False)["State"]) == state else 0
            if run >= SETTLED:
                return True
        return False

    def close(self) -> None:
        if self.task is not None:
            self.task.stop()
        self.bus.shutdown()


@dataclass
class Ended:
    """A controller stopped: what it printed, and its arming log (what, and by whom; no times)."""

    out: str
    arming: list[tuple[str, str]]


def _bound_rig(nodes, path):
    """The emulator playing the example rig and a controller bound to it with the switch; the controller's process."""
    nodes("plant", "--mode", "realtime", "--binding", str(path))
    return nodes("controller", "--binding", str(path))


def _stop(controller, tmp_path) -> Ended:
    controller.send_signal(signal.SIGTERM)
    out, _ = controller.communicate(timeout=30)
    ctl = json.loads((tmp_path / "controller" / "controller.json").read_text())
    return Ended(out, arming_log(ctl))


def test_the_rigs_arm_switch_permits_arms_by_hand_and_disarms(tmp_path, udp_bus, nodes):
    path = _switch_binding(tmp_path)
    controller = _bound_rig(nodes, path)
    panel = Panel(udp_bus)
    try:
        panel.switch("SAFE")
        # An operator's ARM is refused while the switch is at SAFE.
        arm = start(["arm", "--bus", str(udp_bus), "--binding", str(path), "--yes", "--no-probe"])
        assert arm.wait(timeout=60) == 0, arm.communicate()
        assert panel.settles_at(HeartbeatState.PREOPERATIONAL)
        # The key turned to ARM: armed, by hand; back to SAFE: disarmed.
        panel.switch("ARM")
        assert panel.settles_at(HeartbeatState.OPERATIONAL), "the switch at ARM did not arm the controller"
        panel.switch("SAFE")
        assert panel.settles_at(HeartbeatState.PREOPERATIONAL), "the switch at SAFE did not disarm it"
    finally:
        panel.close()
    ended = _stop(controller, tmp_path)
    assert "not armed by the operator: the rig's arm switch is at SAFE" in ended.out, ended.out
    assert ended.arming == [("armed", "rig's arm switch"), ("disarmed", "rig's arm switch")], ended.arming


def test_a_silent_arm_switch_disarms_and_a_panel_back_at_arm_arms_nothing(tmp_path, udp_bus, nodes):
    path = _switch_binding(tmp_path)
    controller = _bound_rig(nodes, path)
    panel = Panel(udp_bus)
    try:
        panel.switch("SAFE")
        panel.switch("ARM")
        assert panel.settles_at(HeartbeatState.OPERATIONAL), "the switch at ARM did not arm the controller"
        # The panel goes silent with its key at ARM: past its max age (250 ms), disarmed.
        panel.silence()
        assert panel.settles_at(HeartbeatState.PREOPERATIONAL), "a silent switch left the controller armed"
        # Back, still at ARM: nothing arms until the key is seen at SAFE again.
        panel.switch("ARM")
        assert not panel.settles_at(HeartbeatState.OPERATIONAL, limit=15), "a panel back at ARM armed the controller"
        panel.switch("SAFE")
        panel.switch("ARM")
        assert panel.settles_at(HeartbeatState.OPERATIONAL), "SAFE then ARM did not arm it again"
    finally:
        panel.close()
    ended = _stop(controller, tmp_path)
    assert "the rig's arm switch (RigPanel) was not heard for 250 ms" in ended.out, ended.out
    assert ended.arming == [
        ("armed", "rig's arm switch"),
        ("disarmed", "rig's arm switch (silent)"),
        ("armed", "rig's arm switch"),
    ], ended.arming
