"""The whole rig on SocketCAN vcan0, with the wire captured by candump and replayed by canplayer.

Only what needs SocketCAN is here: the rig on vcan0 as candump sees it, canplayer's replay,
a rig's own DBC through extended-ID filters, and the interface taken down mid-run. Under
the VM's emulation timing means nothing, so the real-time runs here go at 20 Hz with a
40 ms deadline and no deadline-miss limit; the timing tests run on the host.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from candump import Candump, CaptureReport, check_capture, match_replies, read_capture
from helpers import arming_log, hilrig_argv, run_rig, short_scenario

from hilrig.bus import BusConfig
from hilrig.paths import CONFIG_DIR
from hilrig.protocol import DBC_PATH
from hilrig.protocol.binding import BINDING_DIR
from hilrig.rig.arming import bus_reach, link_kind

# Under emulation a run takes about a minute (tools/bench/vm_python_start.py: each Python start 1-15 s).
pytestmark = [pytest.mark.vcan, pytest.mark.timeout(1800)]

VCAN_BUS = CONFIG_DIR / "buses" / "vcan0.yaml"
CONTROL_PATH = (
    "Sensor",
    "Reference",
    "ServoCommand",
    "ServoFeedback",
    "PlantTelemetry",
    "ControllerTelemetry",
    "ControllerTelemetry2",
)


#: Python starts many times slower under emulation: the nodes get minutes to open their buses.
STARTUP = {"startup_timeout_s": 600.0}


@dataclass(frozen=True)
class CapturedRun:
    metrics: dict  # the run's metrics.json
    capture: Path  # what candump -L saw on vcan0
    wire: CaptureReport  # the capture, decoded and checked independently of hilrig


def guard_changes(run_dir: Path) -> str:
    """The controller's guard changes, for a failed run's message: the VM's run cannot be opened after."""
    report = run_dir / "controller.json"
    return f"\nguard changes: {json.loads(report.read_text())['guard']}" if report.exists() else ""


def captured_run(
    tmp_path: Path,
    findings: list[str],
    mode: str,
    duration: float,
    timing: dict | None = None,
    extra: tuple[str, ...] = (),
    dbcs: tuple[Path, ...] = (DBC_PATH,),
    **scenario: object,
) -> CapturedRun:
    sc = short_scenario(
        tmp_path, acceptance={"max_rmse_after_10s_deg": None}, timing={**STARTUP, **(timing or {})}, **scenario
    )
    capture = tmp_path / f"candump-{mode}.log"
    with Candump(capture):
        r = run_rig(
            sc, mode, VCAN_BUS, tmp_path / mode, "--duration", str(duration), "--no-monitor", *extra, timeout=900
        )
    assert r.returncode == 0, r.stdout + r.stderr + guard_changes(tmp_path / mode)
    m = json.loads((tmp_path / mode / "metrics.json").read_text())
    rep = check_capture(read_capture(capture), dbcs)
    fr = m["frames"]
    findings.append(
        f"{mode}: interface {m['bus']['interface']}, channel {m['bus']['channel']}: {m['timing']['cycles']} cycles,"
        f" checks {'passed' if m['passed'] else 'FAILED'}, {fr['lost']} lost, {fr['crc_errors']} CRC errors,"
        f" {fr['wrong_sequence']} out of sequence, {m['wall_time_s']:.0f} s wall"
    )
    ph = m["phases"]
    findings.append(
        f"{mode}: where the wall time went: READY "
        + ", ".join(f"{n} {t:.0f} s" for n, t in ph["ready_s"].items())
        + f"; conductor out at {ph['conductor_exit_s'] or 0:.0f} s, all stopped at {ph['stopped_s'] or 0:.0f} s,"
        f" then the report {ph['report_s'] or 0:.0f} s"
    )
    findings.append(
        f"{mode}: candump -L captured {sum(rep.counts.values())} frames of {len(rep.counts)} messages;"
        f" {len(rep.unknown_ids)} unknown IDs, {rep.crc_failures} CRC failures,"
        f" {rep.counter_breaks} counter breaks, {len(rep.out_of_range)} values out of range"
    )
    return CapturedRun(m, capture, rep)


@pytest.fixture(scope="module")
def lockstep(vcan0, tmp_path_factory, findings):
    return captured_run(tmp_path_factory.mktemp("vcan-lockstep"), findings, "lockstep", 10.0)


