"""The frame map: a rig's own DBC bound to hilrig's roles by configuration, checked when loaded."""

from __future__ import annotations

import math
import re
from pathlib import Path

import can
import cantools
import pytest
import yaml
from helpers import run_hilrig

from hilrig.bus import free_udp_port, loopback_bus, open_bus
from hilrig.errors import ConfigError, ProtocolError
from hilrig.nodes.port import Port
from hilrig.nodes.references import ReferenceBook
from hilrig.protocol import Codec, E2EStatus
from hilrig.protocol.binding import BINDING_DIR, describe, hilrig_binding, load_binding
from hilrig.protocol.fresh import FreshValues
from hilrig.protocol.steps import RunStart, StreamSteps

RIG = BINDING_DIR / "rig_example.yaml"
DEG_PER_RAD = 180.0 / math.pi


def test_hilrig_own_dbc_is_a_binding_like_any_other():
    b = hilrig_binding()
    assert b.trigger is not None and b.trigger.name == "Sensor" and b.lockstep_capable
    assert (b.yaw_angle.signal, b.yaw_rate.signal, b.servo_command.signal) == ("YawAngle", "YawRate", "Command")
    # Periods come from the DBC's GenMsgCycleTime (10 ms), the value name ARMED from its VAL_ table.
    assert b.messages["Sensor"].period_s == pytest.approx(0.010)
    assert b.command_signals(1.5, step=7) == {"Mode": 1.0, "Step": 7, "Command": 1.5}
    tx, rx = Codec(binding=b), Codec()
    f = rx.decode(tx.encode("ServoCommand", b.command_signals(1.5, step=7)))
    assert f.status is E2EStatus.INITIAL and f["Command"] == pytest.approx(1.5) and f["Step"] == 7


def test_a_rig_dbc_with_29_bit_ids_big_endian_radians_and_alive_counters_round_trips():
    b = load_binding(RIG)
    assert b.trigger is not None and b.trigger.name == "YawAngleMsg" and not b.lockstep_capable
    assert all(m.extended for m in b.messages.values())
    assert b.messages["ServoFb"].period_s == pytest.approx(0.020)  # the feedback at half the control rate
    platform, controller = Codec(binding=b), Codec(binding=b)
    # The platform's side: hilrig's deg converted to the rig's rad, big-endian, 29-bit.
    angle = b.yaw_angle
    msg = platform.encode("YawAngleMsg", angle.message.fill({angle.signal: angle.from_hilrig(-12.5)}))
    assert msg.is_extended_id and msg.arbitration_id == angle.message.frame_id and len(msg.data) == 4
    raw = int.from_bytes(msg.data[1:3], "big", signed=True)  # big-endian on the wire, 1e-4 rad a bit
    assert raw == round(math.radians(-12.5) / 1e-4)
    f = controller.decode(msg)
    assert f.status is E2EStatus.INITIAL and angle.to_hilrig(f["AngleRad"]) == pytest.approx(-12.5, abs=0.006)
    # The bare 8-bit alive counter is checked: the next frame is OK, one skipped is a loss.
    assert (
        controller.decode(platform.encode("YawAngleMsg", angle.message.fill({"AngleRad": 0.0}))).status is E2EStatus.OK
    )
    platform.skip_counter("YawAngleMsg", 1)
    later = controller.decode(platform.encode("YawAngleMsg", angle.message.fill({"AngleRad": 0.0})))
    assert later.status is E2EStatus.OKSOMELOST and later.lost == 1
    # No protection on the gyro: its frames are taken as they come.
    rate = controller.decode(platform.encode("YawRateMsg", {"RateRadS": 0.5}))
    assert rate.status is E2EStatus.UNPROTECTED and b.yaw_rate.to_hilrig(rate["RateRadS"]) == pytest.approx(
        0.5 * DEG_PER_RAD
    )
    # The command: servo deg to mrad, Enable from its VAL_ name, the 4-bit counter filled in.
    cmd = controller.encode("ServoCmd", b.command_signals(-20.0))
    back = platform.decode(cmd)
    assert back["Enable"] == 1 and b.servo_command.to_hilrig(back["PosMrad"]) == pytest.approx(-20.0, abs=0.006)
    # hilrig's own messages stay on the same codec, beside the rig's.
    assert platform.decode(controller.encode("RunControl", {"Command": 1, "Mode": 2, "Arg": 0})).name == "RunControl"


