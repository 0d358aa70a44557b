"""A kill -9 of each process mid-run: the run ends within a second, and says what happened; nothing flushed is lost.

Lockstep runs of the paper scenario, each killed once the listener here has seen a few
hundred steps go by on the run's own bus.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import node_pid, start, wait_for_frame
from rrd import recording_ids, scalars, series, verify

from hilrig.bus import BusConfig, open_bus
from hilrig.observe.frame_log import audit_frame_log, read_frame_log
from hilrig.protocol import Codec
from hilrig.protocol.e2e import CounterCheck, E2EStatus

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

STEPS_BEFORE_KILL = 400


def _run_and_kill(tmp_path, udp_bus, role: str, *extra: str) -> dict:
    out = tmp_path / "run"
    run = start(
        ["run", "paper_fig4", "--mode", "lockstep", "--bus", str(udp_bus), "--out", str(out), "--quiet", *extra]
    )
    codec = Codec()
    feedback = codec.frame_id("ServoFeedback")
    with open_bus(BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))) as bus:
        seen = 0
        while seen < STEPS_BEFORE_KILL:
            msg = bus.recv(30.0)
            assert msg is not None, "the run did not start"
            seen += msg.arbitration_id == feedback
    # The logger is `hilrig log OUT/frames.log`; the other nodes are `hilrig ROLE ... --out OUT`.
    pid = node_pid("log", out / "frames.log") if role == "logger" else node_pid(role, out)
    os.kill(pid, signal.SIGKILL)
    run.communicate(timeout=120)
    m = json.loads((out / "metrics.json").read_text())
    m["_returncode"] = run.returncode
    m["_out"] = out
    return m


def _log_counters_consecutive(path, name: str, upto: int | None = None) -> int:
    """How many frames *name* the log holds, checking that their E2E counters never skip."""
    codec = Codec()
    fid = codec.frame_id(name)
    chk = CounterCheck()
    n = 0
    for msg in read_frame_log(path):
        if msg.arbitration_id != fid:
            continue
        status = chk.check(codec.counter_of(msg)).status
        assert status in (E2EStatus.INITIAL, E2EStatus.OK), f"{name} frame {n}: {status}"
        n += 1
        if upto is not None and n >= upto:
            break
    return n


@pytest.mark.parametrize(("role", "outcome"), [("plant", "plant_lost"), ("controller", "controller_lost")])
def test_a_killed_plant_or_controller_ends_the_run_within_a_second_and_the_log_is_whole(
    tmp_path, udp_bus, role, outcome
):
    m = _run_and_kill(tmp_path, udp_bus, role, "--no-monitor")
    assert m["_returncode"] == 1
    assert m["conductor"]["outcome"] == outcome, m["conductor"]["events"]
    node = "plant" if role == "plant" else "controller_node"
    assert m[node]["outcome"] == "died"
    assert any(e.startswith(f"{role} died (exit code -9)") for e in m["events"]), m["events"]
    assert m["crash_to_end_s"] is not None and m["crash_to_end_s"] < 1.0, m["crash_to_end_s"]
    # The frame log is whole up to the end: every Sensor and ServoCommand counter follows
    # the one before, and the log holds at least as many as the surviving peer received.
    log = m["_out"] / "frames.log"
    sensors = _log_counters_consecutive(log, "Sensor")
    commands = _log_counters_consecutive(log, "ServoCommand")
    assert sensors >= STEPS_BEFORE_KILL and commands >= STEPS_BEFORE_KILL
    if role == "plant":
        assert sensors >= m["controller_node"]["frames"]["by_name"]["Sensor"]
    else:
        assert commands >= m["plant"]["frames"]["by_name"]["ServoCommand"]
    assert audit_frame_log(log).log_errors == 0


def test_a_killed_logger_is_restarted_and_its_log_is_whole_up_to_the_kill(tmp_path, udp_bus):
    m = _run_and_kill(tmp_path, udp_bus, "logger", "--no-monitor")
    assert m["timing"]["cycles"] == m["timing"]["cycles_planned"], "the run went on"
    assert any(e.startswith("logger died (exit code -9)") for e in m["events"]), m["events"]
    assert any(e.startswith("logger restarted") for e in m["events"]), m["events"]
    log = m["_out"] / "frames.log"
    # Up to the kill (the last flush), the log is whole; the frames while no logger ran are
    # missing, and the frame-log check says so: the run's evidence is not complete.
    assert _log_counters_consecutive(log, "Sensor", upto=STEPS_BEFORE_KILL - 100) == STEPS_BEFORE_KILL - 100
    check = next(c for c in m["checks"] if c["name"] == "frame_log")
    assert check["verdict"] == "fail" and m["_returncode"] == 1
    assert m["frames"]["log_gaps"] > 0
    # Frames after the restart are there: the log reaches the end of the run.
    assert (
        _count(log, "ServoFeedback") < m["timing"]["cycles"] and _last_step(log) == (m["timing"]["cycles"] - 1) & 0xFF
    )


def _count(path, name: str) -> int:
    fid = Codec().frame_id(name)
    return sum(msg.arbitration_id == fid for msg in read_frame_log(path))


def _last_step(path) -> int:
    codec = Codec()
    fid = codec.frame_id("ServoFeedback")
    last = None
    for msg in read_frame_log(path):
        if msg.arbitration_id == fid:
            last = int(codec.decode(msg, check_sequence=False)["Step"])
    assert last is not None
    return last


def test_a_killed_monitor_leaves_a_readable_recording_is_restarted_and_the_run_passes(tmp_path, udp_bus):
    m = _run_and_kill(tmp_path, udp_bus, "monitor")
    assert any(e.startswith("monitor died (exit code -9)") for e in m["events"]), m["events"]
    assert any(e.startswith("monitor restarted, recording to recording.2.rrd") for e in m["events"]), m["events"]
    assert m["_returncode"] == 0 and m["verdict"] == "pass", m["verdict_reasons"]
    # Killed, the monitor could not write the recording's footer (`rerun rrd verify` says
    # so), but every chunk it flushed reads back with the rerun CLI.
    first, second = m["_out"] / "recording.rrd", m["_out"] / "recording.2.rrd"
    r = verify(first)
    assert r.returncode == 0 or "footer" in r.stdout + r.stderr, r.stdout + r.stderr
    assert len(scalars(first).get("/tracking/reference", [])) > 0
    # The restarted monitor's file is whole, holds the rest of the run, and is under the
    # same recording id, so that a viewer opening both shows one recording.
    r = verify(second)
    assert r.returncode == 0, r.stdout + r.stderr
    # It took the run up from the frame log: its reference is on the run's own sim time,
    # every step from before the death to the end of the run, with no gap at the seam
    # between the logged frames and the live ones.
    t_before = [t for t, _ in series(first)["/tracking/reference"]]
    t_after = np.array([t for t, _ in series(second)["/tracking/reference"]])
    assert t_after[0] < t_before[-1] and t_after[-1] == pytest.approx(60.0)
    assert np.allclose(np.diff(t_after), 0.01), np.unique(np.round(np.diff(t_after), 4))
    assert recording_ids(first) == recording_ids(second) != set()


def test_a_killed_hilrig_run_leaves_no_process_behind(tmp_path, udp_bus):
    """The bus nodes end with the run's STOP; the sentinel, on no bus, notices its parent is gone."""
    out = tmp_path / "run"
    run = start(
        [
            "run",
            "paper_fig4",
            "--mode",
            "realtime",
            "--duration",
            "3",
            "--bus",
            str(udp_bus),
            "--out",
            str(out),
            "--quiet",
            "--no-monitor",
        ]
    )
    wait_for_frame(udp_bus, "ServoCommand", peers={"hilrig run": run})
    sentinel = node_pid("sentinel", out)
    run.kill()
    run.communicate(timeout=60)
    deadline = time.monotonic() + 30.0
    while (left := _processes_of(out)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert left == [], f"processes outlived a killed hilrig run: {left}"
    assert _processes_of(out) == [] and sentinel not in _processes_of(out)
    assert list(out.glob("sentinel*.json")), "the sentinel still wrote what it saw"


def _processes_of(out) -> list[int]:
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                argv = (d / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"hilrig" in argv and any(str(out).encode() in a for a in argv):
                found.append(int(d.name))
    return found


def test_a_stalled_controller_that_comes_back_is_held_and_the_run_goes_on(tmp_path, udp_bus):
    # SIGSTOP freezes the controller process for 80 ms, as a host that deschedules it would:
    # 8 sensor frames unanswered, past the 3-period rule, within timing.peer_stall_s (250
    # ms). Its heartbeat said OPERATIONAL, and hilrig run watches its process, so the
    # conductor holds the silence instead of ending the run; the platform's watchdog put
    # the servo to failsafe, as on a real rig. The 80 ms is the stimulus, not a wait.
    out = tmp_path / "run"
    scenario = tmp_path / "rt.yaml"
    sc = yaml.safe_load((Path(__file__).parents[1] / "configs" / "scenarios" / "paper_fig4.yaml").read_text())
    sc["timing"].update(max_deadline_misses=10**6)
    scenario.write_text(yaml.safe_dump(sc))
    args = ["--mode", "realtime", "--duration", "3", "--bus", str(udp_bus), "--out", str(out)]
    run = start(["run", str(scenario), *args, "--quiet", "--no-monitor"])
    wait_for_frame(udp_bus, "ServoCommand", count=100, peers={"hilrig run": run})
    pid = node_pid("controller", out)
    os.kill(pid, signal.SIGSTOP)
    time.sleep(0.08)
    os.kill(pid, signal.SIGCONT)
    run.communicate(timeout=120)
    m = json.loads((out / "metrics.json").read_text())
    cond = m["conductor"]
    assert cond["outcome"] == "completed" and m["timing"]["cycles"] == 300, cond["events"]
    # At least the one it was stopped for (8 frames); the host may add one of its own: a
    # CI run here counted 2, the other a stall of 3 periods or more in the same 3 s run.
    assert cond["controller_silences"] >= 1 and cond["max_unanswered"] >= 5, cond
    assert any("controller silent at run step" in e for e in cond["events"]), cond["events"]
    assert m["plant"]["watchdog_latches"] >= 1, "the platform's failsafe latched on the silence"
    # The unanswered steps are deadline misses, each put to its cause: a process stopped by a
    # signal is not waiting for a CPU, and no sentinel sees it, so they are the controller's
    # (docs/verdict.md): nothing independent of it shows the host took its time.
    by_cause = m["timing"]["misses_by_cause"]
    assert m["timing"]["deadline_misses"] >= 5 and sum(by_cause.values()) == m["timing"]["deadline_misses"]
    assert by_cause["controller"] >= 5, by_cause
