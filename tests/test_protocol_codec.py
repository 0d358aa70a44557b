"""The DBC through cantools, and E2E Profile 1 protection on the control path."""

import re

import can
import cantools
import pytest

from hilrig.errors import ProtocolError
from hilrig.protocol import DBC_PATH, Codec, E2EStatus


def crc8_sae_j1850_p01(data: bytes) -> int:
    """Independent oracle: the CRC-8 SAE J1850 polynomial 0x1D, bitwise, as Profile 1 uses it.

    The SAE J1850 routine itself has init 0xFF and xor-out 0xFF, but Profile 1 calls it
    with start value 0xFF as a continuation (the routine XORs it with 0xFF, giving 0x00)
    and XORs the result with 0xFF again, so over the whole buffer: init 0x00, no xor-out.
    """
    crc = 0x00
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def sensor(codec, step=3, angle=12.345, rate=-1.5):
    return codec.encode("Sensor", {"Status": 0, "Step": step, "YawAngle": angle, "YawRate": rate})


def test_dbc_defines_every_frame_of_the_protocol():
    db = cantools.database.load_file(str(DBC_PATH))
    names = {m.name for m in db.messages}
    assert {
        "Sensor",
        "Reference",
        "ServoCommand",
        "ServoFeedback",
        "ControllerTelemetry",
        "RunControl",
        "OperatorControl",
        "EmergencyStop",
        "PlantHeartbeat",
        "ControllerHeartbeat",
    } <= names
    for name in ("Sensor", "Reference", "ServoCommand", "ServoFeedback", "RunControl"):
        sig = {s.name: s for s in db.get_message_by_name(name).signals}
        assert (sig["CRC"].start, sig["CRC"].length) == (0, 8)
        assert (sig["Counter"].start, sig["Counter"].length) == (8, 4)


def test_round_trip_within_resolution():
    tx, rx = Codec(), Codec()
    f = rx.decode(sensor(tx, angle=12.3456, rate=-1.5004))
    assert f.name == "Sensor" and f.status is E2EStatus.INITIAL
    assert f["YawAngle"] == pytest.approx(12.3456, abs=0.0005)
    assert f["YawRate"] == pytest.approx(-1.5004, abs=0.0005)
    cmd = rx.decode(tx.encode("ServoCommand", {"Mode": 1, "Step": 9, "Command": 9.87654}))
    assert cmd["Command"] == pytest.approx(9.87654, abs=0.00005)


def test_crc_is_sae_j1850_over_data_id_and_payload():
    msg = sensor(Codec())
    data_id = msg.arbitration_id
    # Profile 1, data ID mode BOTH: low byte, high byte of the ID, then the payload after the CRC byte.
    expected = crc8_sae_j1850_p01(bytes([data_id & 0xFF, data_id >> 8]) + bytes(msg.data[1:]))
    assert msg.data[0] == expected


def test_corruption_and_misaddressing_are_detected():
    tx, rx = Codec(), Codec()
    good = sensor(tx)
    bad = can.Message(arbitration_id=good.arbitration_id, data=bytearray(good.data), is_extended_id=False)
    bad.data[4] ^= 0x10
    assert rx.decode(bad).status is E2EStatus.WRONGCRC
    # The same payload under the Reference ID: the data ID is in the CRC, so it fails.
    moved = can.Message(arbitration_id=tx.frame_id("Reference"), data=good.data, is_extended_id=False)
    assert rx.decode(moved).status is E2EStatus.WRONGCRC


def test_counter_sequence_loss_repetition_and_reordering():
    tx, rx = Codec(), Codec()
    frames = [sensor(tx, step=i) for i in range(20)]
    assert [rx.decode(frames[i]).status for i in range(3)] == [E2EStatus.INITIAL, E2EStatus.OK, E2EStatus.OK]
    assert rx.decode(frames[2]).status is E2EStatus.REPEATED
    f = rx.decode(frames[4])  # frame 3 lost
    assert f.status is E2EStatus.OKSOMELOST and f.lost == 1
    assert rx.decode(frames[3]).status is E2EStatus.WRONGSEQUENCE  # from the past
    # The counter wraps 14 -> 0, and the wrap is in sequence.
    seq = Codec()
    statuses = [seq.decode(m).status for m in (sensor(tx) for _ in range(40))]
    assert statuses[0] is E2EStatus.INITIAL and set(statuses[1:]) == {E2EStatus.OK}


