"""A long recording goes on in a new file: real .rrd files, read back with the rerun CLI."""

import subprocess

from rrd import RERUN, recording_ids, scalars, verify

from hilrig.observe.channels import Sample
from hilrig.observe.recorder import Recorder


def test_a_long_recording_goes_on_in_new_files_each_styled_one_recording_and_nothing_lost(tmp_path):
    # Two channels, flushed every 10 samples (two chunks a flush), a new file every 6 chunks.
    rec = Recorder(tmp_path / "recording.rrd", batch=10, max_delay_s=1e9, segment_chunks=6, recording_id="long-run")
    steps = 60
    for k in range(steps):
        t, wall = k * 0.01, 1000.0 + k * 0.01
        rec.add([Sample("/tracking/yaw_angle", t, wall, float(k)), Sample("/actuator/command", t, wall, -float(k))])
    rec.close()
    names = [p.name for p in rec.paths]
    assert names == ["recording.rrd", "recording.part2.rrd", "recording.part3.rrd", "recording.part4.rrd"], names
    angles: list[float] = []
    for path in rec.paths:
        assert verify(path).returncode == 0, path
        assert recording_ids(path) == {"long-run"}, path
        printed = subprocess.run([RERUN, "rrd", "print", "-v", str(path)], capture_output=True, text=True).stdout
        assert "SeriesLines" in printed, f"{path.name} has no styling of its own"
        angles += scalars(path)["/tracking/yaw_angle"]
    assert angles == [float(k) for k in range(steps)]