#: 20 Hz and no busy-polling: under emulation, 100 Hz with spinning processes starves the VM's two CPUs.
#: A live controller's silence is held for up to 10 s (peer_stall_s): in one CI run the guest
#: left it silent for 20 frames (1 s; the emulator's latency p50 was 68 ms), and the
#: conductor called it lost, which says how slow the guest is, not what the rig does.
VM_REALTIME = {
    "deadline_s": 0.04,
    "max_deadline_misses": 100000,
    "peer_timeout_periods": 20,
    "peer_stall_s": 10.0,
    "watchdog_s": 1.0,
    "spin_s": 0.0,
}
#: The servo check's slack must cover the rig's command-to-feedback latency: under the VM's
#: emulation it reached 480 ms (a p99 of 360 ms) at 20 Hz, so 20 periods (1 s), as a slow
#: rig would declare it. With 3 (150 ms) the check latched a healthy servo there.
VM_FAILSAFE = {"servo": {"slack_periods": 20}}


def test_lockstep_rig_on_socketcan(lockstep):
    m = lockstep.metrics
    assert m["bus"]["interface"] == "socketcan" and m["bus"]["channel"] == "vcan0"
    assert m["passed"] is True
    assert m["timing"]["cycles"] == 1000
    assert m["frames"]["lost"] == 0 and m["frames"]["crc_errors"] == 0


def test_candump_capture_of_lockstep_decodes_with_the_dbc(lockstep):
    m, rep = lockstep.metrics, lockstep.wire
    assert rep.unknown_ids == set()
    assert rep.crc_failures == 0
    assert rep.counter_breaks == 0
    assert rep.out_of_range == []
    for name in CONTROL_PATH:
        assert rep.counts[name] == m["timing"]["cycles"], name
    # Each command answers its own sensor frame, matched by the Step signals on the wire.
    replies = match_replies(rep, "Sensor", "ServoCommand")
    assert (replies.answered, replies.orphans, replies.unanswered) == (m["timing"]["cycles"], 0, 0), replies


