"""The monitor's Rerun recording, read back with the rerun CLI and checked against the frame log."""

import json

import can
import pytest
from helpers import run_hilrig
from rrd import scalars, verify

from hilrig.observe.channels import CHANNELS
from hilrig.protocol import Codec

#: Channels computed from receive timestamps: a replay reads the logger's timestamps, the
#: live monitor its own, so these agree in count and closely in value, not to the bit.
TIMESTAMP_DERIVED = ("/timing/latency_us", "/timing/period_jitter_us", "/timing/deadline_misses", "/bus/")


@pytest.fixture(scope="module")
def live(recorded_run):
    path = recorded_run / "recording.rrd"
    assert verify(path).returncode == 0
    return scalars(path)


def sensor_angles(run_dir):
    codec = Codec()
    return [
        codec.decode(m)["YawAngle"]
        for m in can.LogReader(str(run_dir / "frames.log"))
        if m.arbitration_id == codec.frame_id("Sensor")
    ]


def test_recording_verifies_and_has_every_panel(recorded_run, live):
    r = verify(recorded_run / "recording.rrd")
    assert r.returncode == 0, r.stderr
    # Period jitter is real time's only; a dry run's command is a dry run's only.
    expected = set(CHANNELS) - {"/timing/period_jitter_us", "/actuator/dry_run_command"}
    assert expected <= set(live), sorted(expected - set(live))


def test_one_yaw_sample_per_sensor_frame_with_the_frame_values(recorded_run, live):
    angles = sensor_angles(recorded_run)
    assert len(angles) == 1200
    assert len(live["/tracking/yaw_angle"]) == len(angles)
    assert live["/tracking/yaw_angle"] == pytest.approx(angles, abs=1e-9)
    m = json.loads((recorded_run / "metrics.json").read_text())
    assert len(live["/actuator/command"]) == m["timing"]["cycles"]


def test_replay_of_the_frame_log_matches_the_live_view(recorded_run, live):
    r = run_hilrig("view", str(recorded_run))
    assert r.returncode == 0, r.stderr
    replayed = scalars(recorded_run / "replay.rrd")
    assert set(replayed) == set(live)
    for path, values in live.items():
        if path.startswith(TIMESTAMP_DERIVED):
            assert abs(len(replayed[path]) - len(values)) <= 1, path
        else:
            assert replayed[path] == values, path


def test_view_replays_a_candump_format_log_given_as_a_file(recorded_run, tmp_path):
    # frames.log is in candump -L format; a copy outside its run directory replays with defaults.
    log = tmp_path / "capture.log"
    log.write_text((recorded_run / "frames.log").read_text())
    r = run_hilrig("view", str(log))
    assert r.returncode == 0, r.stderr
    assert len(scalars(tmp_path / "capture.rrd")["/tracking/yaw_angle"]) == 1200


def test_view_of_a_missing_log_names_it(tmp_path):
    r = run_hilrig("view", str(tmp_path / "nothing.log"))
    assert r.returncode == 2 and "nothing.log: no frame log here" in r.stderr


def test_report_compares_runs(recorded_run, tmp_path):
    r = run_hilrig("report", str(recorded_run), "--out", str(tmp_path / "rep"))
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "| run | controller | mode |" in text and "| run | enhanced_mfac | lockstep |" in text
    assert (tmp_path / "rep" / "run.png").read_bytes()[:4] == b"\x89PNG"