def test_unknown_and_malformed_frames_raise_protocol_errors():
    rx = Codec()
    with pytest.raises(ProtocolError, match="unexpected 11-bit frame ID 0x555"):
        rx.decode(can.Message(arbitration_id=0x555, data=b"\0" * 8, is_extended_id=False))
    with pytest.raises(ProtocolError, match="Sensor: 3 data bytes, the DBC says 8"):
        rx.decode(can.Message(arbitration_id=0x100, data=b"\0" * 3, is_extended_id=False))


def test_out_of_range_values_saturate_instead_of_wrapping():
    rx = Codec()
    f = rx.decode(Codec().encode("ServoCommand", {"Mode": 1, "Step": 0, "Command": 1e6}))
    assert f["Command"] == pytest.approx(52.4287)


def test_out_of_range_values_saturate_at_both_ends():
    # The codec saturates by itself, then has cantools encode unchecked: whatever it is
    # given, what goes out is a value the DBC allows.
    rx = Codec()
    for given, sent in ((-1e6, -52.4288), (float("-inf"), -52.4288), (float("inf"), 52.4287)):
        f = rx.decode(Codec().encode("ServoCommand", {"Mode": 1, "Step": 0, "Command": given}), check_sequence=False)
        assert f["Command"] == pytest.approx(sent), given


def test_encoding_with_a_signal_missing_or_unknown_names_it():
    codec = Codec()
    with pytest.raises(ProtocolError, match=r"ServoCommand: missing Command \(its signals: "):
        codec.encode("ServoCommand", {"Mode": 1, "Step": 0})
    with pytest.raises(ProtocolError, match=r"ServoCommand: no signal Comand in it"):
        codec.encode("ServoCommand", {"Mode": 1, "Step": 0, "Command": 1.0, "Comand": 1.0})


RIG_DBC = """VERSION ""

NS_ :

BS_:

BU_: RIG

BO_ 2566914048 YawSensor: 8 RIG
 SG_ Counter : 0|4@1+ (1,0) [0|14] "" Vector__XXX
 SG_ Angle : 23|16@0- (0.01,0) [-327.68|327.67] "deg" Vector__XXX

BO_ 291 Other: 2 RIG
 SG_ Value : 0|16@1+ (1,0) [0|65535] "" Vector__XXX
"""


def test_a_dbc_with_29_bit_ids_and_big_endian_signals_encodes_and_decodes(tmp_path):
    # A real rig's sensor node: a 29-bit ID (0x1900_0000 | extended flag in the DBC's number),
    # a big-endian angle at another scale, and a bare alive counter instead of E2E P01.
    path = tmp_path / "rig.dbc"
    path.write_text(RIG_DBC)
    tx, rx = Codec(path), Codec(path)
    msg = tx.encode("YawSensor", {"Angle": -12.34})
    assert msg.is_extended_id and msg.arbitration_id == 0x19000000
    f = rx.decode(msg)
    assert f.name == "YawSensor" and f["Angle"] == pytest.approx(-12.34) and f.status is E2EStatus.INITIAL
    assert rx.decode(tx.encode("YawSensor", {"Angle": 1.0})).status is E2EStatus.OK, "the alive counter is checked"
    # The same number as an 11-bit ID, or an 11-bit frame sent as 29-bit, is another frame.
    with pytest.raises(ProtocolError, match=re.escape("unexpected 29-bit frame ID 0x123 (not in rig.dbc)")):
        rx.decode(can.Message(arbitration_id=0x123, data=b"\0\0", is_extended_id=True))
    assert not tx.encode("Other", {"Value": 7}).is_extended_id
