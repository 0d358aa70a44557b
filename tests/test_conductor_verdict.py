"""The conductor's own verdict: what a test sequencer on the real rig judges from the bus alone.

On the real rig the conductor is the one rig-side node besides the controller; started
on its own (no `hilrig run` around it), it still says whether the run passed, from the
sensor frames it heard against the reference it sent. `hilrig run` keeps its checks and
adds the host's.
"""

from __future__ import annotations

import subprocess
from dataclasses import replace
from pathlib import Path

import can
import pytest
from helpers import hilrig_argv, run_hilrig, short_scenario, udp_bus_config

from hilrig.bus import load_bus_config, open_bus
from hilrig.nodes.port import Port
from hilrig.observe.frame_log import audit_frame_log
from hilrig.observe.metrics import error_figures
from hilrig.observe.trace import SHARE_FILES, PlantRow, ReferenceRow, read_share
from hilrig.protocol import Codec
from hilrig.protocol.vocabulary import MessageId
from hilrig.safety import WatchdogLatch
from hilrig.scenario import load_scenario
from hilrig.verdict.checks import (
    BUS_SENSOR,
    Check,
    LatchWindow,
    RunFacts,
    Verdict,
    conductor_checks,
    platform_failsafe_check,
    platform_latch_reason,
    run_checks,
)
from hilrig.verdict.reports import (
    BusTracking,
    ConductorReport,
    ControllerReport,
    Outcome,
    PlantReport,
    PlatformStatus,
    Summary,
)
from hilrig.verdict.results import FrameTotals, TimingSummary

DURATION = 11.0  # the tracking check judges the error after 10 s


def _nodes_then_conductor(sc: Path, bus: Path, out: Path) -> subprocess.CompletedProcess[str]:
    """The emulator and the controller as processes of their own, then `hilrig conductor` alone."""
    nodes = [
        subprocess.Popen(hilrig_argv(*argv), stdout=subprocess.PIPE, text=True)
        for argv in (
            ["controller", str(sc), "--bus", str(bus), "--out", str(out / "controller")],
            ["plant", str(sc), "--mode", "lockstep", "--bus", str(bus), "--out", str(out / "plant")],
        )
    ]
    try:
        for n in nodes:
            assert n.stdout is not None and n.stdout.readline().startswith("READY")
        return run_hilrig(
            "conductor", str(sc), "--mode", "lockstep", "--bus", str(bus), "--out", str(out / "cond"), timeout=120
        )
    finally:
        for n in nodes:
            try:
                n.wait(timeout=10)  # the conductor's STOP ends them
            except subprocess.TimeoutExpired:
                n.kill()
                n.wait()


