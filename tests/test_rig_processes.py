"""Node processes: a dead peer is detected, Ctrl-C and SIGTERM stop everything, nothing is lost."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import can
import numpy as np
import pytest
import yaml
from helpers import PAPER, arming_log, hilrig_argv, node_pid, start, start_rig, wait_for_frame

from firmware_model.failsafe import LossState
from hilrig.bus import BusConfig, open_bus
from hilrig.observe.trace import Trace
from hilrig.protocol import Codec
from hilrig.protocol.vocabulary import ServoFeedbackStatus

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

PERIOD_MS = 10.0


def processes_in_group(pgid: int) -> list[int]:
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[2]) == pgid and fields[0] != "Z":
                found.append(int(d.name))
    return found


def test_killing_the_controller_is_detected_by_the_conductor_within_three_periods(tmp_path, udp_bus, nodes):
    rig = start_rig(nodes, watched=False)  # no one signals its death: the 3-period rule
    wait_for_frame(udp_bus, "ServoCommand", peers=rig)
    rig["controller"].send_signal(signal.SIGKILL)
    _, err = rig["conductor"].communicate(timeout=30)
    assert rig["conductor"].returncode == 3, err
    m = re.search(r"controller lost: (\d+) sensor frames unanswered", err)
    assert m, err
    assert int(m.group(1)) == 3
    report = json.loads((tmp_path / "conductor" / "conductor.json").read_text())
    assert report["outcome"] == "controller_lost"
    assert report["max_unanswered"] == 3
    # The conductor ends the run (its STOP); the emulator did not end it on the loss.
    assert rig["plant"].wait(timeout=30) == 0
    plant = json.loads((tmp_path / "plant" / "plant.json").read_text())
    assert plant["outcome"] == "completed"
    assert (tmp_path / "plant" / "trace_plant.csv").exists(), "the trace up to the loss is kept"


def test_the_emulator_streams_from_start_up_with_its_servo_in_failsafe_when_no_one_commands(tmp_path, udp_bus, nodes):
    plant = nodes("plant", "--mode", "realtime")  # no controller, no conductor
    codec = Codec()
    statuses = []
    with open_bus(BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))) as bus:
        while len(statuses) < 20:
            msg = bus.recv(10.0)
            assert msg is not None, "the emulator does not stream without a controller"
            if msg.arbitration_id == codec.frame_id("ServoFeedback"):
                statuses.append(int(codec.decode(msg, check_sequence=False)["Status"]))
    assert set(statuses) == {ServoFeedbackStatus.FAILSAFE}
    plant.send_signal(signal.SIGTERM)
    assert plant.wait(timeout=30) == 130
    report = json.loads((tmp_path / "plant" / "plant.json").read_text())
    assert report["failsafe_steps"] >= 20 and report["deadline_misses"] == 0, "no run: nothing to miss"


def test_killing_the_plant_is_detected_by_the_controller_within_three_periods_and_latches_its_failsafe(
    tmp_path, udp_bus, nodes
):
    rig = start_rig(nodes)
    wait_for_frame(udp_bus, "ServoCommand", peers=rig)
    rig["plant"].send_signal(signal.SIGKILL)
    out, err = rig["controller"].communicate(timeout=30)
    # The controller does not end the run: it runs on in failsafe, and the conductor, which
    # owns the verdict, ends it; the controller then says the platform was lost.
    assert rig["controller"].returncode == 3, err
    assert rig["conductor"].wait(timeout=30) == 3
    report = json.loads((tmp_path / "controller" / "controller.json").read_text())
    assert report["outcome"] == "plant_lost"
    missing = [g for g in report["guard"] if g["cause"] == "missing"]
    assert missing and missing[0]["state"] == "hold", report["guard"]
    # Detected at the first period with no sample: half a period after it was due.
    assert missing[0]["silence_ms"] <= 3 * PERIOD_MS, report["guard"]
    assert any(g["state"] == "latched" for g in report["guard"]), "past the 30 ms hold, the failsafe latches"
    m = re.search(r"plant lost: no sensor frame for (\d+) ms; failsafe latched", out)
    assert m, out
    # The hold is the 30 ms watchdog time; it latches at the next period, seen half a period late.
    assert 3 * PERIOD_MS < int(m.group(1)) <= 6 * PERIOD_MS, out


def test_emergency_stop_puts_the_servo_in_failsafe_and_stops_every_node(tmp_path, udp_bus, nodes):
    rig = start_rig(nodes)
    wait_for_frame(udp_bus, "ServoCommand", peers=rig)
    r = subprocess.run(hilrig_argv("estop", "--bus", str(udp_bus)), capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "emergency stop sent" in r.stdout
    for name in ("plant", "controller", "conductor"):
        assert rig[name].wait(timeout=30) == 4, name
    report = json.loads((tmp_path / "plant" / "plant.json").read_text())
    assert report["outcome"] == "emergency_stop"
    assert any(e.startswith("emergency stop at step") for e in report["events"])
    ctl = json.loads((tmp_path / "controller" / "controller.json").read_text())
    assert arming_log(ctl)[-1] == ("estopped", "operator"), ctl["arming"]


def test_ctrl_c_of_an_armed_controller_is_an_emergency_stop_that_every_node_obeys(tmp_path, udp_bus, nodes):
    # The operator's Ctrl-C reaches the controller alone: it does not leave the servo to
    # the platform's watchdog, it sends the EmergencyStop frame before it exits.
    rig = start_rig(nodes)
    wait_for_frame(udp_bus, "ServoCommand", peers=rig)
    rig["controller"].send_signal(signal.SIGINT)
    assert rig["controller"].wait(timeout=30) == 130
    for name in ("plant", "conductor"):
        assert rig[name].wait(timeout=30) == 4, name
    plant = json.loads((tmp_path / "plant" / "plant.json").read_text())
    assert plant["outcome"] == "emergency_stop"
    assert any(e.endswith("(source 3)") for e in plant["events"]), plant["events"]  # 3: CONTROLLER
    ctl = json.loads((tmp_path / "controller" / "controller.json").read_text())
    assert arming_log(ctl)[-1] == ("estopped", "operator (Ctrl-C)"), ctl["arming"]
    assert ctl["sent"]["EmergencyStop"] >= 1


@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_interrupting_a_run_stops_every_node_and_keeps_the_logs(tmp_path, udp_bus, how):
    out = tmp_path / "run"
    run = start(
        ["run", str(PAPER), "--mode", "realtime", "--bus", str(udp_bus), "--out", str(out), "--quiet"],
        start_new_session=True,
    )
    try:
        wait_for_frame(udp_bus, "ServoCommand", peers={"hilrig run": run})
        if how == "ctrl-c":
            os.killpg(run.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group
        else:
            run.send_signal(signal.SIGTERM)  # only the parent: it must stop its children
        _, err = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
    assert run.returncode == 130, err
    assert processes_in_group(run.pid) == [], "a node outlived hilrig run"
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True and m["passed"] is False
    assert m["timing"]["cycles"] > 0, err
    frames = list(can.LogReader(str(out / "frames.log")))
    assert len(frames) > 0, "the frame log was flushed"
    assert (out / "trace.csv").exists()


def test_a_plant_killed_mid_run_ends_the_run_and_its_trace_survives_aligned_to_the_run(tmp_path, udp_bus):
    out = tmp_path / "run"
    run = start(
        ["run", str(PAPER), "--mode", "realtime", "--bus", str(udp_bus), "--out", str(out), "--quiet", "--no-monitor"]
    )
    # 3 s into the run, past the first flushes
    wait_for_frame(udp_bus, "ServoCommand", count=300, peers={"hilrig run": run})
    os.kill(node_pid("plant", out), signal.SIGKILL)
    run.communicate(timeout=60)
    assert run.returncode == 1
    m = json.loads((out / "metrics.json").read_text())
    assert m["conductor"]["outcome"] == "plant_lost"
    assert m["plant"]["outcome"] == "died", "no report from a killed node: the run says it died"
    trace = Trace.read_csv(out / "trace.csv")
    # The emulator's share is on disk up to its last flush (every 100 rows), and starts at
    # the run's first step although the emulator could not report where that was.
    assert len(trace) >= 200
    assert trace["t"][0] == 0.0
    assert np.all(np.isfinite(trace["ref_angle"])) and np.all(np.isfinite(trace["ppd"]))


def _wait_for_guard(bus_yaml: Path, state: LossState, timeout: float = 30.0) -> None:
    """Listen until the controller's telemetry says its input guard is in *state*."""
    codec = Codec()
    telemetry = codec.frame_id("ControllerTelemetry")
    with open_bus(BusConfig.model_validate(yaml.safe_load(bus_yaml.read_text()))) as bus:
        while True:
            msg = bus.recv(timeout)
            assert msg is not None, f"no telemetry with the guard {state.name} within {timeout} s"
            if msg.arbitration_id == telemetry and int(codec.decode(msg, check_sequence=False)["Guard"]) == state:
                return


