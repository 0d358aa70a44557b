"""The whole rig on a rig's own DBC, through its binding: rest-bus emulation, rehearsed before the hardware.

The emulator plays the example rig of configs/bindings/rig_example (29-bit IDs,
big-endian radians, a gyro in a message of its own, feedback at half the rate, bare
alive counters, no step numbers); the controller, the conductor and the monitor read
and write those frames through the same binding. The capture is then decoded with
cantools from the rig's DBC alone, as the rig's own tools would.
"""

from __future__ import annotations

import itertools
import json
import subprocess
from collections import Counter

import can
import cantools
import numpy as np
import pytest
import yaml
from helpers import (
    RIG_DBC,
    arming_log,
    hilrig_argv,
    run_hilrig,
    run_rig,
    run_rig_judged,
    short_scenario,
    start_rig,
    timer_binding,
    udp_bus_config,
    wait_for_frame,
)
from rrd import scalars

from hilrig.bus import BusConfig, open_bus
from hilrig.observe.frame_log import plant_share_from_log, read_frame_log
from hilrig.observe.trace import Trace
from hilrig.protocol import Codec
from hilrig.protocol.binding import BINDING_DIR, HILRIG_DBC, load_binding
from hilrig.protocol.steps import RunStart
from hilrig.protocol.vocabulary import MessageId, RunControlCommand
from hilrig.scenario import load_scenario
from hilrig.verdict.attribution import host_watchdog_latch, read_sentinels, sentinel_spans
from hilrig.verdict.reports import ControllerReport, PlantReport

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

DURATION = 12.0  # the tracking check judges the error after 10 s
CYCLES = round(DURATION / 0.01)


