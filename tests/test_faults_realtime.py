"""The faults in real time, on a real bus between real processes: detected within their bound, as in lockstep.

The fault matrix (docs/faults.md) comes from lockstep runs, which are deterministic; here the
same detection and reaction rules meet a real clock and a host that stalls. The VM's vcan
group runs the same mix on SocketCAN (tests/vcan/test_vcan_rig.py).
"""

from __future__ import annotations

import json

from helpers import judge_realtime_faults, realtime_fault_mix, run_rig, short_scenario


def test_input_faults_in_real_time_are_held_or_latch_as_the_rule_says(tmp_path, udp_bus):
    dt, watchdog = 0.01, 0.03
    sc = short_scenario(
        tmp_path,
        acceptance={"max_rmse_after_10s_deg": None},
        timing={"watchdog_s": watchdog},
        faults=realtime_fault_mix(dt, watchdog),
    )
    r = run_rig(sc, "realtime", udp_bus, tmp_path / "run", "--duration", "8", "--no-monitor")
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert r.returncode in (0, 1, 5), r.stdout + r.stderr  # pass, fail (see judge_realtime_faults), inconclusive
    judge_realtime_faults(m)
    assert m["timing"]["cycles"] == 800
    by_kind = {(f["kind"], f["reaction"]) for f in m["faults"]}
    assert ("drop", "failsafe") in by_kind and ("reorder", "hold") in by_kind, m["faults"]