def test_canplayer_replay_decodes_identically_in_a_listen_only_process(lockstep, tmp_path, findings):
    capture = lockstep.capture
    out = tmp_path / "replayed.jsonl"
    listener = subprocess.Popen(
        hilrig_argv("decode", "--bus", str(VCAN_BUS), "--out", str(out)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert listener.stdout is not None and listener.stdout.readline().strip() == "READY decode"
        # At 2 ms a frame, not at the capture's own pace: the capture spans the nodes' start-up
        # too (minutes under emulation: one run's took 249 s of wall for its 10 s), and what
        # is tested is what the listener decodes, not when.
        subprocess.run(["canplayer", "-t", "-g", "2", "-I", str(capture)], check=True, timeout=300)
        listener.wait(timeout=60)  # it stops at the run's end-of-run frame
    finally:
        if listener.poll() is None:
            listener.kill()
    offline = subprocess.run(hilrig_argv("decode", str(capture)), capture_output=True, text=True, timeout=120)
    assert offline.returncode == 0, offline.stderr

    def strip(lines):
        recs = [json.loads(x) for x in lines if x.strip()]
        return [(r["name"], r["e2e"], r["signals"]) for r in recs]

    live = strip(out.read_text().splitlines())
    recorded = strip(offline.stdout.splitlines())
    # The listener stops at the end-of-run frame; the capture goes on with the nodes' last heartbeats.
    end = next(i for i, (name, _, sig) in enumerate(recorded) if name == "RunControl" and sig["Command"] == 5)
    assert len(recorded) > 1000
    assert live == recorded[: end + 1], (live[-3:], recorded[end - 2 : end + 4])
    findings.append(f"canplayer replay: {len(live)} frames decoded live by `hilrig decode`, identical to the capture")


def test_a_rigs_own_dbc_is_rehearsed_on_socketcan_before_the_hardware(vcan0, tmp_path, findings):
    # Rest-bus emulation of configs/bindings/rig_example: 29-bit IDs through SocketCAN's
    # extended-ID filters, big-endian radians, bare alive counters, no step numbers.
    rig_dbc = BINDING_DIR / "rig_example.dbc"
    run = captured_run(
        tmp_path,
        findings,
        "realtime",
        5.0,
        timing=VM_REALTIME,
        extra=("--binding", "rig_example"),
        dbcs=(DBC_PATH, rig_dbc),
        sample_time=0.05,
        failsafe=VM_FAILSAFE,
    )
    rep, m = run.wire, run.metrics
    assert m["binding"] == "rig_example" and m["timing"]["cycles"] == 100
    assert rep.unknown_ids == set() and rep.counter_breaks == 0 and rep.out_of_range == []
    # The rig's frames went out as 29-bit frames, and hilrig's own sensor and command never did.
    # A controller behind sends no command for a step it took with the next one queued
    # (superseded): in one CI run under emulation here, 94 commands and 6 superseded.
    superseded = m["controller_node"]["superseded"]
    assert rep.counts["YawAngleMsg"] >= 100 and rep.counts["ServoCmd"] + superseded >= 100, (rep.counts, superseded)
    assert "Sensor" not in rep.counts and "ServoCommand" not in rep.counts, rep.counts
    # The gyro with every angle frame, the feedback every other one (its 20 ms over the angle's 10).
    assert abs(rep.counts["YawRateMsg"] - rep.counts["YawAngleMsg"]) <= 1, rep.counts
    assert rep.counts["ServoFb"] == pytest.approx(rep.counts["YawAngleMsg"] / 2, abs=1), rep.counts
    heard = m["controller_node"]["frames"]["by_name"]
    assert heard["YawAngleMsg"] >= 100, "the controller heard them through its extended-ID filters"


def test_an_interface_taken_down_mid_run_takes_every_node_to_its_safe_state(vcan0, tmp_path, findings):
    # The real thing an unplugged adapter does to SocketCAN: the interface goes down under
    # the running nodes, and every send and receive fails. Each node takes its safe state
    # (the controller latched disarmed, the emulator's servo at failsafe), ends with the
    # fix named and no traceback, and the run's report and frame log are written.
    sc = short_scenario(
        tmp_path, acceptance={"max_rmse_after_10s_deg": None}, timing={**STARTUP, **VM_REALTIME}, sample_time=0.05
    )
    out = tmp_path / "run"
    run = subprocess.Popen(
        hilrig_argv(
            "run",
            str(sc),
            "--mode",
            "realtime",
            "--bus",
            str(VCAN_BUS),
            "--out",
            str(out),
            "--duration",
            "120",
            "--no-monitor",
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    watch = subprocess.Popen(["candump", "-L", "vcan0,110:7FF"], stdout=subprocess.PIPE, text=True)
    try:
        assert watch.stdout is not None
        for _ in range(20):  # the run is under way: the controller is commanding
            assert watch.stdout.readline(), "candump ended before 20 servo commands"
        subprocess.run(["ip", "link", "set", "vcan0", "down"], check=True)
        stdout, stderr = run.communicate(timeout=600)
    finally:
        watch.kill()
        watch.wait()
        subprocess.run(["ip", "link", "set", "vcan0", "up"], check=True)
        if run.poll() is None:
            run.kill()
    assert run.returncode not in (0, None), stdout
    assert "Traceback" not in stdout + stderr, stdout + stderr
    assert "the bus failed" in stdout + stderr and "hilrig doctor" in stdout + stderr
    m = json.loads((out / "metrics.json").read_text())
    ctl, plant = m["controller_node"], m["plant"]
    assert ctl["outcome"] == "bus_lost", ctl["outcome"]
    assert arming_log(ctl)[-1] == ("estopped", "bus failure"), ctl["arming"]
    assert plant["outcome"] == "bus_lost" and any("servo to failsafe" in e for e in plant["events"]), plant
    assert m["frames"]["logged"] > 0, "the frame log up to the failure was kept"
    findings.append(
        f"interface down mid-run: exit {run.returncode}; controller {ctl['outcome']} ({ctl['arming'][-1]}),"
        f" plant {plant['outcome']}, conductor {m['conductor']['outcome']}; {m['frames']['logged']} frames logged"
    )


def test_vcan0_is_told_virtual_by_its_link_kind_and_a_missing_link_real(vcan0):
    # The VM's own kernel answers: every run of this group on vcan0 relies on it, as the
    # emulator is refused on a bus the rule calls real (hilrig.rig.arming).
    assert link_kind(vcan0) == "vcan"
    assert not bus_reach(BusConfig(interface="socketcan", channel=vcan0)).real
    assert bus_reach(BusConfig(interface="socketcan", channel="can7")).real