def write_binding(tmp_path: Path, **changes: object) -> Path:
    """The example binding with *changes* (dotted keys), next to a copy of its DBC."""
    data = yaml.safe_load(RIG.read_text())
    for key, value in changes.items():
        *parents, leaf = key.split(".")
        node = data
        for part in parents:
            node = node.setdefault(part, {})
        if value is None:
            node.pop(leaf, None)
        else:
            node[leaf] = value
    (tmp_path / "rig_example.dbc").write_text((BINDING_DIR / "rig_example.dbc").read_text())
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"signals.yaw_rate.signal": "RateDegS"},
            "signals.yaw_rate.signal: no signal 'RateDegS' in YawRateMsg; known: RateRadS",
        ),
        ({"signals.yaw_angle.message": "Angle"}, "signals.yaw_angle.message: no message 'Angle' in rig_example.dbc"),
        ({"messages.YawRateMsg": None}, "signals.yaw_rate.message: 'YawRateMsg' has no entry under messages"),
        ({"messages.ServoCmd.fixed": {}}, "messages.ServoCmd.fixed: hilrig sends ServoCmd and must fill Enable"),
        (
            {"messages.ServoCmd.fixed.Enable": "ON"},
            "fixed.Enable: 'ON' is not a value name of Enable; known: HOLD, FOLLOW",
        ),
        ({"messages.YawAngleMsg.counter": "Cnt"}, "messages.YawAngleMsg.counter: no signal 'Cnt' in YawAngleMsg"),
        (
            {"trigger": "ServoFb"},
            "trigger: 'ServoFb' is not a sensor message; give one of: YawAngleMsg, YawRateMsg, timer",
        ),
        (
            {"messages.YawAngleMsg.protection": "e2e_p01", "messages.YawAngleMsg.crc": "Status"},
            "e2e_p01 needs Status at bits 0-7 and Alive at bits 8-11 (Profile 1's layout)",
        ),
        ({"signals.yaw_angle.scale": 0}, "scale must be a finite number other than 0"),
        ({"signals.pitch": {"message": "YawAngleMsg", "signal": "AngleRad"}}, "signals.pitch"),
        ({"dbc": "missing.dbc"}, "dbc: 'missing.dbc' not found"),
        ({"estop": {"id": 0}}, "estop.id: 0x000 is CANopen's NMT on many rigs"),
        ({"estop": {"id": 0x900}}, "estop.id: 0x900 does not fit 11 bits: give extended: true"),
        ({"estop": {"id": 0x100}}, "estop: the emergency stop's 11-bit ID 0x100 is taken by Sensor of hilrig.dbc"),
        (
            {"estop": {"id": 0x18EF2010, "extended": True}},
            "estop: the emergency stop's 29-bit ID 0x18EF2010 is taken by ServoCmd of rig_example.dbc",
        ),
        ({"arm": {"message": "RigPanel", "signal": "ArmSwitch"}}, "arm.message: 'RigPanel' has no entry under"),
        (
            {"signals.reference_rate": {"message": "YawRateMsg", "signal": "RateRadS"}},
            "signals.reference_rate: 'YawRateMsg' is not the reference's message (YawSetpoint)",
        ),
        (
            {"signals.reference": None},
            "signals.reference_rate: 'YawSetpoint' is not the reference's message (none: give signals.reference)",
        ),
        (
            {"signals.reference_rate": None},
            "messages.YawSetpoint.fixed: hilrig sends YawSetpoint and must fill SetRateRadS",
        ),
        ({"messages.YawSetpoint": None}, "signals.reference.message: 'YawSetpoint' has no entry under messages"),
        ({"estop": {}}, "estop: give id: (hilrig's EmergencyStop moved) or message: (the rig's own)"),
        (
            {"estop.id": 5},
            "estop: give id: (hilrig's frame, moved) or message: (the rig's own, at its DBC's ID), not both",
        ),
        ({"estop.signal": "Stop"}, "estop.signal: no signal 'Stop' in RigStop; known: StopRequest, Origin"),
        ({"estop.active": "HALT"}, "estop.active: 'HALT' is not a value name of StopRequest; known: RUN, STOP"),
        (
            {"messages.RigStop": {"protection": "alive_counter", "counter": "Origin", "fixed": {"Origin": 1}}},
            "messages.RigStop.protection: an emergency stop must be heard on the first frame of a sender",
        ),
        ({"messages.RigStop.fixed": {}}, "hilrig sends RigStop for a stop and must fill Origin"),
        (
            {"messages.RigPanel": {"protection": "none"}, "arm": {"message": "RigPanel", "signal": "Key"}},
            "arm.signal: no signal 'Key' in RigPanel; known: ArmSwitch",
        ),
        (
            {
                "messages.RigPanel": {"protection": "none"},
                "arm": {"message": "RigPanel", "signal": "ArmSwitch", "armed": "ON"},
            },
            "arm.armed: 'ON' is not a value name of ArmSwitch; known: SAFE, ARM",
        ),
        (
            {
                "messages.RigPanel": {"protection": "none"},
                "servo_status": {"message": "RigPanel", "signal": "Fault", "normal": 0},
            },
            "servo_status.signal: no signal 'Fault' in RigPanel; known: ArmSwitch",
        ),
        (
            {
                "messages.RigPanel": {"protection": "none"},
                "servo_status": {"message": "RigPanel", "signal": "ArmSwitch", "normal": 0, "failsafe": 1},
            },
            "give one of normal: (its value when all is well) or failsafe:",
        ),
        (
            {
                "messages.RigPanel": {"protection": "none"},
                "servo_status": {"message": "RigPanel", "signal": "ArmSwitch", "failsafe": "TRIPPED"},
            },
            "servo_status.failsafe: 'TRIPPED' is not a value name of ArmSwitch; known: SAFE, ARM",
        ),
    ],
)
def test_a_bad_binding_names_the_file_the_key_and_the_name_that_is_wrong(tmp_path, changes, message):
    path = write_binding(tmp_path, **changes)
    with pytest.raises(ConfigError) as err:
        load_binding(path)
    assert str(path) in str(err.value) and message in str(err.value), str(err.value)


