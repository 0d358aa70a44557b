"""The monitor's channel mapper, fed real DBC frames (encoded and decoded by the codec) in a given read order.

No bus: the order in which a socket is handed two senders' frames is what is under test, and
the kernel hands them out of stamp order only now and then (see hilrig.protocol.steps.Answers).
"""

import can
import pytest

from hilrig.observe.channels import ChannelMapper
from hilrig.protocol import Codec
from hilrig.protocol.decoding import FrameDecoder

DT = 0.01


def frame(codec: Codec, name: str, stamp: float, **signals: float) -> can.Message:
    msg = codec.encode(name, signals)
    msg.timestamp = stamp
    return msg


def latencies(messages: list[can.Message]) -> list[tuple[float, float]]:
    mapper, dec = ChannelMapper(DT, None, 500_000), FrameDecoder()
    out = []
    for msg in messages:
        f = dec.decode(msg)
        assert not isinstance(f, Exception), f
        out += [(s.sim_time, s.value) for s in mapper.feed(f, msg.timestamp) if s.path == "/timing/latency_us"]
    return out


def test_a_command_read_before_its_sensor_frame_gets_its_latency_from_the_stamps():
    c = Codec()  # alive counters are per message, so one codec encodes both frames in either order
    sensor = frame(c, "Sensor", 1.000000, Step=7, Status=0, YawAngle=1.0, YawRate=0.0)
    command = frame(c, "ServoCommand", 1.000300, Step=7, Mode=0, Command=0.5)
    assert latencies([sensor, command]) == [(pytest.approx(0.07), pytest.approx(300))]
    assert latencies([command, sensor]) == [(pytest.approx(0.07), pytest.approx(300))]


def test_a_command_stamped_before_its_sensor_frame_has_no_latency():
    # A controller on its own timer commanded before the platform's late frame: no response to time.
    c = Codec()
    command = frame(c, "ServoCommand", 1.000300, Step=7, Mode=0, Command=0.5)
    sensor = frame(c, "Sensor", 1.004000, Step=7, Status=0, YawAngle=1.0, YawRate=0.0)
    assert latencies([command, sensor]) == []