def test_the_conductor_on_its_own_judges_the_run_from_the_bus(tmp_path):
    sc = short_scenario(tmp_path, duration=DURATION)
    r = _nodes_then_conductor(sc, udp_bus_config(tmp_path), tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "PASS (the conductor's verdict, from the bus)" in r.stdout
    rep = ConductorReport.read(tmp_path / "cond" / "conductor.json")
    assert rep.verdict == "pass" and rep.tracking.samples == round(DURATION / 0.01)
    checks = {c.name: c for c in rep.checks}
    assert set(checks) == {"run_completed", "tracking", "platform_failsafe"}, "lockstep: the deadline is the emulator's"
    assert checks["platform_failsafe"].verdict == "pass", checks["platform_failsafe"]  # read from ServoFeedback
    assert BUS_SENSOR in checks["tracking"].detail
    # Its figure is the emulator's sensor against the reference, as the DBC rounds it
    # (0.001 deg steps): the paper scenario's error after 10 s is about 0.02 deg.
    plant = read_share(tmp_path / "plant" / SHARE_FILES[PlantRow])
    ref = read_share(tmp_path / "cond" / SHARE_FILES[ReferenceRow])
    n = min(len(plant["step"]), len(ref["step"]))
    err = plant["angle"][:n] - ref["ref_angle"][:n]
    expected = error_figures(ref["step"][:n] * 0.01, err)["rmse_after_10s_deg"]
    assert rep.tracking.rmse_after_10s_deg == pytest.approx(expected, abs=5e-4)
    assert 0.005 < expected < 0.05


def test_the_conductor_on_its_own_fails_a_run_that_misses_the_bound(tmp_path):
    sc = short_scenario(tmp_path, duration=DURATION, acceptance={"max_rmse_after_10s_deg": 0.001})
    r = _nodes_then_conductor(sc, udp_bus_config(tmp_path), tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "[fail] tracking" in r.stdout and "(limit 0.001)" in r.stdout
    assert "Traceback" not in r.stderr


TIMING = TimingSummary(
    cycles=6000,
    cycles_planned=6000,
    latency_us=Summary(),
    period_us=Summary(),
    jitter_us=Summary(),
    deadline_misses=0,
    controller_compute_us=Summary(),
    failsafe_steps=0,
    max_unanswered=0,
)


def _facts(cond: ConductorReport, tracking: dict[str, object]) -> RunFacts:
    done = Outcome.COMPLETED
    return RunFacts(
        cond, PlantReport(outcome=done), ControllerReport(outcome=done), FrameTotals(logged=1), TIMING, tracking
    )


@pytest.fixture
def finished() -> ConductorReport:
    sc = load_scenario("paper_fig4")
    cond = ConductorReport(mode="lockstep", steps_planned=6000, steps=6000, outcome=Outcome.COMPLETED)
    cond.tracking = BusTracking(samples=6000, rmse_deg=0.5, rmse_after_10s_deg=0.2)  # over the 0.05 bound
    cond.checks = [c.result() for c in conductor_checks(sc, cond)]
    return cond


def test_the_run_keeps_the_conductors_tracking_check_where_no_truth_is_known(finished):
    # An outside platform: the only figure is the sensor's, and the conductor judged it.
    sc = load_scenario("paper_fig4")
    checks = {
        c.name: c for c in run_checks(sc, _facts(finished, {"error_source": "sensor", "rmse_after_10s_deg": 0.01}))
    }
    assert checks["tracking"] == Check("tracking", Verdict.FAIL, finished.checks[1].detail)


def test_the_run_judges_the_true_angle_where_the_emulator_knows_it(finished):
    sc = load_scenario("paper_fig4")
    checks = {
        c.name: c for c in run_checks(sc, _facts(finished, {"error_source": "truth", "rmse_after_10s_deg": 0.01}))
    }
    assert checks["tracking"].verdict is Verdict.PASS and "the true angle" in checks["tracking"].detail


def test_the_run_makes_the_conductors_checks_itself_when_the_conductor_left_none(finished):
    # A conductor that died writes no verdict: its report reads MISSING, with no checks.
    sc = load_scenario("paper_fig4")
    dead = ConductorReport()
    checks = {c.name: c for c in run_checks(sc, _facts(dead, {}))}
    assert checks["run_completed"].verdict is Verdict.FAIL
    assert checks["tracking"].detail == "no tracking figure: the run produced no trace"


def test_a_port_keeps_deferred_frames_unread_in_order_and_counts_them_when_read(tmp_path):
    # The lockstep conductor's sensor frames: kept while the run goes, decoded after it.
    cfg = load_bus_config(udp_bus_config(tmp_path))
    port = Port(cfg, Codec(), [MessageId.Sensor, MessageId.ServoFeedback])
    port.defer = frozenset({(int(MessageId.Sensor), False)})
    tx = Codec()
    try:
        with open_bus(cfg) as bus:
            for k in range(5):
                bus.send(tx.encode("Sensor", {"Status": 0, "Step": k, "YawAngle": 0.5 * k, "YawRate": 0.0}))
            bus.send(tx.encode("ServoFeedback", {"Status": 0, "Step": 4, "Position": 1.0}))
            f = port.recv(5.0)
            assert f is not None and f.name == "ServoFeedback", "the deferred frames were passed over, not returned"
        assert port.deferred == 5 and port.health.received == 1
        frames = list(port.decode_deferred())
        assert [int(f["Step"]) for f in frames] == [0, 1, 2, 3, 4]
        assert [f["YawAngle"] for f in frames] == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0])
        assert port.deferred == 0 and port.health.received == 6 and port.health.unhealthy == 0
    finally:
        port.shutdown()


