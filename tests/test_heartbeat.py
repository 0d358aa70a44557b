"""A node's heartbeat keeps its period whatever the period of the loop that polls it."""

import itertools

import can
import pytest

from hilrig.bus import BusConfig
from hilrig.nodes.common import Heartbeat, HeartbeatState
from hilrig.nodes.port import Port
from hilrig.protocol import Codec


def heartbeat_times(loop_period: float, hb_period: float, duration: float, channel: str) -> list[float]:
    """Poll a heartbeat from a loop of *loop_period* (explicit times, as the nodes pass them)."""
    codec = Codec()
    tx = Port(BusConfig(interface="virtual", channel=channel), codec, listens=())
    with can.Bus(interface="virtual", channel=channel) as rx:
        hb = Heartbeat(tx, "PlantHeartbeat", hb_period)
        sent = []
        for k in range(round(duration / loop_period)):
            t = 1000.0 + k * loop_period + 0.0003  # each poll a little after its tick
            hb.poll(t)
            msg = rx.recv(0.0)
            if msg is not None:
                sent.append(t)
        hb.stop()
        last = rx.recv(1.0)
        assert last is not None and codec.decode(last)["State"] == HeartbeatState.STOPPED
    return sent


@pytest.mark.parametrize("loop_period", [0.01, 0.05, 0.1])
def test_heartbeat_period_does_not_stretch_with_a_coarse_loop(loop_period):
    times = heartbeat_times(loop_period, 0.1, 10.0, f"hb-{loop_period}")
    intervals = [b - a for a, b in itertools.pairwise(times)]
    # 100 in 10 s: polled every 50 ms, a grid from `now` instead gave 67 (every 150 ms half the time).
    assert len(times) == pytest.approx(100, abs=1)
    # Each beat on the first poll at or after its due time: never more than one loop period late.
    assert max(intervals) < 0.1 + loop_period + 1e-9


def test_heartbeat_after_a_stall_resumes_its_period_without_a_burst():
    codec = Codec()
    tx = Port(BusConfig(interface="virtual", channel="hb-stall"), codec, listens=())
    with can.Bus(interface="virtual", channel="hb-stall") as rx:
        hb = Heartbeat(tx, "PlantHeartbeat", 0.1)
        for t in (0.0, 0.1, 2.0, 2.01, 2.05, 2.1):  # a 1.9 s stall after t = 0.1
            hb.poll(t)
        count = 0
        while rx.recv(0.0) is not None:
            count += 1
    # 0.0, 0.1, 2.0 and 2.1: one frame after the stall, not the 19 it "owed".
    assert count == 4


def test_a_change_of_state_goes_out_at_the_next_poll_not_a_period_later():
    # The conductor holds a silent controller only while its last heartbeat said
    # OPERATIONAL; a real-time run starts 0.1 s after ARM, one 0.1 s heartbeat period.
    codec = Codec()
    tx = Port(BusConfig(interface="virtual", channel="hb-change"), codec, listens=())
    with can.Bus(interface="virtual", channel="hb-change") as rx:
        hb = Heartbeat(tx, "ControllerHeartbeat", 0.1)
        hb.poll(1000.0)
        first = rx.recv(1.0)
        assert first is not None and codec.decode(first)["State"] == HeartbeatState.PREOPERATIONAL
        hb.poll(1000.01)
        assert rx.recv(0.0) is None, "no beat before its period"
        hb.state = HeartbeatState.OPERATIONAL  # armed, 10 ms into the period
        hb.poll(1000.011)
        armed = rx.recv(1.0)
        assert armed is not None and codec.decode(armed)["State"] == HeartbeatState.OPERATIONAL
        hb.state = HeartbeatState.OPERATIONAL  # the same state again is no change
        hb.poll(1000.02)
        assert rx.recv(0.0) is None
        hb.poll(1000.111)  # and the grid goes on from the change
        assert rx.recv(1.0) is not None
        tx.shutdown()
