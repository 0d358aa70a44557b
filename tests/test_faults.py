"""Faults: the loss rule, the injectors, and one fault carried through the real rig.

The fault matrix (tools/fault_matrix.py, docs/faults.md) runs every scenario of
configs/scenarios/faults/ through the rig; its staleness test is the full check.
"""

from __future__ import annotations

import math

import pytest
from pydantic import TypeAdapter

from firmware_model.failsafe import Cause, FailsafeConfig, InputGuard, LossLatch, LossState
from firmware_model.frozen import FrozenConfig
from hilrig.errors import ConfigError
from hilrig.faults.inject import FaultBook, FrameFaults
from hilrig.faults.spec import FaultSpec, Owner, check_targets
from hilrig.offline.simulation import simulate
from hilrig.protocol import Codec
from hilrig.protocol.binding import hilrig_binding, load_binding
from hilrig.protocol.vocabulary import ControllerTelemetryGuard
from hilrig.scenario import build_controller, load_scenario

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)


def test_the_loss_rule_holds_up_to_its_time_then_latches_until_rearmed():
    r = LossLatch(0.03)
    assert r.state(0.0) is LossState.LATCHED, "never armed: latched"
    r.rearm(0.0)
    assert r.feed(0.01) is LossState.OK
    assert r.state(0.02) is LossState.HOLD
    assert r.state(0.04) is LossState.HOLD, "30 ms after the last good input: still held"
    assert r.state(0.0401) is LossState.LATCHED
    assert r.feed(0.05) is LossState.LATCHED, "good input does not release a latch"
    r.rearm(1.0)
    assert r.feed(1.01) is LossState.OK


def test_the_guard_states_are_the_dbcs():
    assert {s.name: int(s) for s in LossState} == {s.name: int(s) for s in ControllerTelemetryGuard}


def _guard() -> InputGuard:
    # The loss rule alone: a sample held at (5, 0) while the command moves is, to the
    # frozen-sensor check, both sensors frozen (tests/test_guard_detectors.py judges that).
    sc = load_scenario("paper_fig4")
    rule = FailsafeConfig(hold_s=0.03, ramp_rate_deg_s=20.0, frozen=FrozenConfig(enabled=False))
    g = InputGuard(build_controller(sc), rule)
    g.rearm()
    return g


def test_a_short_loss_is_held_with_the_law_frozen_and_released_without_a_bump():
    g = _guard()
    ref = (10.0, 0.0)
    for _ in range(50):
        u = g.step((5.0, 0.0), ref)
    ppd = g.ctl.internals["ppd"]
    held = [g.step(None, ref) for _ in range(3)]
    assert held == [u] * 3, "the last good command is held"
    assert g.state is LossState.HOLD
    assert g.ctl.internals["ppd"] == ppd, "the adaptive state is frozen while the input is bad"
    released = g.step((5.0, 0.0), ref)
    assert g.state is LossState.OK
    assert abs(released - u) < 0.5, "release: one ordinary step of the law from the held command"


def test_a_long_loss_ramps_to_trim_and_stays_latched_until_rearmed():
    g = _guard()
    ref = (10.0, 0.0)
    for _ in range(50):
        g.step((5.0, 0.0), ref)
    u0 = g.u
    out = [g.step(None, ref) for _ in range(40)]
    assert g.state is LossState.LATCHED
    steps = [abs(b - a) for a, b in zip([u0, *out], out, strict=False)]
    assert max(steps) <= 20.0 * g.dt + 1e-12, "the ramp to trim is rate-limited"
    assert out[-1] == pytest.approx(g.trim), "it reaches trim"
    assert g.step((5.0, 0.0), ref) == pytest.approx(g.trim), "good samples do not release the latch"
    g.rearm()
    assert g.state is LossState.OK


def test_an_implausible_sample_is_not_fed_to_the_law():
    g = _guard()
    for _ in range(10):
        u = g.step((5.0, 0.0), (10.0, 0.0))
    changes = g.changes
    assert g.step((5.0, 400.0), (10.0, 0.0)) == u
    assert g.changes == changes + 1 and g.last_event is not None
    assert (g.last_event.state, g.last_event.cause) == (LossState.HOLD, Cause.IMPLAUSIBLE)
    assert g.step((math.nan, 0.0), (10.0, 0.0)) == u
    assert g.changes == changes + 1, "a second bad sample is no new change: the guard is already holding"
    assert g.bad_samples == 2