def test_a_failsafe_latched_after_a_held_silence_still_fails_tracking_when_no_stall_explains_the_latch(finished):
    # A 60 s series run here: one 38 ms silence of the live controller, held by the conductor;
    # the platform's watchdog latched its failsafe, and the error after 10 s read 13.97 deg.
    # A held silence and a latch, with no link in time between them, excuse nothing.
    sc = load_scenario("paper_fig4")
    truth = {"error_source": "truth", "rmse_after_10s_deg": 13.97}
    latched = PlantReport(outcome=Outcome.COMPLETED, watchdog_latches=1)
    stalled = replace(_facts(finished.model_copy(update={"controller_silences": 1}), truth), plant=latched)
    assert {c.name: c for c in run_checks(sc, stalled)}["tracking"].verdict is Verdict.FAIL


def test_a_platform_failsafe_the_hosts_stalls_latched_is_judged_on_the_tracking_before_it(finished):
    # A CI run: the host stopped 29 ms, the emulator's 30 ms watchdog latched the servo at
    # trim at run step 1169, and the error after 10 s read 1.95 deg.
    sc = load_scenario("paper_fig4")
    truth = {"error_source": "truth", "rmse_after_10s_deg": 1.95}
    latched = PlantReport(outcome=Outcome.COMPLETED, watchdog_latches=1)
    latch = WatchdogLatch(step=1169, t=3753.02, silence_s=0.041)
    reason = platform_latch_reason(latch, sc.sample_time)

    def tracking(rmse_before: float) -> Check:
        window = LatchWindow(at_s=11.69, rmse_deg=rmse_before, seconds=1.68, reason=reason)
        facts = replace(_facts(finished, truth), plant=latched, platform_latch=latch, before_latch=window)
        return {c.name: c for c in run_checks(sc, facts)}["tracking"]

    held = tracking(0.02)  # within the bound until the latch: what followed was the failsafe's
    assert held.verdict is Verdict.INCONCLUSIVE, held
    assert "the platform's failsafe latched at 11.69 s on a command silence of 41 ms" in held.detail
    assert tracking(0.9).verdict is Verdict.FAIL, "a window that already fails stays a failure"
    # A latch the host's stalls do not explain is the controller's: it fails.
    plain = replace(_facts(finished, truth), plant=latched)
    assert {c.name: c for c in run_checks(sc, plain)}["tracking"].verdict is Verdict.FAIL


def test_the_frame_log_check_names_the_message_whose_counter_broke(tmp_path):
    # A log with one Sensor frame twice (a repeated counter): the audit says which message.
    codec = Codec()
    frames = [codec.encode("Sensor", {"Status": 0, "Step": k, "YawAngle": 0.0, "YawRate": 0.0}) for k in range(4)]
    frames.insert(2, frames[1])
    log = tmp_path / "frames.log"
    with can.Logger(str(log)) as writer:
        for i, f in enumerate(frames):
            f.timestamp, f.channel = 1.0 + i, "vcan0"
            writer.on_message_received(f)
    audit = audit_frame_log(log)
    assert (audit.logged, audit.log_gaps, audit.anomalies) == (5, 1, {"Sensor:REPEATED": 1})
    facts = replace(_facts(ConductorReport(), {}), frames=FrameTotals.of({}, audit))
    check = {c.name: c for c in run_checks(load_scenario("paper_fig4"), facts)}["frame_log"]
    assert check.verdict is Verdict.FAIL and "the frame log has Sensor:REPEATED x1" in check.detail


def _with_status(cond: ConductorReport, *spans: tuple[float, float | None]) -> ConductorReport:
    status = PlatformStatus(message="ServoFeedback", frames=6000, failsafe_spans=list(spans))
    return cond.model_copy(update={"platform_status": status})


