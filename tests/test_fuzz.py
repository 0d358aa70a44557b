"""Bad input never ends in a traceback: the frame decoder, the E2E check and the config loaders (hypothesis).

And real nodes, fed random frames of every message on a real bus, keep running and count
each one they dropped; an EmergencyStop of any Source stops them.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path

import can
import cantools
import e2e.p01
import numpy as np
import pytest
import yaml
from helpers import PAPER, start, start_rig, wait_for_frame
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from firmware_model import ConfigError
from hilrig.bus import BusConfig, open_bus
from hilrig.errors import ProtocolError
from hilrig.protocol import Codec
from hilrig.protocol.e2e import E2EStatus, crc_ok
from hilrig.protocol.vocabulary import MessageId
from hilrig.scenario import load_scenario, resolve_scenario_path

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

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


#: What the platform alone is fed, to count exactly: the protected messages it listens to,
#: each payload with a CRC that does not match, and wrong lengths. Every message of the DBC,
#: unprotected ones too, goes to every node in the test after it.
FUZZED = [MessageId.ServoCommand, MessageId.RunControl, MessageId.FaultSchedule]
PLATFORM_SENDS = {MessageId.Sensor, MessageId.PlantTelemetry, MessageId.ServoFeedback}


def test_a_real_node_fed_random_frames_keeps_streaming_and_counts_every_one_it_dropped(tmp_path, udp_bus):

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


#: RunControl's Command values outside its table: a valid frame of one must be ignored, not obeyed.
UNKNOWN_RUN_COMMANDS = [3, *range(6, 16)]
UNKNOWN_OPERATOR_COMMANDS = list(range(3, 16))


def random_frame(rng: np.random.Generator, message: cantools.database.Message) -> can.Message:
    """A frame of *message*'s ID: random bytes at its length, or at a wrong length.

    Random bytes at the right length decode, for an unprotected message, to any value its
    signals can hold: values outside its VAL_ table, modes and sources no node knows. A
    protected message's CRC is made wrong, or, one time in three, right over random values
    (for RunControl, with a Command outside its table, so that no random STOP ends a node;
    OperatorControl's Command is outside its table too, so that no random DISARM does).
    """
    length = message.length
    size = int(rng.choice([s for s in range(9) if s != length])) if rng.random() < 0.25 else length
    data = bytearray(rng.integers(0, 256, size, dtype=np.uint8).tobytes())
    if size == length and message.name == "OperatorControl":  # unprotected: no random DISARM ends the run
        data[0] = (data[0] & 0xF0) | int(rng.choice(UNKNOWN_OPERATOR_COMMANDS))
    if size == length and "CRC" in {s.name for s in message.signals}:
        if rng.random() < 1 / 3:
            if message.name == "RunControl":
                data[1] = (data[1] & 0x0F) | (int(rng.choice(UNKNOWN_RUN_COMMANDS)) << 4)
            e2e.p01.e2e_p01_protect(data, message.frame_id, increment_counter=False)
        elif crc_ok(data, message.frame_id):
            data[0] ^= 0xFF
    return can.Message(arbitration_id=message.frame_id, data=data, is_extended_id=False)


def _known_to_be_read(bus: can.BusABC) -> None:
    """Control frames of unknown commands, then a wait until the controller has surely read them.

    The E-stop that ends the fuzz goes before anything still queued, so a controller behind
    never counts the frames it had not read (a CI run here: 1 of 117 OperatorControl frames).
    These come first, and the wait is for a command answering a sensor frame sent after them:
    the controller takes its frames in order. RunControl's 16 counters in a row: its E2E check
    takes them from the first that falls in its window.
    """
    for _ in range(16):
        bus.send(CODEC.encode("RunControl", {"Command": UNKNOWN_RUN_COMMANDS[0], "Mode": 0, "Arg": 0}))
        bus.send(CODEC.encode("OperatorControl", {"Command": 7, "Mode": 0, "Session": 0}))
    sensor, command = CODEC.frame_id("Sensor"), CODEC.frame_id("ServoCommand")
    step = None
    while (msg := bus.recv(5.0)) is not None:
        if msg.arbitration_id == sensor and step is None:
            step = CODEC.decode(msg).signals["Step"]
        elif msg.arbitration_id == command and step is not None and CODEC.decode(msg).signals["Step"] == step:
            return
    raise AssertionError(f"no command answered the sensor frame of step {step} within 5 s of the last")


def test_every_node_fed_random_frames_of_every_message_runs_on_and_stops_on_a_random_estop(
    tmp_path, udp_bus, nodes, processes
):
    # Every message of the DBC, to every node at once: the rig's three, the logger and the
    # monitor. None may crash, whatever it reads; each counts what it dropped. Then an
    # EmergencyStop whose Source no table names stops every node that obeys one.
    rng = np.random.default_rng(11)
    rig = start_rig(nodes)
    listeners = {
        "logger": processes(["log", str(tmp_path / "fuzz.log"), "--bus", str(udp_bus), "--forever"]),
        "monitor": processes(
            [
                *("monitor", "--out", str(tmp_path / "mon"), "--scenario", str(PAPER)),
                *("--bus", str(udp_bus), "--viewer", "none", "--forever"),
            ]
        ),
    }
    for name, p in listeners.items():
        assert p.stdout is not None and p.stdout.readline().startswith("READY"), name
    wait_for_frame(udp_bus, "ServoCommand", peers=rig)
    fuzzed = [m for m in CODEC.db.messages if m.name != "EmergencyStop"]
    sensor = CODEC.frame_id("Sensor")
    with open_bus(BusConfig.model_validate(yaml.safe_load(Path(udp_bus).read_text()))) as bus:
        _known_to_be_read(bus)
        for _ in range(150):
            for m in fuzzed:
                bus.send(random_frame(rng, m))
            # Paced by the platform: a batch of every message per sensor frame it sends.
            while (msg := bus.recv(2.0)) is not None and msg.arbitration_id != sensor:
                pass
            assert msg is not None, {n: p.poll() for n, p in {**rig, **listeners}.items()}
        stop = CODEC.db.get_message_by_name("EmergencyStop")
        bus.send(can.Message(arbitration_id=stop.frame_id, data=bytes([0xF7, 0x00]), is_extended_id=False))
    for name, p in rig.items():
        _, err = p.communicate(timeout=60)
        assert p.returncode == 4 and "Traceback" not in err, (name, p.returncode, err[-3000:])
    for name, p in listeners.items():
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)
        assert p.returncode in (0, 130) and "Traceback" not in err, (name, p.returncode, err[-3000:])
    ctl = json.loads((tmp_path / "controller" / "controller.json").read_text())
    assert ctl["frames"]["crc_errors"] > 0 and ctl["frames"]["undecodable"] > 0, ctl["frames"]
    ignored = ctl["ignored_control"]  # valid frames of unknown modes and commands: ignored and counted
    # At least the 16 unprotected ones sent first (_known_to_be_read), and what of the fuzz was read.
    assert ignored.get("OperatorControl", 0) >= 16 and ignored.get("RunControl", 0) > 0, ignored
    assert ctl["arming"][-1]["state"] == "estopped", ctl["arming"]
    plant = json.loads((tmp_path / "plant" / "plant.json").read_text())
    assert plant["frames"]["crc_errors"] > 0 and plant["outcome"] == "emergency_stop", plant["frames"]
