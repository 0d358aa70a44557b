"""The conductor arms only on a controller that is alive now, not on heartbeats queued in the past.

(These were the plant's tests until the conductor took over arming: same assertions.)
"""

import threading

import can
import pytest
from helpers import PAPER, udp_bus_config

from hilrig.bus import load_bus_config, open_bus
from hilrig.errors import PeerLostError
from hilrig.nodes.conductor import ConductorNode
from hilrig.protocol import Codec
from hilrig.protocol.vocabulary import RunControlCommand
from hilrig.scenario import load_scenario

# A socketcan receive queue holds a few hundred frames; more than that overflowed it (and
# the first fresh frame then showed a counter jump) when a node took long to start.
QUEUED = 300


def test_heartbeats_queued_before_the_conductor_listened_do_not_arm_the_rig(tmp_path):
    bus_cfg = load_bus_config(udp_bus_config(tmp_path))
    scenario = load_scenario(PAPER)
    scenario = scenario.model_copy(update={"timing": scenario.timing.model_copy(update={"startup_timeout_s": 0.3})})
    node = ConductorNode(scenario, bus_cfg, "lockstep", tmp_path)
    codec = Codec()
    try:
        with open_bus(bus_cfg) as controller, open_bus(bus_cfg) as witness:
            # A controller that sent its heartbeats and died before the conductor read any.
            for _ in range(QUEUED):
                controller.send(codec.encode("ControllerHeartbeat", {"State": 127}))
                assert witness.recv(5.0) is not None, "the heartbeat did not reach the bus"
        with pytest.raises(PeerLostError, match="a controller heartbeat"):
            node.wait_for_peers()
        assert node.report.frames.discarded_backlog > 0
        assert node.events == []
        assert node.report.frames.anomalies == {}
    finally:
        node.port.shutdown()
        node.trace.close()


def test_a_live_controller_is_armed_after_a_backlog(tmp_path):
    bus_cfg = load_bus_config(udp_bus_config(tmp_path))
    node = ConductorNode(load_scenario(PAPER), bus_cfg, "lockstep", tmp_path)
    codec = Codec()
    stop = threading.Event()

    def heartbeats(bus: can.BusABC) -> None:
        # A controller and an emulator that are alive: heartbeats every 50 ms, counters running.
        while not stop.wait(0.05):
            bus.send(codec.encode("ControllerHeartbeat", {"State": 127}))
            bus.send(codec.encode("PlantHeartbeat", {"State": 5}))

    try:
        with open_bus(bus_cfg) as dead:
            for _ in range(QUEUED):
                dead.send(codec.encode("ControllerHeartbeat", {"State": 127}))
        with open_bus(bus_cfg) as peers:
            beating = threading.Thread(target=heartbeats, args=(peers,), daemon=True)
            beating.start()
            try:
                node.wait_for_peers()
                node.begin_lockstep()
            finally:
                stop.set()
                beating.join()
            assert node.events == ["armed and started"]
            assert node.report.frames.discarded_backlog > 0
            assert node.report.frames.anomalies == {}
            while True:
                msg = peers.recv(5.0)
                assert msg is not None, "no ARM frame from the conductor"
                if msg.arbitration_id == codec.frame_id("RunControl"):
                    assert codec.decode(msg)["Command"] == RunControlCommand.ARM
                    break
    finally:
        node.port.shutdown()
        node.trace.close()