def test_a_message_with_no_period_in_the_dbc_must_be_given_one(tmp_path):
    path = write_binding(tmp_path)
    dbc = tmp_path / "rig_example.dbc"
    dbc.write_text(re.sub(r"BA_ \"GenMsgCycleTime\" BO_ 2566918146 \d+;\n", "", dbc.read_text()))
    with pytest.raises(ConfigError, match=r"messages\.YawRateMsg\.period_s: YawRateMsg has no GenMsgCycleTime"):
        load_binding(path)
    data = yaml.safe_load(path.read_text())
    data["messages"]["YawRateMsg"]["period_s"] = 0.02
    path.write_text(yaml.safe_dump(data))
    assert load_binding(path).messages["YawRateMsg"].period_s == 0.02


def test_a_rig_dbc_that_reuses_one_of_hilrigs_ids_is_refused_with_both_names(tmp_path):
    path = write_binding(tmp_path)
    dbc = tmp_path / "rig_example.dbc"
    # ServoFb as an 11-bit 0x110: hilrig's ServoCommand.
    dbc.write_text(dbc.read_text().replace("2566922257", "272"))
    with pytest.raises(ProtocolError, match=r"rig_example.dbc: message ServoFb \(0x110\) clashes with ServoCommand"):
        Codec(binding=load_binding(path))


