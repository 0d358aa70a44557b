"""An emergency stop goes before every frame queued with it: a controller catching up commands nothing after it.

Real processes on a real udp_loopback bus. The controller is stopped (SIGSTOP) for 200 ms
just after it sent a command, so that none is in flight; sensor frames queue in its socket,
then an E-stop, then more. Resumed, it must act on the E-stop first: the frame log shows no
ServoCommand after the E-stop frame. Read it before any sensor frame queued with it, the
controller did; read in the order they came, it answered the first of them.
"""

from __future__ import annotations

import json
import os
import signal
import time

import pytest
import yaml
from helpers import node_pid, short_scenario, start

from hilrig.bus import BusConfig, open_bus
from hilrig.nodes.operator import send_emergency_stop
from hilrig.observe.frame_log import read_frame_log
from hilrig.protocol import Codec

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)


def test_a_controller_resumed_with_an_estop_queued_behind_sensor_frames_commands_nothing_after_it(tmp_path, udp_bus):
    sc = short_scenario(tmp_path, acceptance={"max_rmse_after_10s_deg": None}, timing={"max_deadline_misses": 10**6})
    out = tmp_path / "run"
    argv = ["run", str(sc), "--mode", "realtime", "--bus", str(udp_bus), "--out", str(out), "--duration", "3"]
    run = start([*argv, "--no-monitor", "--quiet"])
    codec = Codec()
    command_id = codec.frame_id("ServoCommand")
    cfg = BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))
    with open_bus(cfg) as bus:
        seen = 0
        while seen < 50:  # the run is under way
            msg = bus.recv(30.0)
            assert msg is not None and run.poll() is None, "the rig ended before it commanded"
            seen += msg.arbitration_id == command_id
        pid = node_pid("controller", out)
        while (msg := bus.recv(1.0)) is not None and msg.arbitration_id != command_id:
            pass  # a command has just gone: the next sensor frame is a period away
        os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(0.1)  # the stimulus: sensor frames queue in its socket
        estop_id = send_emergency_stop(cfg)
        time.sleep(0.1)  # and more after the E-stop
    finally:
        os.kill(pid, signal.SIGCONT)
    run.communicate(timeout=120)
    frames = list(read_frame_log(out / "frames.log"))
    first = next(i for i, m in enumerate(frames) if m.arbitration_id == estop_id)
    last = max(i for i, m in enumerate(frames[:first]) if m.arbitration_id == command_id)
    unanswered = [m for m in frames[last:first] if m.arbitration_id == codec.frame_id("Sensor")]
    after = [m for m in frames[first:] if m.arbitration_id == command_id]
    assert len(unanswered) >= 5, "sensor frames were queued, unanswered, before the E-stop"
    assert after == [], f"{len(after)} ServoCommand(s) after the E-stop"
    controller = json.loads((out / "controller.json").read_text())
    assert controller["outcome"] == "emergency_stop", controller["outcome"]
