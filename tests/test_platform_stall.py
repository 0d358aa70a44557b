"""A platform emulator stopped for longer than the controller's hold: the host's doing, not the controller's.

The process is stopped (SIGSTOP) for 80 ms mid-run, as a descheduled vCPU stops it: its
frames stop, the controller's failsafe latches past its 30 ms hold, as it must, and the
tracking after it is the failsafe's. The sentinel, still running, sees no stall of its
own; the platform's own loop, woken 70-80 ms late, says where the time went. So the run
is inconclusive, not failed, and says why.
"""

from __future__ import annotations

import json
import os
import signal
import time

import pytest
from helpers import node_pid, short_scenario, start, timer_binding, wait_for_frame

from hilrig.protocol import Codec
from hilrig.protocol.binding import load_binding

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

STOPPED_S = 0.08  # past the 30 ms hold (guard.hold_s): the failsafe latches
HOLD_S = 0.03


def test_a_stopped_platform_latches_the_failsafe_and_the_run_is_inconclusive_not_failed(tmp_path, udp_bus):
    sc = short_scenario(tmp_path, timing={"deadline_s": 0.004, "max_deadline_misses": 12})
    out = tmp_path / "run"
    binding = timer_binding(tmp_path)
    run = start(
        [
            "run",
            str(sc),
            "--mode",
            "realtime",
            "--bus",
            str(udp_bus),
            "--out",
            str(out),
            "--duration",
            "12",
            "--binding",
            str(binding),
            "--no-monitor",
            "--quiet",
        ]
    )
    # The controller commands only once armed: 100 of its ServoCmd frames is 1 s into the run.
    # (Counted in the platform's frames, which stream from its start-up, the stop once came
    # before the run began, on a host slow to start the other nodes, and nothing latched.)
    codec = Codec(binding=load_binding(binding))
    wait_for_frame(udp_bus, "ServoCmd", count=100, codec=codec, peers={"hilrig run": run})
    pid = node_pid("plant", out)
    os.kill(pid, signal.SIGSTOP)
    time.sleep(STOPPED_S)  # the stall itself, not a wait for something
    os.kill(pid, signal.SIGCONT)
    stdout, stderr = run.communicate(timeout=120)
    m = json.loads((out / "metrics.json").read_text())
    assert "Traceback" not in stderr, stderr
    latches = [g for g in m["controller_node"]["guard"] if g["state"] == "latched"]
    assert len(latches) == 1, m["controller_node"]["guard"]
    # The silence it names is the inputs', past the hold: not the few ms since some frame.
    assert latches[0]["silence_ms"] > HOLD_S * 1000, latches[0]
    # The platform says it woke late by most of the time it was stopped.
    assert max(w["late_s"] for w in m["plant"]["late_wakes"]) > STOPPED_S - 0.02, m["plant"]["late_wakes"]
    checks = {c["name"]: c for c in m["checks"]}
    assert checks["tracking"]["verdict"] == "inconclusive", checks["tracking"]
    assert "that the host's stalls explain" in checks["tracking"]["detail"]
    assert m["verdict"] == "inconclusive" and run.returncode == 5, (m["verdict_reasons"], stdout[-2000:])
    assert any("failsafe latched at" in e for e in m["events"]), m["events"]
