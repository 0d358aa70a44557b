"""The plant arms only on a controller that is alive now, not on heartbeats queued in the past."""

import threading

import can
import pytest
from helpers import PAPER, udp_bus_config

from hilrig.bus import load_bus_config, open_bus
from hilrig.errors import PeerLostError
from hilrig.nodes.plant_node import PlantNode
from hilrig.protocol import Codec
from hilrig.scenario import load_scenario

# A socketcan receive queue holds a few hundred frames; more than that overflowed it (and
# the first fresh frame then showed a counter jump) when the plant took long to start.
QUEUED = 300


def test_heartbeats_queued_before_the_plant_listened_do_not_arm_it(tmp_path):
    bus_cfg = load_bus_config(udp_bus_config(tmp_path))
    scenario = load_scenario(PAPER)
    scenario = scenario.model_copy(update={"timing": scenario.timing.model_copy(update={"startup_timeout_s": 0.3})})
    node = PlantNode(scenario, bus_cfg, "lockstep", tmp_path)
    codec = Codec()
    try:
        with open_bus(bus_cfg) as controller, open_bus(bus_cfg) as witness:
            # A controller that sent its heartbeats and died before the plant read any.
            for _ in range(QUEUED):
                controller.send(codec.encode("ControllerHeartbeat", {"State": 127}))
                assert witness.recv(5.0) is not None, "the heartbeat did not reach the bus"
        with pytest.raises(PeerLostError, match="no controller heartbeat"):
            node.wait_for_controller()
        assert node.frames.discarded_backlog > 0
        assert "armed" not in node.events
        assert node.frames.anomalies == {}
    finally:
        node.bus.shutdown()


def test_a_live_controller_arms_the_plant_after_a_backlog(tmp_path):
    bus_cfg = load_bus_config(udp_bus_config(tmp_path))
    node = PlantNode(load_scenario(PAPER), bus_cfg, "lockstep", tmp_path)
    codec = Codec()
    stop = threading.Event()

    def heartbeats(bus: can.BusABC) -> None:
        # A controller that is alive: its heartbeat every 50 ms, counter running.
        while not stop.wait(0.05):
            bus.send(codec.encode("ControllerHeartbeat", {"State": 127}))

    try:
        with open_bus(bus_cfg) as dead:
            for _ in range(QUEUED):
                dead.send(codec.encode("ControllerHeartbeat", {"State": 127}))
        with open_bus(bus_cfg) as controller:
            beating = threading.Thread(target=heartbeats, args=(controller,), daemon=True)
            beating.start()
            try:
                node.wait_for_controller()
            finally:
                stop.set()
                beating.join()
            assert node.events == ["armed"]
            assert node.frames.discarded_backlog > 0
            assert node.frames.anomalies == {}
            while True:
                msg = controller.recv(5.0)
                assert msg is not None, "no ARM frame from the plant"
                if msg.arbitration_id == codec.frame_id("RigControl"):
                    assert codec.decode(msg)["Command"] == 1
                    break
    finally:
        node.bus.shutdown()