def test_fresh_values_take_the_freshest_of_each_role_and_refuse_one_past_its_age():
    b = load_binding(RIG)
    fresh = FreshValues(b)
    assert fresh.messages == {"YawAngleMsg", "YawRateMsg"}
    assert fresh.sample(0.0).too_old == ("yaw_angle", "yaw_rate")  # nothing heard yet
    assert fresh.update("YawRateMsg", {"RateRadS": 0.1}, 0.000) is False  # the gyro does not trigger a step
    assert fresh.update("YawAngleMsg", {"AngleRad": 0.2, "Alive": 0, "Status": 0}, 0.005) is True
    s = fresh.sample(0.005)
    assert s.usable == pytest.approx((0.2 * DEG_PER_RAD, 0.1 * DEG_PER_RAD))
    # 15 ms later the gyro value (max_age_s 0.02) is still good; 25 ms later it is not.
    fresh.update("YawAngleMsg", {"AngleRad": 0.3, "Alive": 1, "Status": 0}, 0.015)
    assert fresh.sample(0.015).usable is not None
    fresh.update("YawAngleMsg", {"AngleRad": 0.3, "Alive": 2, "Status": 0}, 0.025)
    late = fresh.sample(0.025)
    assert late.usable is None and late.too_old == ("yaw_rate",) and fresh.too_old == 2
    # The silence a latch names is the stalest value's, the gyro's, not the trigger's 0 ms.
    assert fresh.oldest(0.025) == pytest.approx(0.025)


def test_a_port_tells_a_29_bit_frame_from_an_11_bit_one_of_the_same_number():
    # Real python-can buses between two ports: a 29-bit frame numbered as an 11-bit ID the
    # port listens to is not that message, and is dropped unread, not counted undecodable.
    cfg = loopback_bus(free_udp_port())
    codec = Codec()
    rx = Port(cfg, codec, [0x100])
    tx = open_bus(cfg)
    try:
        sensor = codec.encode("Sensor", {"Status": 0, "Step": 0, "YawAngle": 1.0, "YawRate": 0.0})
        tx.send(can.Message(arbitration_id=0x100, data=sensor.data, is_extended_id=True))
        tx.send(sensor)
        f = rx.recv(2.0)
        assert f is not None and f.name == "Sensor"
        assert rx.health.undecodable == 0
    finally:
        tx.shutdown()
        rx.shutdown()


def test_hilrig_binding_prints_the_map_or_names_the_mistake(tmp_path):
    ok = run_hilrig("binding", "rig_example")
    assert ok.returncode == 0, ok.stderr
    assert "YawAngleMsg: 29-bit 0x19001001, every 10 ms, alive_counter" in ok.stdout
    assert "yaw_rate: YawRateMsg.RateRadS x 57.2958, at most 20 ms old" in ok.stdout
    assert "real time only" in ok.stdout
    bad = run_hilrig("binding", str(write_binding(tmp_path, **{"signals.yaw_rate.signal": "Rate"})))
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "signals.yaw_rate.signal: no signal 'Rate' in YawRateMsg; known: RateRadS" in bad.stderr


def test_nodes_that_count_a_stream_without_step_numbers_agree_from_start_on():
    # Three nodes hear the same frames but began counting at different ones (the
    # conductor at frame 0, the controller at 5, the monitor at 9), and the monitor's
    # socket lost frame 12, which the alive counter told it. START goes out after frame
    # 20, naming run step 0 twelve frames on.
    conductor, controller, monitor = StreamSteps(None), StreamSteps(None), StreamSteps(None)
    starts = {"controller": RunStart(True), "monitor": RunStart(True)}
    for i in range(21):
        conductor.raw({})
        if i >= 5:
            controller.raw({})
        if i >= 9 and i != 12:
            monitor.raw({}, lost=1 if i == 13 else 0)
    s0 = conductor.raw({}) - 1 + 12  # the conductor's number of frame 20, and twelve on
    arg = RunStart.arg(True, s0, 12)
    for start in starts.values():
        start.started(arg)
    numbers = {"conductor": [], "controller": [], "monitor": []}
    origins = {}
    for i in range(21, 40):
        if i > 21:
            numbers["conductor"].append(conductor.raw({}))
        for name, stream in (("controller", controller), ("monitor", monitor)):
            raw = stream.next_raw({}, 0, starts[name])
            if i > 21:
                numbers[name].append(raw)
            origins.setdefault(name, (i, starts[name].place(i)))
    # From START on, everyone numbers the frames as the conductor does...
    assert numbers["controller"] == numbers["monitor"] == numbers["conductor"]
    # ...and each finds run step 0 at frame 20 + 12 = 32 of the bus (here a node's own k is i).
    assert origins["controller"] == origins["monitor"] == (21, 32)
    assert numbers["conductor"][32 - 22] == s0 % 256


