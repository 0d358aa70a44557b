"""A sensor that falls silent is seen within its bound though frames keep coming on the IDs the controller hears.

Real processes on a real udp_loopback bus. The platform is stopped (SIGSTOP): its sensor
goes silent. Meanwhile this test floods the bus, at what a 1 Mbit/s CAN bus carries at
most, with Sensor frames whose CRC is wrong and LockstepSkip frames that name no sensor:
frames the controller listens to, and must not use or act on. Its input guard must still
latch the failsafe on the silence, within the hold and two periods, not when the flood
stops. (Faster than the machine's CPUs can read, a flood starves every node alike.)
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import pytest
import yaml
from helpers import node_pid, short_scenario, start, wait_for_frame

from hilrig.bus import BusConfig, open_bus
from hilrig.protocol import Codec
from hilrig.scenario import load_scenario

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

FLOOD_S = 0.4
#: 8-byte classic frames at 1 Mbit/s: 135 bits each at worst, about 7400 a second.
MAX_FRAMES_S = 7400


def test_a_silent_sensor_latches_the_failsafe_in_time_under_a_flood_of_bad_crc_frames_on_its_id(tmp_path, udp_bus):
    sc = short_scenario(
        tmp_path,
        acceptance={"max_rmse_after_10s_deg": None},
        timing={"max_deadline_misses": 10**6, "peer_timeout_periods": 1000, "peer_stall_s": 10.0},
    )
    out = tmp_path / "run"
    argv = ["run", str(sc), "--mode", "realtime", "--bus", str(udp_bus), "--out", str(out), "--duration", "3"]
    run = start([*argv, "--no-monitor", "--quiet"])
    wait_for_frame(udp_bus, "ServoCommand", peers={"hilrig run": run})
    codec = Codec()
    good = codec.encode("Sensor", {"Status": 0, "Step": 1, "YawAngle": 5.0, "YawRate": 0.0})
    bad = bytearray(good.data)
    bad[0] ^= 0xFF  # the CRC
    done = threading.Event()
    sent = [0]

    skip = codec.encode("LockstepSkip", {"Step": 1, "Skipped": 0x99})

    def flood() -> None:
        cfg = BusConfig.model_validate(yaml.safe_load(udp_bus.read_text()))
        with open_bus(cfg) as bus:
            msg = good.__class__(arbitration_id=good.arbitration_id, data=bytes(bad), is_extended_id=False)
            t0 = time.perf_counter()
            while not done.is_set():
                if time.perf_counter() < t0 + sent[0] / MAX_FRAMES_S:
                    # Paced at the bus's rate, in bursts of a millisecond's frames: a flood comes
                    # from another node, so this one sleeps rather than spin a CPU the nodes need.
                    time.sleep(0.001)
                    continue
                bus.send(msg if sent[0] % 2 else skip)
                sent[0] += 1

    plant = node_pid("plant", out)
    flooder = threading.Thread(target=flood)
    flooder.start()
    os.kill(plant, signal.SIGSTOP)
    try:
        time.sleep(FLOOD_S)  # the stimulus: the sensor silent, its ID flooded
    finally:
        done.set()
        flooder.join()
        os.kill(plant, signal.SIGCONT)
    run.communicate(timeout=120)
    ctl = json.loads((out / "controller.json").read_text())
    assert ctl["frames"]["crc_errors"] >= 100, (sent[0], ctl["frames"])
    latched = [g for g in ctl["guard"] if g["state"] == "latched" and g["cause"] == "missing"]
    assert latched, ctl["guard"]
    scenario = load_scenario(sc)
    # The hold, the half period after which a sample is given up on, and two periods more.
    bound_ms = (scenario.guard.hold_s + 2.5 * scenario.sample_time) * 1000
    assert latched[0]["silence_ms"] <= bound_ms, f"{latched[0]} past {bound_ms} ms; guard {ctl['guard'][:4]}"