def test_a_sensor_loss_latches_the_controller_in_failsafe_until_an_operator_rearms_it(tmp_path, udp_bus, nodes):
    # The platform stopped past the controller's 30 ms hold (its process stopped for 80 ms):
    # the controller latches its failsafe and says so in its arming log. The conductor's
    # ARM of a run would not clear it; the operator's re-arm does, and its law runs again.
    rig = start_rig(nodes)
    wait_for_frame(udp_bus, "ServoCommand", peers=rig)
    os.kill(rig["plant"].pid, signal.SIGSTOP)
    time.sleep(0.08)  # the stall itself, not a wait for something
    os.kill(rig["plant"].pid, signal.SIGCONT)
    _wait_for_guard(udp_bus, LossState.LATCHED)
    arm = subprocess.run(
        hilrig_argv("arm", "--bus", str(udp_bus), "--yes", "--no-probe"), capture_output=True, text=True, timeout=60
    )
    assert arm.returncode == 0, arm.stderr
    _wait_for_guard(udp_bus, LossState.OK)
    rig["controller"].send_signal(signal.SIGINT)  # the operator's Ctrl-C: an E-stop, and its report
    out, _ = rig["controller"].communicate(timeout=30)
    assert "re-armed by the operator after its failsafe latched" in out, out
    ctl = json.loads((tmp_path / "controller" / "controller.json").read_text())
    assert arming_log(ctl)[:3] == [
        ("armed", "conductor"),
        ("failsafe", "its input guard (missing samples past the hold)"),
        ("armed", "operator"),
    ], ctl["arming"]
    # The guard latched; a re-arm resets it with no change of its own (as at the ARM of a
    # run): the bus showed it OK again, above. A stall of the host after it may add a hold
    # and its release (a CI run here did), so the last change is not asserted.
    assert "latched" in [g["state"] for g in ctl["guard"]], ctl["guard"]
