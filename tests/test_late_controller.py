"""A controller that answers every sensor frame, but late, is late, not lost.

Real processes on a real udp_loopback bus: the emulator and `hilrig conductor` as `hilrig`
processes, and in this test process an outside controller ECU, played on a python-can bus
through the real codec, that answers each sensor frame with the command of the one before
it. A slow ECU, or one the host starves of CPU, does this: at 1 kHz here the controller
answered each frame 4 to 66 ms late, and the conductor declared it lost after 251 frames
it called unanswered, while every one of them was answered.
"""

from __future__ import annotations

import json
import subprocess

import pytest
from helpers import LateController, hilrig_argv, run_hilrig, short_scenario, udp_bus_config

from hilrig.errors import EXIT_PEER_LOST

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

PERIODS = 5  # timing.peer_timeout_periods: a frame behind, it takes 4 more periods' delay to reach it
STEPS = 200


def test_a_controller_answering_every_frame_a_period_late_is_not_lost(tmp_path):
    sc = short_scenario(
        tmp_path,
        duration=STEPS * 0.01,
        timing={"peer_timeout_periods": PERIODS},
        acceptance={"max_rmse_after_10s_deg": None},
    )
    bus = udp_bus_config(tmp_path)
    ecu = LateController(bus, behind=1)
    ecu.start()
    plant = subprocess.Popen(
        hilrig_argv("plant", str(sc), "--mode", "realtime", "--bus", str(bus), "--out", str(tmp_path / "plant")),
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert plant.stdout is not None and plant.stdout.readline().startswith("READY")
        r = run_hilrig(
            "conductor", str(sc), "--mode", "realtime", "--bus", str(bus), "--out", str(tmp_path / "cond"), timeout=120
        )
    finally:
        plant.terminate()
        plant.wait(timeout=30)
        ecu.close()
    cond = json.loads((tmp_path / "cond" / "conductor.json").read_text())
    # Each command answers the frame before the last: late every period, never silent. Under
    # the old rule the count grew by one a frame, and the controller was lost at the 5th.
    assert r.returncode != EXIT_PEER_LOST and cond["outcome"] == "completed", r.stdout + r.stderr
    assert cond["steps"] == STEPS and ecu.answered >= STEPS, (cond["steps"], ecu.answered)
    assert 1 <= cond["max_unanswered"] < PERIODS, cond["max_unanswered"]
    # Its lateness is still judged: the answers are deadline misses, and the run is not a pass.
    assert r.returncode != 0 and cond["verdict"] != "pass", r.stdout