@pytest.mark.parametrize(
    ("fault", "intact", "status"),
    [
        ({"kind": "drop"}, False, None),
        ({"kind": "corrupt"}, False, "WRONGCRC"),
        ({"kind": "counter_freeze"}, False, "REPEATED"),
        ({"kind": "counter_skip", "by": 5}, False, "WRONGSEQUENCE"),
        ({"kind": "counter_value", "value": 0}, False, "WRONGSEQUENCE"),  # after counter 9: a jump of 6
        ({"kind": "replay", "age": 8}, False, "WRONGSEQUENCE"),
        ({"kind": "duplicate"}, True, "REPEATED"),
        ({"kind": "wrong_dlc", "dlc": 4}, False, "undecodable"),
    ],
)
def test_each_frame_fault_breaks_the_frame_as_the_receivers_e2e_check_sees_it(fault, intact, status):
    """The injected frame goes through a real codec on each side, as on the bus."""
    sc = load_scenario("paper_fig4", {"faults": [{**fault, "target": "Sensor", "start": 0.1, "duration": 0.01}]})
    book = FaultBook(Owner.PLANT, sc.faults)
    book.schedule_all(sc.sample_time)
    tx, rx = Codec(), Codec()
    faults = FrameFaults(book, tx)
    seen = []
    for k in range(12):
        msg = tx.encode("Sensor", {"Status": 0, "Step": k, "YawAngle": 1.0, "YawRate": 0.0})
        out = faults.outgoing(k, "Sensor", msg)
        if k == 10:
            assert out.intact is intact
            for m in out.frames:
                try:
                    seen.append(rx.decode(m).status.value)
                except Exception:
                    seen.append("undecodable")
        else:
            assert out.intact
            for m in out.frames:
                rx.decode(m)
    assert book.injected[0].count == 1 and book.injected[0].first_step == 10
    if status is None:
        assert seen == []
    else:
        assert seen[-1] == status


def test_sensor_and_servo_faults_act_offline_as_on_the_rig():
    """hilrig sim injects the same faults: a reversed servo costs tracking, a short drop does not.

    With the servo check off: it holds the law through the reversal (test_guard_detectors.py),
    and what is tested here is that the fault is injected at all."""
    base = load_scenario("faults/servo_reversed", {"failsafe": {"servo": {"enabled": False}}})
    nominal = simulate(base.model_copy(update={"faults": []}), build_controller(base))
    faulted = simulate(base, build_controller(base))
    sel = (nominal["t"] >= 3.0) & (nominal["t"] < 3.5)
    err = lambda tr: abs(tr["true_angle"][sel] - tr["ref_angle"][sel]).max()  # noqa: E731
    assert err(faulted) > 3 * err(nominal)


def test_a_fault_scenario_names_a_bad_key_and_a_start_past_the_end():
    from firmware_model import ConfigError

    with pytest.raises(ConfigError, match="faults"):
        load_scenario("paper_fig4", {"faults": [{"kind": "drop", "target": "Sensor", "start": 1, "bogus": 2}]})
    with pytest.raises(ConfigError, match="after the run's end"):
        load_scenario(
            "paper_fig4", {"duration": 5.0, "faults": [{"kind": "bias", "target": "yaw_angle", "start": 9, "value": 1}]}
        )
    with pytest.raises(ConfigError, match=r"timing\.watchdog_s"):
        load_scenario("paper_fig4", {"failsafe": {"hold_s": 0.1}})


def test_a_guard_change_the_fault_cannot_cause_is_not_credited_to_it():
    # Soak 3 credited a servo fault with a sample the host delayed (the guard's "missing"
    # hold at 965 ms into it): the guard sees only the sensors, so a servo fault makes none.
    from hilrig.verdict.fault_checks import fault_checks, fault_records
    from hilrig.verdict.reports import ConductorReport, ControllerReport, GuardChange, PlantReport

    hold = GuardChange(step=396, state="hold", cause="missing", command=9.2, held=9.2, silence_ms=15.0)
    back = GuardChange(step=397, state="ok", cause=None, command=9.21, held=9.2)
    ctl = ControllerReport(guard=[hold, back])
    servo = load_scenario("faults/servo_slowed")  # from 3 s, for 2 s: steps 300..499
    (rec,) = fault_records(servo, ConductorReport(), PlantReport(), ctl, None)
    assert not rec.detected and rec.coincident_guard_changes == 1
    (check,) = fault_checks(servo, [rec])
    assert "1 guard change(s) in its window not of its making" in check.detail
    # The same hold within a Sensor frame drop is the drop's doing: detected, and held.
    drop = load_scenario("faults/sensor_drop_burst", {"faults.0.start": 3.96})
    (rec,) = fault_records(drop, ConductorReport(), PlantReport(), ctl, None)
    assert rec.detected and rec.detected_by == "controller" and rec.coincident_guard_changes == 0
    # Detected at its step, plus how late that step ran, not plus the inputs' silence: a CI
    # run's gyro drop read 41 ms for a step run on time with a gyro value 30 ms old.
    assert rec.detection_s == 0.0
    late = GuardChange(step=396, state="hold", cause="missing", command=9.2, held=9.2, silence_ms=15.0, late_ms=5.0)
    (rec,) = fault_records(drop, ConductorReport(), PlantReport(), ControllerReport(guard=[late, back]), None)
    assert rec.detection_s == pytest.approx(0.005)