def test_a_stream_with_step_numbers_is_numbered_by_them_and_start_names_the_step():
    stream, start = StreamSteps("Step"), RunStart(False)
    assert stream.raw({"Step": 250}) == 250 and not stream.counted
    start.started(RunStart.arg(False, 300, 12))  # run step 0 at platform step 300 (44 mod 256)
    assert stream.next_raw({"Step": 251}, 0, start) == 251  # a numbered stream is never renumbered
    assert start.place(251) == 300


def test_the_emergency_stop_goes_where_the_binding_puts_it_and_is_heard_only_there(tmp_path):
    path = write_binding(tmp_path, estop={"id": 0x005})
    b = load_binding(path)
    assert b.estop_key == (0x005, False)
    assert "EmergencyStop: 11-bit 0x005" in "\n".join(describe(b))
    node, operator = Codec(binding=b), Codec(binding=b)
    msg = operator.encode("EmergencyStop", {"Source": 3, "Reason": 0})
    assert (msg.arbitration_id, msg.is_extended_id) == (0x005, False)
    assert node.decode(msg).name == "EmergencyStop"
    # hilrig's default ID is no E-stop on this bus: a frame there is unknown, not obeyed.
    with pytest.raises(ProtocolError, match="0x10"):
        node.decode(can.Message(arbitration_id=0x010, data=msg.data, is_extended_id=False))
    # The shared compiled DBC keeps its own: a codec without the binding still sends it at 0x010.
    assert Codec(binding=hilrig_binding()).encode("EmergencyStop", {"Source": 3, "Reason": 0}).arbitration_id == 0x010


def test_a_rigs_arm_switch_is_bound_by_its_value_name(tmp_path):
    b = load_binding(
        write_binding(
            tmp_path,
            **{
                "messages.RigPanel": {"protection": "none"},
                "arm": {"message": "RigPanel", "signal": "ArmSwitch", "armed": "ARM"},
            },
        )
    )
    assert b.arm is not None and b.arm.message.extended and b.arm.value == 1.0
    assert b.arm.says({"ArmSwitch": 1}) and not b.arm.says({"ArmSwitch": 0})
    assert b.arm.max_age_s == pytest.approx(0.25), "2.5 periods of RigPanel (100 ms) unless told"


def test_a_value_name_under_fixed_is_taken_through_its_signals_scale(tmp_path):
    # The DBC's VAL_ table names raw values, and hilrig encodes scaled: with Enable at a
    # scale of 2 and an offset of 10, FOLLOW (raw 1) is 12, and goes on the wire as 1.
    path = write_binding(tmp_path)
    dbc = tmp_path / "rig_example.dbc"
    dbc.write_text(dbc.read_text().replace("SG_ Enable : 7|1@0+ (1,0) [0|1]", "SG_ Enable : 7|1@0+ (2,10) [10|12]"))
    b = load_binding(path)
    assert b.messages["ServoCmd"].fixed["Enable"] == 12.0
    msg = Codec(binding=b).encode("ServoCmd", b.command_signals(1.0))
    raw = b.db.get_message_by_name("ServoCmd").decode(msg.data, scaling=False, decode_choices=False)
    assert raw["Enable"] == 1, raw


def test_a_rigs_own_reference_message_carries_the_conductors_reference_in_its_units():
    b = load_binding(RIG)
    ref = b.reference
    assert (ref.message.name, ref.message.extended, ref.message.step) == ("YawSetpoint", True, None)
    # The conductor's side: deg and deg/s to the rig's rad and rad/s, its alive counter filled in.
    conductor, controller = Codec(binding=b), Codec(binding=b)
    msg = conductor.encode(ref.message.name, b.reference_signals(10.0, -2.5, run_step=300))
    assert msg.is_extended_id and msg.arbitration_id == ref.message.frame_id
    assert int.from_bytes(msg.data[1:3], "big", signed=True) == round(math.radians(10.0) / 1e-4)
    f = controller.decode(msg)
    assert f.status is E2EStatus.INITIAL
    assert b.read_reference(f.signals) == pytest.approx((10.0, -2.5), abs=0.006)
    # A reference with no step cannot be paired with its step: no lockstep on this binding.
    assert not b.lockstep_capable


