"""The conductor arms only on a controller that is alive now, not on heartbeats queued in the past.

(These were the plant's tests until the conductor took over arming: same assertions.)
"""

import os
import platform
import signal
import sys
import threading
import time
from pathlib import Path

import can
import pytest
from helpers import PAPER, udp_bus_config

from hilrig.bus import load_bus_config, open_bus
from hilrig.errors import PeerLostError
from hilrig.nodes.common import PEER_DIED_SIGNALS
from hilrig.nodes.conductor import ConductorNode
from hilrig.protocol import Codec
from hilrig.protocol.vocabulary import RunControlCommand
from hilrig.scenario import load_scenario
from hilrig.verdict.reports import Outcome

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


#: The calls a waiting thread sleeps in: poll, select, pselect6, ppoll, and clock_nanosleep.
SOCKET_WAITS = {"x86_64": {"7", "23", "270", "271"}, "aarch64": {"72", "73"}}
SLEEPS = {"x86_64": {"230"}, "aarch64": {"115"}}


def signal_when_sleeping_in(calls: set[str], sig: int) -> None:
    """Send *sig* to this process once its main thread sleeps in one of *calls* (a thread polls /proc for it)."""
    main = threading.get_native_id()

    def wait_then_signal() -> None:
        syscall = Path(f"/proc/self/task/{main}/syscall")  # "running", or the number of the call it sleeps in
        while syscall.read_text().split()[0] not in calls:
            time.sleep(0.001)  # polling what the thread does: the wait is for that, not for a time
        os.kill(os.getpid(), sig)

    threading.Thread(target=wait_then_signal, daemon=True).start()


@pytest.mark.skipif(sys.platform != "linux" or platform.machine() not in SOCKET_WAITS, reason="reads Linux's /proc")
def test_a_peer_that_dies_while_the_conductor_is_in_a_bus_call_is_lost_not_a_bus_failure(tmp_path):
    # `hilrig run` signals the conductor that the plant's process died, and the signal lands
    # wherever the conductor is: often inside python-can, whose udp bus wraps an OSError in
    # its select() and any Exception in its unpacking as a CanError (once in 402 tests, a
    # killed plant read bus_lost).
    scenario = load_scenario(PAPER)
    scenario = scenario.model_copy(update={"timing": scenario.timing.model_copy(update={"startup_timeout_s": 60.0})})
    node = ConductorNode(scenario, load_bus_config(udp_bus_config(tmp_path)), "lockstep", tmp_path)
    arch, sig = platform.machine(), PEER_DIED_SIGNALS["plant"]
    previous = signal.signal(sig, node._peer_died)
    try:
        signal_when_sleeping_in(SOCKET_WAITS[arch], sig)
        with pytest.raises(BaseException) as caught:
            node.port.bus.recv(30.0)  # blocks in select() on the real udp socket
        assert not isinstance(caught.value, can.CanError), f"python-can wrapped it: {caught.value!r}"
        # The whole node: the signal lands in its sleep between looks at the bus, or in one.
        signal_when_sleeping_in(SOCKET_WAITS[arch] | SLEEPS[arch], sig)
        with pytest.raises(PeerLostError, match="plant lost: its process died"):
            node.run()
        assert node.outcome is Outcome.PLANT_LOST
    finally:
        signal.signal(sig, previous)
        node.close()
