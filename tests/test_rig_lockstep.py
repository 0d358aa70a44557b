"""The whole rig in lockstep on udp_multicast: plant, controller and logger as real processes."""

import json
import xml.etree.ElementTree as ET

import can
import numpy as np
import pytest
from helpers import PAPER, run_rig, short_scenario, udp_bus_config

from hilrig.observe.trace import Trace
from hilrig.offline.simulation import simulate
from hilrig.protocol import Codec, E2EStatus
from hilrig.scenario import build_controller, load_scenario

ANGLE_LSB = 0.001  # YawAngle resolution in the DBC
COMMAND_LSB = 0.0001  # Command resolution


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("lockstep")
    bus = udp_bus_config(d)
    r = run_rig(PAPER, "lockstep", bus, d / "run", "--junit", str(d / "junit.xml"))
    return d, r


def test_paper_scenario_passes_with_no_lost_frames(lockstep_run):
    d, r = lockstep_run
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads((d / "run" / "metrics.json").read_text())
    assert m["passed"] is True
    assert m["timing"]["cycles"] == 6000
    assert m["tracking"]["rmse_after_10s_deg"] <= 0.05
    assert m["frames"]["lost"] == 0 and m["frames"]["crc_errors"] == 0
    for key in ("p50", "p99", "max"):
        assert m["timing"]["latency_us"][key] > 0
    assert {c["name"] for c in m["checks"]} >= {"deadline_misses", "frames_lost", "crc_errors", "tracking"}
    assert "PASSED" in r.stdout and "latency" in r.stdout
    assert (d / "run" / "config.yaml").exists()


def test_junit_report_lists_every_check(lockstep_run):
    d, _ = lockstep_run
    suite = ET.parse(d / "junit.xml").getroot().find("testsuite")
    assert suite is not None and suite.get("failures") == "0"
    m = json.loads((d / "run" / "metrics.json").read_text())
    assert len(suite.findall("testcase")) == len(m["checks"])


def test_lockstep_over_can_equals_the_offline_run(lockstep_run):
    d, _ = lockstep_run
    sc = load_scenario(PAPER)
    offline = simulate(sc, build_controller(sc))
    rig = Trace.read_csv(d / "run" / "trace.csv")
    assert len(rig) == len(offline)
    # The only difference is the DBC's quantisation of sensors, reference and command.
    assert np.max(np.abs(rig["true_angle"] - offline["true_angle"])) < ANGLE_LSB
    assert np.max(np.abs(rig["command"] - offline["command"])) < 10 * COMMAND_LSB


def test_frame_log_decodes_with_counters_in_sequence(lockstep_run):
    d, _ = lockstep_run
    codec = Codec()
    counts: dict[str, int] = {}
    bad = []
    steps = []
    for msg in can.LogReader(str(d / "run" / "frames.log")):
        f = codec.decode(msg)
        counts[f.name] = counts.get(f.name, 0) + 1
        if f.status not in (E2EStatus.OK, E2EStatus.INITIAL):
            bad.append((f.name, f.status))
        if f.name == "Sensor":
            steps.append(int(f["Step"]))
    assert bad == [], bad[:5]
    assert counts["Sensor"] == counts["Reference"] == counts["ServoCommand"] == 6000
    assert counts["ControllerTelemetry"] == counts["PlantTelemetry"] == 6000
    assert steps == [k & 0xFF for k in range(6000)]


def test_decimated_telemetry_goes_every_nth_step_and_the_trace_keeps_every_step(tmp_path):
    sc = short_scenario(tmp_path, duration=3.0, timing={"telemetry_every": 4})
    r = run_rig(sc, "lockstep", udp_bus_config(tmp_path), tmp_path / "run", "--no-monitor")
    assert r.returncode == 0, r.stdout + r.stderr
    counts: dict[str, int] = {}
    codec = Codec()
    for msg in can.LogReader(str(tmp_path / "run" / "frames.log")):
        name = codec.decode(msg, check_sequence=False).name
        counts[name] = counts.get(name, 0) + 1
    assert counts["Sensor"] == counts["ServoCommand"] == counts["ServoFeedback"] == 300
    # Steps 0, 4, ..., 296: the control path is untouched, and the run ends on the last of them.
    assert counts["ControllerTelemetry"] == counts["ControllerTelemetry2"] == counts["PlantTelemetry"] == 75
    assert len(Trace.read_csv(tmp_path / "run" / "trace.csv")) == 300
    conductor = json.loads((tmp_path / "run" / "conductor.json").read_text())
    assert not any("without the controller's last telemetry" in e for e in conductor["events"])
