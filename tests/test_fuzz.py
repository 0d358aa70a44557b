"""Bad input never ends in a traceback: the frame decoder, the E2E check and the config loaders (hypothesis).

And a real node, fed random frames on a real bus, keeps running and counts each one it dropped.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path

import can
import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from firmware_model import ConfigError
from hilrig.bus import BusConfig, open_bus
from hilrig.errors import ProtocolError
from hilrig.protocol import Codec
from hilrig.protocol.e2e import E2EStatus, crc_ok
from hilrig.protocol.vocabulary import MessageId
from hilrig.scenario import load_scenario, resolve_scenario_path

CODEC = Codec()
KNOWN_IDS = [int(m) for m in MessageId]

frame_ids = st.one_of(st.sampled_from(KNOWN_IDS), st.integers(0, 0x7FF))
payloads = st.binary(min_size=0, max_size=8)


@settings(max_examples=2000, deadline=None)
@given(frame_ids, payloads, st.booleans())
def test_decoding_any_frame_gives_a_status_or_a_protocol_error(frame_id, data, extended):
    msg = can.Message(arbitration_id=frame_id, data=data, is_extended_id=extended)
    try:
        f = CODEC.decode(msg)
    except ProtocolError as exc:
        assert str(exc), "the error says what was wrong"
        return
    assert isinstance(f.status, E2EStatus)
    assert f.frame_id == frame_id and not extended


@settings(max_examples=500, deadline=None)
@given(st.sampled_from([m.name for m in CODEC.db.messages if "CRC" in {s.name for s in m.signals}]), payloads)
def test_the_e2e_check_rejects_any_payload_whose_crc_does_not_match(name, data):
    m = CODEC.db.get_message_by_name(name)
    data = (data + bytes(8))[: m.length]
    msg = can.Message(arbitration_id=m.frame_id, data=data, is_extended_id=False)
    f = Codec().decode(msg)
    assert (f.status is E2EStatus.WRONGCRC) == (not crc_ok(data, m.frame_id))


PAPER_YAML = yaml.safe_load(resolve_scenario_path("paper_fig4").read_text())
leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=False, allow_infinity=False, width=32), max_size=3),
)


def _paths(d: object, prefix: tuple = ()) -> list[tuple]:
    if isinstance(d, dict):
        out = [prefix] if prefix else []
        for k, v in d.items():
            out += _paths(v, (*prefix, k))
        return out
    return [prefix]


PATHS = _paths(PAPER_YAML)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from(PATHS), leaf), min_size=1, max_size=3), st.booleans())
def test_a_mutated_scenario_loads_or_gets_a_config_error_naming_the_file(tmp_path, mutations, extra_key):
    data = json.loads(json.dumps(PAPER_YAML))
    for path, value in mutations:
        node = data
        for key in path[:-1]:
            node = node[key] if isinstance(node, dict) and isinstance(node.get(key), dict) else None
            if node is None:
                break
        if isinstance(node, dict):
            node[path[-1]] = value
    if extra_key:
        data["no_such_key"] = 1
    p = tmp_path / "mutated.yaml"
    p.write_text(yaml.safe_dump(data, allow_unicode=True))
    try:
        load_scenario(p)
    except ConfigError as exc:
        assert str(p) in str(exc)
    else:
        assert not extra_key, "an unknown key is an error"


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(max_size=200))
def test_any_text_as_a_scenario_file_loads_or_gets_a_config_error(tmp_path, text):
    p = tmp_path / "text.yaml"
    p.write_text(text)
    try:
        load_scenario(p)
    except ConfigError as exc:
        assert str(p) in str(exc)


#: What a node is fed: the protected messages it listens to, each payload with a CRC that
#: does not match, and wrong lengths. Unprotected control messages (EmergencyStop,
#: OperatorControl) act on any well-formed frame by design, so random ones are left out:
#: on a real bus, who may send them is the bus's trust boundary, not the codec's.
FUZZED = [MessageId.ServoCommand, MessageId.RunControl, MessageId.FaultSchedule]
PLATFORM_SENDS = {MessageId.Sensor, MessageId.PlantTelemetry, MessageId.ServoFeedback}


def test_a_real_node_fed_random_frames_keeps_streaming_and_counts_every_one_it_dropped(tmp_path, udp_bus):
    from test_rig_processes import start

    rng = np.random.default_rng(7)
    out = tmp_path / "plant"
    plant = start(["plant", "paper_fig4", "--mode", "realtime", "--bus", str(udp_bus), "--out", str(out)])
    assert plant.stdout is not None and plant.stdout.readline().strip() == "READY plant"
    n = 400
    sent = {"crc": 0, "length": 0}
    with open_bus(BusConfig.model_validate(yaml.safe_load(Path(udp_bus).read_text()))) as bus:
        feedback = CODEC.frame_id("ServoFeedback")
        # The platform streams: it has dropped what queued before it listened, and reads now.
        while (msg := bus.recv(10.0)) is not None and msg.arbitration_id != feedback:
            pass
        assert msg is not None, "the platform does not stream"
        for i in range(n):
            fid = int(FUZZED[i % len(FUZZED)])
            length = CODEC.db.get_message_by_frame_id(fid).length
            if i % 4 == 3:
                size = int(rng.choice([s for s in range(9) if s != length]))
                sent["length"] += 1
            else:
                size = length
                sent["crc"] += 1
            data = bytearray(rng.integers(0, 256, size, dtype=np.uint8).tobytes())
            if size == length and crc_ok(data, fid):
                data[0] ^= 0xFF  # never a valid frame by chance
            bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
            # Paced by the platform's own stream, one random frame per frame it sends (this
            # bus also hands back our own frames): a flood, but not one the socket drops.
            while (msg := bus.recv(1.0)) is not None and msg.arbitration_id not in PLATFORM_SENDS:
                pass
            assert msg is not None, "the platform stopped streaming"
        # Still streaming after the flood. A platform step reads what queued before its
        # Sensor frame, then sends its feedback: two feedback frames after the last random
        # frame, the platform has read them all.
        for _ in range(2):
            while (msg := bus.recv(2.0)) is not None and msg.arbitration_id != feedback:
                pass
            assert msg is not None, "the platform stopped streaming"
    plant.send_signal(signal.SIGTERM)
    assert plant.wait(timeout=30) == 130
    frames = json.loads((out / "plant.json").read_text())["frames"]
    assert frames["crc_errors"] == sent["crc"], frames
    assert frames["undecodable"] == sent["length"], frames