def test_a_reorder_sends_each_frame_after_the_next_and_the_receiver_sees_it_come_from_the_past():
    """Swapped pairs over a 3-step span: the last held frame goes out after the span's end."""
    fault = {"kind": "reorder", "target": "Sensor", "start": 0.1, "duration": 0.03}
    sc = load_scenario("paper_fig4", {"faults": [fault]})
    book = FaultBook(Owner.PLANT, sc.faults)
    book.schedule_all(sc.sample_time)
    tx, rx = Codec(), Codec()
    faults = FrameFaults(book, tx)
    order, statuses, intact = [], [], []
    for k in range(8, 15):
        msg = tx.encode("Sensor", {"Status": 0, "Step": k, "YawAngle": 1.0, "YawRate": 0.0})
        out = faults.outgoing(k, "Sensor", msg)
        intact.append(out.intact)
        for m in out.frames:
            f = rx.decode(m)
            order.append(int(f["Step"]))
            statuses.append(f.status.value)
    # Steps 10..12 faulted: 10 held, sent after 11; 12 held, sent after 13 (past the span).
    assert order == [8, 9, 11, 10, 13, 12, 14]
    assert statuses == ["INITIAL", "OK", "OKSOMELOST", "WRONGSEQUENCE", "OKSOMELOST", "WRONGSEQUENCE", "OKSOMELOST"]
    # A step whose own frame was held has none on time (in lockstep, a missed cycle).
    assert intact == [True, True, False, True, False, True, True]


def test_a_bus_load_step_sends_the_frames_that_fill_its_share_of_the_bitrate():
    """30 % of 500 kbit/s in 8-byte frames of 135 bits (worst-case stuffing): 1111 a second."""
    from hilrig.faults.inject import BusFaults

    fault = {"kind": "bus_load", "start": 1.0, "duration": 1.0, "load": 0.3}
    sc = load_scenario("paper_fig4", {"faults": [fault]})
    book = FaultBook(Owner.CONDUCTOR, sc.faults)
    book.schedule_all(sc.sample_time)
    sent: list = []
    faults = BusFaults(book, sent.append, sc.sample_time, bitrate=500_000)
    for j in range(300):
        faults.apply(j)
    assert len(sent) == 1111 and {m.arbitration_id for m in sent} == {0x7F0}
    assert book.injected[0].first_step == 100 and book.injected[0].last_step == 199
    # At 125 kbit/s the same share is a quarter of the frames.
    assert BusFaults(book, sent.append, sc.sample_time, bitrate=125_000).rate_hz(sc.faults[0]) == pytest.approx(
        277.8, abs=0.1
    )


def test_a_fault_on_a_rigs_own_sensor_message_runs_in_real_time_only():
    # Its values' ages are judged on the host's clock: lockstep, which runs faster than
    # real time, would make a frame 20 ms old in a millisecond.
    b = load_binding("rig_example")
    faults = TypeAdapter(list[FaultSpec]).validate_python([{"kind": "drop", "target": "YawRateMsg", "start": 1.0}])
    check_targets(faults, b, "realtime", "scenario 'x'")
    with pytest.raises(ConfigError, match=r"scenario 'x': faults\[0\] \(drop\) target 'YawRateMsg': .*--mode realtime"):
        check_targets(faults, b, "lockstep", "scenario 'x'")
    # With hilrig's own DBC the gyro rides in the Sensor frame: there is no other to name.
    with pytest.raises(ConfigError, match=r"not a message of hilrig.yaml's sensors.*by its DBC name: none"):
        check_targets(faults, hilrig_binding(), "realtime", "scenario 'x'")