@pytest.fixture(scope="module")
def rig_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rig-binding")
    bus = udp_bus_config(tmp)
    # The deadline and the miss limit of the real-time tests (tests/test_rig_realtime.py): the
    # binding is what is tested here, not how noisy the shared machine is.
    sc = short_scenario(tmp, timing={"deadline_s": 0.004, "max_deadline_misses": CYCLES // 100})
    out = tmp / "run"
    r, m = run_rig_judged(sc, bus, out, "--duration", str(DURATION), "--binding", "rig_example", "--viewer", "none")
    return r, out, m


def test_the_loop_closes_on_the_rigs_own_frames(rig_run):
    r, _out, m = rig_run
    # Pass, or inconclusive when the host stalled where a deadline was judged (never failed for it).
    assert (r.returncode, m["verdict"]) in ((0, "pass"), (5, "inconclusive")), r.stdout + r.stderr
    checks = {c["name"]: c for c in m["checks"]}
    assert checks["tracking"]["verdict"] == "pass", checks["tracking"]  # RMS after 10 s under the paper's 0.05 deg
    assert m["binding"] == "rig_example" and m["timing"]["cycles"] == CYCLES
    assert m["frames"]["lost"] == 0 and checks["frame_log"]["verdict"] == "pass", checks["frame_log"]
    # The controller spoke the rig's command message, never hilrig's.
    sent = m["controller_node"]["sent"]
    assert sent.get("ServoCmd", 0) >= CYCLES and "ServoCommand" not in sent, sent
    # The conductor timed the responses on the rig's frames.
    assert m["conductor"]["responses"]["judged"] + m["conductor"]["responses"]["sensor_late"] == CYCLES
    # It sent the reference as the rig's YawSetpoint, never as hilrig's keyed Reference, and
    # the controller took the freshest every step (a keyed one missing would be counted).
    assert m["conductor"]["sent"].get("YawSetpoint", 0) >= CYCLES and "Reference" not in m["conductor"]["sent"]
    assert m["controller_node"]["missing_reference"] == 0


def test_the_wire_carries_the_rigs_frames_as_its_own_dbc_says(rig_run):
    _, out, _ = rig_run
    db = cantools.database.load_file(str(RIG_DBC))
    rig = {(msg.frame_id, True): msg for msg in db.messages}
    seen: Counter[str] = Counter()
    alive: dict[str, list[int]] = {}
    positions, setpoints = [], []
    for frame in read_frame_log(out / "frames.log"):
        key = (frame.arbitration_id, frame.is_extended_id)
        hilrigs = ((MessageId.Sensor, False), (MessageId.ServoCommand, False), (MessageId.Reference, False))
        assert key not in hilrigs, "hilrig's own sensor, command or reference"
        msg = rig.get(key)
        if msg is None:
            continue
        seen[msg.name] += 1
        values = msg.decode(bytes(frame.data))
        if "Alive" in values:
            alive.setdefault(msg.name, []).append(int(values["Alive"]))
        if msg.name == "ServoCmd":
            positions.append(values["PosMrad"])
        if msg.name == "YawSetpoint":
            setpoints.append(values["SetpointRad"])
    assert seen["YawAngleMsg"] >= CYCLES and seen["YawRateMsg"] == seen["YawAngleMsg"]
    assert seen["ServoCmd"] >= CYCLES
    # The feedback at its own 20 ms: every other step.
    assert seen["ServoFb"] == pytest.approx(seen["YawAngleMsg"] / 2, abs=1)
    # The alive counters run on without a gap, by the DBC's own ranges (0..255, 0..15).
    assert seen["YawSetpoint"] >= CYCLES
    # The reference in the rig's radians: the paper's ends at 10 deg.
    assert setpoints[-1] == pytest.approx(np.radians(10.0), abs=1e-3)
    for name, modulo in (("YawAngleMsg", 256), ("ServoCmd", 16), ("YawSetpoint", 256)):
        c = alive[name]
        assert all((b - a) % modulo == 1 for a, b in itertools.pairwise(c)), name
    # Commands in the rig's units: near the trim (9.16 deg = 160 mrad), well inside the servo's range.
    assert 100.0 < sorted(positions)[len(positions) // 2] < 220.0


def test_the_monitor_shows_the_rigs_frames_where_hilrigs_would_be(rig_run):
    _, out, _ = rig_run
    s = scalars(out / "recording.rrd")
    assert len(s["/tracking/yaw_angle"]) >= CYCLES and len(s["/actuator/command"]) >= CYCLES
    # One servo, one series: the rig's ServoFb (every 20 ms), not hilrig's ServoFeedback beside it too.
    assert 0.4 < len(s["/actuator/feedback"]) / len(s["/tracking/yaw_angle"]) < 0.6
    # Converted to deg: the paper's reference ends at 10 deg, and the rig's YawSetpoint shows it.
    assert s["/tracking/yaw_angle"][-1] == pytest.approx(10.0, abs=0.5)
    assert len(s["/tracking/reference"]) >= CYCLES and s["/tracking/reference"][-1] == pytest.approx(10.0, abs=0.01)


def test_lockstep_on_a_stream_without_step_numbers_is_refused_with_the_fix(tmp_path, udp_bus):
    r = run_rig(short_scenario(tmp_path), "lockstep", udp_bus, tmp_path / "run", "--binding", "rig_example")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "lockstep pairs each command with its sensor frame, and each step with its reference, by step" in r.stderr
    assert "YawAngleMsg, ServoCmd or YawSetpoint carries none" in r.stderr
    assert "use --mode realtime" in r.stderr


def test_a_timer_trigger_in_lockstep_is_refused_with_the_fix(tmp_path, udp_bus):
    path = timer_binding(tmp_path)
    r = run_rig(short_scenario(tmp_path), "lockstep", udp_bus, tmp_path / "run", "--binding", str(path))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "trigger: timer runs the controller on its own clock" in r.stderr and "use --mode realtime" in r.stderr


def test_a_controller_on_its_own_timer_closes_the_loop_on_the_freshest_values(tmp_path, udp_bus):
    # The timer starts half a period after the first angle frame and keeps its own clock;
    # each tick takes the freshest angle and gyro within their ages. The emulator's servo
    # takes the last command of each period, and the deadline is judged on the ticks.
    path = timer_binding(tmp_path)
    sc = short_scenario(tmp_path, timing={"deadline_s": 0.004, "max_deadline_misses": CYCLES // 100})
    out = tmp_path / "run"
    r, m = run_rig_judged(sc, udp_bus, out, "--duration", str(DURATION), "--binding", str(path), "--no-monitor")
    assert (r.returncode, m["verdict"]) in ((0, "pass"), (5, "inconclusive")), r.stdout + r.stderr
    checks = {c["name"]: c for c in m["checks"]}
    assert checks["tracking"]["verdict"] == "pass", checks["tracking"]
    ctl = m["controller_node"]
    # The steps were its timer's (a frame-triggered controller counts no ticks): one a
    # period from its first tick to its disarm at STOP, but for those a stall of a period or
    # more passed (a CI run counted 1196 ticks in 1200 periods). The first tick comes half a
    # period after the first frame after ARM; timed from ARM, a frame a stall held up at the
    # start took a CI run 0.09 of a period past the bound, so it is timed from the
    # controller's own record of its first tick. The last tick due before the disarm may
    # lose to it, and each restart of the grid puts the count up to a period off the time
    # it took (its new phase is the late tick's).
    (armed, disarmed), first = (e["t"] for e in ctl["arming"][:2]), ctl["first_tick_due"]
    assert arming_log(ctl)[1] == ("disarmed", "conductor (end of run)"), ctl["arming"]
    assert armed < first < disarmed, (armed, first, disarmed)
    periods = ctl["ticks"] + ctl["tick_regrid_s"] / 0.01
    window = (disarmed - first) / 0.01  # ticks due at first, first + 1 period, ... before the disarm
    off = 1 + ctl["tick_regrids"]
    assert window - off <= periods <= window + off, (ctl["ticks"], ctl["tick_regrid_s"], ctl["tick_regrids"], window)
    assert ctl["sent"]["ServoCmd"] == ctl["ticks"], (ctl["ticks"], ctl["sent"])
    cond = {c["name"]: c for c in m["conductor"]["checks"]}
    assert cond["deadline_misses"]["verdict"] == "not_applicable", cond["deadline_misses"]
    assert m["timing"]["deadline_misses"] == ctl["tick_miss_count"]


def test_an_outside_platform_in_its_own_dbc_is_driven_and_its_trace_read_from_the_log(tmp_path, udp_bus):
    # The emulator, started on its own as the rig would be, speaking only the rig's DBC;
    # `hilrig run --plant external` drives it and rebuilds the platform's trace from the
    # frame log, through the binding.
    sc = short_scenario(tmp_path, acceptance={"max_rmse_after_10s_deg": None}, timing={"max_deadline_misses": 10**6})
    platform = subprocess.Popen(
        hilrig_argv(
            "plant",
            str(sc),
            "--mode",
            "realtime",
            "--bus",
            str(udp_bus),
            "--binding",
            "rig_example",
            "--out",
            str(tmp_path / "platform"),
        ),
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert platform.stdout is not None and platform.stdout.readline().strip() == "READY plant"
        r = run_rig(
            sc,
            "realtime",
            udp_bus,
            tmp_path / "run",
            "--plant",
            "external",
            "--duration",
            "4",
            "--binding",
            "rig_example",
            "--no-monitor",
            timeout=120,
        )
    finally:
        platform.kill()
        platform.wait()
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["roles"]["plant"] == "external" and m["timing"]["cycles"] == 400
    trace = Trace.read_csv(tmp_path / "run" / "trace.csv")
    assert len(trace) == 400 and np.all(np.isfinite(trace["angle"])) and np.all(np.isfinite(trace["command"]))
    assert np.all(np.isfinite(trace["ref_angle"])), "every step had its reference"
    # From 5 deg off the reference, pulled in: the last second's RMS error (untracked: near 5 deg).
    # The outside platform keeps its own watchdog, which the rig's verdict does not see. A CI
    # run's host stopped the rig past it (a 34 ms command silence of a 30 ms watchdog, 1138
    # stalls in 4 s): the servo went to failsafe at 2.77 s and the angle drifted 3 deg off.
    # Then the latch must be the host's, by the rule `hilrig run` applies to its own
    # emulator, and the second before it is what the rig's driving shows (0.07 deg there).
    end = 4.0
    latch = PlantReport.read(tmp_path / "platform" / "plant.json").first_watchdog_latch
    if latch is not None:
        watchdog = load_scenario(sc).timing.watchdog_s
        run = tmp_path / "run"
        host = sentinel_spans(run, read_sentinels(run), ControllerReport.read(run / "controller.json").cpu)
        assert host_watchdog_latch(latch, host, watchdog, lambda j: False, 0.01) is latch, latch
        end = latch.step * 0.01
        if end < 1.5:
            pytest.skip(f"inconclusive: the host's stalls latched the platform's failsafe at {end:.2f} s, pulling in")
    err = trace["angle"] - trace["ref_angle"]
    late = (trace["t"] >= end - 1.0) & (trace["t"] < end)
    assert np.sqrt(np.mean(err[late] ** 2)) < 0.5, (end, latch)
    # The commands in the trace are the rig's, converted back to servo deg: near the trim.
    assert 5.0 < float(np.median(trace["command"])) < 14.0


@pytest.mark.parametrize(
    ("events", "held"),
    [
        # The platform's frame of step 2 came late; the controller's timer had run step 2
        # without it (C2, before S2) and leaves S2 unanswered (a CI run's log, in small).
        (["S0", "C0", "S1", "C1", "C2", "S2", "S3", "C3", "S4", "C4"], [1.0, 3.0, 3.0, 4.0, 5.0]),
        # The command of step 2 held up past step 3's sensor frame.
        (["S0", "C0", "S1", "C1", "S2", "S3", "C2", "C3", "S4", "C4"], [1.0, 2.0, 2.0, 4.0, 5.0]),
    ],
)
def test_a_step_the_log_gives_no_command_reads_the_command_the_servo_held(tmp_path, events, held):
    # The log of an outside platform on the rig's DBC, written by python-can's own writer.
    # ServoCmd carries no step: a command belongs to the last sensor frame before it, as
    # the platform takes it, and a step that got none ran on the one before. Before the
    # share held commands, such a step read NaN (CI failed on it).
    b = load_binding("rig_example")
    codec = Codec(binding=b)
    cmd = b.servo_command
    frames = [
        codec.encode(
            "RunControl", {"Command": int(RunControlCommand.START), "Mode": 0, "Arg": RunStart.arg(True, 0, 1)}
        )
    ]
    for event in events:  # Sk: step k's sensor frames; Ck: a command worth 1 + k servo deg
        k = int(event[1])
        if event[0] == "S":
            frames.append(codec.encode("YawRateMsg", {"RateRadS": 0.0}))
            frames.append(codec.encode("YawAngleMsg", {"AngleRad": 0.01 * k, "Status": 0}))
        else:
            frames.append(codec.encode("ServoCmd", {"PosMrad": cmd.from_hilrig(1.0 + k), "Enable": 1}))
    log = tmp_path / "frames.log"
    with can.Logger(str(log)) as writer:
        for i, f in enumerate(frames):
            f.timestamp = 1000.0 + 0.001 * i
            f.channel = "vcan0"
            writer.on_message_received(f)
    share, first = plant_share_from_log(log, 0, b)
    assert first == share["step"][0]
    assert list(share["command"]) == pytest.approx(held, abs=0.006)  # PosMrad: 0.1 mrad = 0.0057 deg
    assert np.all(np.isfinite(share["command"]))


def test_an_emergency_stop_moved_by_the_binding_stops_every_node_there(tmp_path, udp_bus, nodes):
    # hilrig's own DBC with the E-stop moved to 0x005 (as on a rig whose DBC has 0x010):
    # every node hears it there, and `hilrig estop --binding` sends it there.
    binding = yaml.safe_load((BINDING_DIR / "hilrig.yaml").read_text())
    binding["dbc"] = str(HILRIG_DBC)
    binding["estop"] = {"id": 0x005}
    path = tmp_path / "moved_estop.yaml"
    path.write_text(yaml.safe_dump(binding))
    rig = start_rig(nodes, "--binding", str(path))
    wait_for_frame(udp_bus, "ServoCommand", peers=rig)
    r = run_hilrig("estop", "--bus", str(udp_bus), "--binding", str(path), timeout=30)
    assert r.returncode == 0 and "emergency stop sent" in r.stdout and "(ID 0x005)" in r.stdout, r.stdout + r.stderr
    for name, p in rig.items():
        assert p.wait(timeout=30) == 4, name
    ctl = json.loads((tmp_path / "controller" / "controller.json").read_text())
    assert arming_log(ctl)[-1] == ("estopped", "operator"), ctl["arming"]


def test_the_rigs_own_emergency_stop_stops_every_node_at_stop_and_not_at_run(tmp_path, udp_bus, nodes):
    # rig_example binds the rig's own RigStop: the panel's frames, from the rig's DBC alone,
    # each the panel's first as far as any node knows. At RUN (the panel's cyclic state)
    # nothing stops; at STOP every node latches, as for hilrig's own EmergencyStop.
    b = load_binding("rig_example")
    rig = start_rig(nodes, "--binding", "rig_example")
    panel = cantools.database.load_file(str(RIG_DBC)).get_message_by_name("RigStop")
    cmd = (b.servo_command.message.frame_id, True)

    def stop_frame(request: int) -> can.Message:
        return can.Message(
            arbitration_id=panel.frame_id,
            data=panel.encode({"StopRequest": request, "Origin": 9}),
            is_extended_id=True,
        )

    def commands(bus: can.BusABC, count: int) -> None:
        seen = 0
        while seen < count:
            msg = bus.recv(30.0)
            assert msg is not None, f"{seen} of {count} ServoCmd frames within 30 s"
            seen += (msg.arbitration_id, msg.is_extended_id) == cmd

    with open_bus(BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))) as bus:
        commands(bus, 30)  # the run is live
        bus.send(stop_frame(0))
        commands(bus, 20)  # 200 ms on, the controller still commands: RUN stopped nothing
        bus.send(stop_frame(1))
    for name, p in rig.items():
        assert p.wait(timeout=30) == 4, name  # EXIT_ESTOP
    ctl = json.loads((tmp_path / "controller" / "controller.json").read_text())
    assert ctl["outcome"] == "emergency_stop" and arming_log(ctl)[-1] == ("estopped", "unknown"), ctl["arming"]
    assert [state for state, _ in arming_log(ctl)].count("estopped") == 1, ctl["arming"]