def test_without_a_reference_of_its_own_a_rig_binding_takes_hilrigs_keyed_one(tmp_path):
    b = load_binding(
        write_binding(
            tmp_path, **{"signals.reference": None, "signals.reference_rate": None, "messages.YawSetpoint": None}
        )
    )
    own = hilrig_binding()
    assert (b.reference.message.name, b.reference.message.step) == ("Reference", "Step")
    assert b.reference_signals(1.0, 2.0, run_step=257) == own.reference_signals(1.0, 2.0, run_step=257)
    assert b.reference_signals(1.0, 2.0, run_step=257) == {"Status": 0.0, "Step": 1, "RefAngle": 1.0, "RefRate": 2.0}
    # A binding with no rate for its reference gives the law a rate of 0.
    c = load_binding(
        write_binding(tmp_path, **{"signals.reference_rate": None, "messages.YawSetpoint.fixed": {"SetRateRadS": 0}})
    )
    assert c.reference_rate is None and c.read_reference({"SetpointRad": 0.1}) == pytest.approx(
        (0.1 * DEG_PER_RAD, 0.0)
    )


def test_a_reference_book_keys_by_step_or_holds_the_freshest_and_counts_it_stale():
    keyed = ReferenceBook()
    keyed.add(5, 1.0, 0.1, t=0.0)
    keyed.add(6, 2.0, 0.2, t=0.0)
    assert keyed.for_step(5, t=1.0) == (1.0, 0.1)  # its own, however old: sent ahead on purpose
    assert keyed.for_step(7, t=1.0) == (2.0, 0.2) and keyed.missing == 1  # not come: the freshest, counted
    fresh = ReferenceBook(keyed=False, max_age_s=0.025)
    assert fresh.for_step(0, t=0.0) is None and not fresh.has(0)
    fresh.add(None, 3.0, 0.0, t=0.0)
    assert fresh.has(123) and fresh.for_step(123, t=0.02) == (3.0, 0.0) and fresh.stale == 0
    # Past its age it is still the setpoint in force, but a fault, counted.
    assert fresh.for_step(124, t=0.03) == (3.0, 0.0) and fresh.stale == 1


def test_a_rigs_own_emergency_stop_message_is_heard_and_sent_by_hilrig_in_its_layout():
    b = load_binding(RIG)
    assert b.estop is not None and b.estop_key == (0x10010, True)
    node, operator = Codec(binding=b), Codec(binding=b)
    # Sent: hilrig's EmergencyStop goes out as the rig's RigStop at STOP, Origin as fixed: gives it.
    msg = operator.encode("EmergencyStop", {"Source": 1, "Reason": 0})
    assert (msg.arbitration_id, msg.is_extended_id, len(msg.data)) == (0x10010, True, 1)
    rig_db = cantools.database.load_file(str(BINDING_DIR / "rig_example.dbc"))
    assert rig_db.decode_message(msg.arbitration_id, msg.data, decode_choices=False) == {
        "StopRequest": 1,
        "Origin": 127,
    }
    assert operator.frame_id("EmergencyStop") == 0x10010
    # Heard: the rig's own panel, on its first frame ever, encoded by the rig's DBC alone.
    panel = rig_db.get_message_by_name("RigStop")
    stop = can.Message(arbitration_id=0x10010, data=panel.encode({"StopRequest": 1, "Origin": 3}), is_extended_id=True)
    f = node.decode(stop)
    assert f.name == "EmergencyStop" and f.status.valid and f["Source"] == 0  # it names no hilrig sender
    run = can.Message(arbitration_id=0x10010, data=panel.encode({"StopRequest": 0, "Origin": 3}), is_extended_id=True)
    assert node.decode(run).name == "RigStop"  # at RUN: no stop
    # hilrig's own ID is no E-stop on this bus: a frame there is unknown, not obeyed.
    with pytest.raises(ProtocolError, match="0x10"):
        node.decode(can.Message(arbitration_id=0x010, data=bytes(2), is_extended_id=False))