def test_a_platform_failsafe_nothing_asked_for_fails_and_its_start_and_asked_ones_do_not(finished, tmp_path):
    sc = load_scenario("paper_fig4")  # watchdog_s 0.03: the failsafe before the first command is the start's
    assert platform_failsafe_check(sc, _with_status(finished, (-0.2, 0.02))).verdict is Verdict.PASS
    unasked = platform_failsafe_check(sc, _with_status(finished, (-0.2, 0.02), (31.5, 31.8), (40.0, None)))
    assert unasked.verdict is Verdict.FAIL, unasked
    assert "unasked at 31.50 s (2 spans, 20.30 s in all)" in unasked.detail, unasked.detail
    # Asked: from the start of a fault that expects the platform's failsafe.
    faulted = short_scenario(
        tmp_path,
        duration=60.0,
        faults=[
            {
                "kind": "drop",
                "target": "ServoCommand",
                "start": 31.0,
                "duration": 0.5,
                "expect": {"detected": False, "reaction": "platform_failsafe"},
            }
        ],
    )
    sf = load_scenario(faulted)
    assert platform_failsafe_check(sf, _with_status(finished, (31.5, 31.8))).verdict is Verdict.PASS
    early = platform_failsafe_check(sf, _with_status(finished, (20.0, 20.1), (31.5, 31.8)))
    assert early.verdict is Verdict.FAIL and "unasked at 20.00 s (1 spans" in early.detail, early.detail
    # A latch the host's stalls explain makes what starts there inconclusive, never what came before it.
    assert platform_failsafe_check(sc, _with_status(finished, (31.5, None)), excused_from_s=31.4).verdict is (
        Verdict.INCONCLUSIVE
    )
    assert platform_failsafe_check(
        sc, _with_status(finished, (20.0, 20.1), (31.5, None)), excused_from_s=31.4
    ).verdict is (Verdict.FAIL)


def test_a_platform_failsafe_is_not_judged_without_its_status_or_in_a_dry_run(finished):
    sc = load_scenario("paper_fig4")
    assert platform_failsafe_check(sc, finished).verdict is Verdict.NOT_APPLICABLE  # the binding names none
    silent = finished.model_copy(update={"platform_status": PlatformStatus(message="ServoFeedback")})
    assert "no ServoFeedback frame was heard" in platform_failsafe_check(sc, silent).detail
    dry = platform_failsafe_check(sc, _with_status(finished, (0.0, None)), dry_run=True)
    assert dry.verdict is Verdict.NOT_APPLICABLE and "dry run" in dry.detail


def test_a_fault_that_asks_for_a_failsafe_excuses_only_one_that_begins_while_it_lasts(finished, tmp_path):
    drop = {"kind": "drop", "target": "ServoCommand", "start": 3.0, "duration": 0.1}
    sc = load_scenario(
        short_scenario(
            tmp_path,
            duration=60.0,
            faults=[{**drop, "expect": {"detected": False, "reaction": "platform_failsafe"}}],
        )
    )
    # Its latch, to the end: asked. A failsafe at 40 s, long after the platform recovered: not.
    assert platform_failsafe_check(sc, _with_status(finished, (3.03, None))).verdict is Verdict.PASS
    late = platform_failsafe_check(sc, _with_status(finished, (3.03, 3.2), (40.0, 41.0)))
    assert late.verdict is Verdict.FAIL and "unasked at 40.00 s" in late.detail, late.detail


def test_a_status_that_goes_silent_or_is_never_heard_cannot_pass(finished):
    sc = load_scenario("paper_fig4")
    silent = finished.model_copy(
        update={"platform_status": PlatformStatus(message="ServoFeedback", frames=3000, silent_spans=[(30.0, 60.0)])}
    )
    check = platform_failsafe_check(sc, silent)
    assert check.verdict is Verdict.INCONCLUSIVE and "went silent at 30.00 s for 30.00 s" in check.detail
    never = finished.model_copy(update={"platform_status": PlatformStatus(message="ServoFeedback")})
    assert platform_failsafe_check(sc, never).verdict is Verdict.INCONCLUSIVE


def test_a_status_first_heard_late_was_silent_from_the_run_start():
    from hilrig.safety import StatusWatch

    w = StatusWatch(silent_s=0.5)
    for k in range(2000, 3000):
        w.heard(k * 0.01, False)
    w.end(30.0)
    assert w.silences[0] == (0.0, 20.0) and w.frames == 1000
