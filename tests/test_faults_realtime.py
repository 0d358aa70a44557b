"""The faults in real time, on a real bus between real processes: detected within their bound, as in lockstep.

The fault matrix (docs/faults.md) comes from lockstep runs, which are deterministic; here the
same detection and reaction rules meet a real clock and a host that stalls. The VM's vcan
group runs the same mix on SocketCAN (tests/vcan/test_vcan_rig.py).
"""

from __future__ import annotations

import json
import re
from collections import Counter

import cantools
import pytest
from helpers import RIG_DBC, arming_log, judge_realtime_faults, realtime_fault_mix, run_rig, short_scenario

from hilrig.observe.frame_log import read_frame_log

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

#: A run the host's stalls left inconclusive is run again, up to twice, before it is skipped.
RERUN = ("--rerun-inconclusive", "2")
#: These tests judge the faults; the deadline is judged, and must not fail, with 1 % of the
#: cycles allowed: with no evidence of the host's, the verdict puts a rare step whose send the
#: kernel held 1.4 ms on the controller (a CI run here: 1 of 500 cycles, at a 2 ms deadline).
DEADLINE_SHARE = 0.01


def test_input_faults_in_real_time_are_held_or_latch_as_the_rule_says(tmp_path, udp_bus):
    dt, watchdog = 0.01, 0.03
    sc = short_scenario(
        tmp_path,
        acceptance={"max_rmse_after_10s_deg": None},
        timing={"watchdog_s": watchdog, "max_deadline_misses": round(DEADLINE_SHARE * 800)},
        faults=realtime_fault_mix(dt, watchdog),
    )
    r = run_rig(sc, "realtime", udp_bus, tmp_path / "run", "--duration", "8", "--no-monitor", *RERUN)
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert r.returncode in (0, 1, 5), r.stdout + r.stderr  # pass, fail (see judge_realtime_faults), inconclusive
    judge_realtime_faults(m)
    assert m["timing"]["cycles"] == 800
    by_kind = {(f["kind"], f["reaction"]) for f in m["faults"]}
    assert ("drop", "failsafe") in by_kind and ("reorder", "hold") in by_kind, m["faults"]


def _rig_faults(tmp_path, faults: list[dict]):
    timing = {"watchdog_s": 0.03, "max_deadline_misses": round(DEADLINE_SHARE * 500)}
    return short_scenario(tmp_path, acceptance={"max_rmse_after_10s_deg": None}, timing=timing, faults=faults)


def test_a_rigs_gyro_in_its_own_message_is_faulted_by_its_name_and_the_rule_holds(tmp_path, udp_bus):
    # rig_example's gyro rides in YawRateMsg beside the angle's YawAngleMsg, at most 20 ms
    # old: three frames lost leave a step or two with no usable sample (held); eight, past
    # the 30 ms hold, latch the failsafe, and the arming log says so.
    hold = {"reaction": "hold", "within_periods": 3, "max_release_step_deg": 0.5}
    sc = _rig_faults(
        tmp_path,
        [
            {"kind": "drop", "target": "YawRateMsg", "start": 1.5, "duration": 0.03, "expect": hold},
            {
                "kind": "drop",
                "target": "YawRateMsg",
                "start": 3.0,
                "duration": 0.08,
                "expect": {"reaction": "failsafe"},
            },
        ],
    )
    out = tmp_path / "run"
    r = run_rig(sc, "realtime", udp_bus, out, "--duration", "5", "--binding", "rig_example", "--no-monitor", *RERUN)
    m = json.loads((out / "metrics.json").read_text())
    assert r.returncode in (0, 1, 5), r.stdout + r.stderr
    judge_realtime_faults(m)  # a run the host left unjudged is run again, then skipped with why
    assert [(f["target"], f["reaction"]) for f in m["faults"]] == [("YawRateMsg", "hold"), ("YawRateMsg", "failsafe")]
    # The gyro's frames, not the angle's, went missing: 3 + 8 of them, in the log as on the wire.
    seen = Counter(msg.arbitration_id for msg in read_frame_log(out / "frames.log"))
    rig = cantools.database.load_file(str(RIG_DBC))
    angle, rate = (rig.get_message_by_name(n).frame_id for n in ("YawAngleMsg", "YawRateMsg"))
    assert seen[angle] - seen[rate] == 3 + 8, (seen[angle], seen[rate])
    arming = arming_log(m["controller_node"])
    assert ("failsafe", "its input guard (missing samples past the hold)") in arming, arming


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (
            {"kind": "drop", "target": "Gyro"},
            "not a message of rig_example.yaml's sensors.*by its DBC name: YawRateMsg",
        ),
        ({"kind": "drop", "target": "YawAngleMsg"}, "YawAngleMsg is the frame of each step: write target: Sensor"),
        ({"kind": "counter_freeze", "target": "YawRateMsg"}, "YawRateMsg carries no counter to break"),
    ],
)
def test_a_fault_on_a_message_the_binding_lacks_is_refused_naming_it(tmp_path, udp_bus, fault, message):
    sc = _rig_faults(tmp_path, [{**fault, "start": 1.0, "duration": 0.02}])
    r = run_rig(sc, "realtime", udp_bus, tmp_path / "run", "--binding", "rig_example", "--no-monitor")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert re.search(rf"faults\[0\] \({fault['kind']}\) target '{fault['target']}': {message}", r.stderr), r.stderr
