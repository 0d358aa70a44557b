"""A dry run, and the maximum run time: what keeps a real rig from being moved by surprise.

A dry run listens to the real sensors, computes every command, and sends none.

Against the emulator, which streams on with its servo in failsafe when no command comes,
a dry run works end to end: the frame log holds no ServoCommand at all, the commands it
would have sent are there as DryRunCommand (an ID no servo reads), and the conductor
times them as it times real ones.
"""

import json
import math
from collections import Counter

import numpy as np
import pytest
from helpers import arming_log, run_rig, short_scenario

from hilrig.observe.frame_log import read_frame_log
from hilrig.observe.trace import Trace
from hilrig.protocol.vocabulary import MessageId
from hilrig.scenario import load_scenario

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

CYCLES = 200  # 2 s at 100 Hz


def test_a_dry_run_sends_no_command_and_logs_each_it_would_have_sent(tmp_path, udp_bus):
    # The deadline is not what this test is about (tests/test_rig_realtime.py judges it): no
    # limit, so that a loaded machine's late answers do not fail a test of what is sent.
    sc = short_scenario(tmp_path, timing={"deadline_s": 0.004, "max_deadline_misses": 10**6})
    out = tmp_path / "run"
    r = run_rig(sc, "realtime", udp_bus, out, "--duration", "2", "--dry-run", timeout=120)
    m = json.loads((out / "metrics.json").read_text())
    assert m["dry_run"] is True
    assert (r.returncode, m["verdict"]) in ((0, "pass"), (5, "inconclusive")), r.stdout + r.stderr
    ids = Counter(f.arbitration_id for f in read_frame_log(out / "frames.log"))
    assert ids[MessageId.ServoCommand] == 0, "a dry run puts no command on the bus"
    # One for each step, but for those a controller behind superseded (it sends none for them).
    assert ids[MessageId.DryRunCommand] + m["controller_node"]["superseded"] >= CYCLES, ids
    assert m["controller_node"]["sent"].get("ServoCommand", 0) == 0
    # The platform's servo never left failsafe: no command ever reached it. Its watchdog,
    # never fed, latched once, within its own time of the run's start, and from that step on
    # every step of the run is at failsafe. Judged on the run's steps, not on the emulator's
    # count of its own (which a stalled host's skipped ticks shorten: 198 of 200 in a CI run
    # where the run started at once on the platform's first frames).
    plant = m["plant"]
    assert "ServoCommand" not in plant["frames"]["by_name"], plant["frames"]
    latch = plant["first_watchdog_latch"]
    scenario = load_scenario(sc)
    grace = math.ceil(scenario.timing.watchdog_s / scenario.sample_time) + 1  # the watchdog's time, in steps
    assert plant["watchdog_latches"] == 1 and latch is not None and latch["step"] <= grace, plant
    failsafe = Trace.read_csv(out / "trace.csv").columns["failsafe"]
    after = failsafe[latch["step"] :]
    assert len(failsafe) == CYCLES and np.all(after[~np.isnan(after)] == 1), np.flatnonzero(after != 1)
    # The conductor timed the would-be commands as answers: no controller lost, every step judged.
    seen = m["conductor"]["responses"]
    assert seen["judged"] + seen["sensor_late"] == CYCLES and m["conductor"]["outcome"] == "completed"
    tracking = {c["name"]: c for c in m["checks"]}["tracking"]
    assert tracking["verdict"] == "not_applicable" and "dry run" in tracking["detail"]


def test_a_dry_run_in_lockstep_is_refused_with_the_reason(tmp_path, udp_bus):
    r = run_rig(short_scenario(tmp_path), "lockstep", udp_bus, tmp_path / "run", "--dry-run")
    assert r.returncode == 2, r.stdout + r.stderr
    assert "--dry-run needs --mode realtime" in r.stderr and "Traceback" not in r.stderr


def test_the_controller_disarms_itself_at_the_maximum_run_time_and_the_platform_goes_to_failsafe(tmp_path, udp_bus):
    # Armed at most 1 s: then its commands stop, the platform's watchdog latches its failsafe,
    # and the conductor reports the silent controller, as it would a dead one.
    sc = short_scenario(tmp_path, timing={"max_armed_s": 1.0, "max_deadline_misses": 10**6})
    out = tmp_path / "run"
    r = run_rig(sc, "realtime", udp_bus, out, "--duration", "4", timeout=120)
    m = json.loads((out / "metrics.json").read_text())
    assert r.returncode == 1 and m["conductor"]["outcome"] == "controller_lost", r.stdout + r.stderr
    arming = arming_log(m["controller_node"])
    assert ("disarmed", "max run time (1 s armed)") in arming, arming
    # The verdict says the controller stopped on its own, not just that it went silent.
    completed = {c["name"]: c for c in m["checks"]}["run_completed"]
    assert "it had disarmed itself" in completed["detail"], completed
    # About 1 s of the 4 s run was commanded (ARM comes 0.1 s before the run's step 0).
    assert 70 <= m["timing"]["cycles"] <= 130, m["timing"]["cycles"]
    assert m["plant"]["watchdog_latches"] >= 1
