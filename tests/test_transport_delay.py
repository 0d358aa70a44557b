"""A configured transport delay acts on the physics in lockstep exactly as offline: deterministically."""

import json

import numpy as np
from helpers import run_rig, short_scenario

from hilrig.observe.trace import Trace
from hilrig.offline.simulation import simulate
from hilrig.scenario import build_controller, load_scenario

ANGLE_LSB = 0.001  # YawAngle resolution in the DBC
DELAY_S = 0.004  # 40 % of the 10 ms period


def test_lockstep_with_a_transport_delay_equals_offline_with_the_same_delay(tmp_path, udp_bus):
    sc_path = short_scenario(
        tmp_path, timing={"transport_delay_s": DELAY_S}, acceptance={"max_rmse_after_10s_deg": None}
    )
    r = run_rig(sc_path, "lockstep", udp_bus, tmp_path / "run", "--duration", "8", "--no-monitor")
    assert r.returncode == 0, r.stdout + r.stderr
    rig = Trace.read_csv(tmp_path / "run" / "trace.csv")
    sc = load_scenario(sc_path)
    sc = sc.model_copy(update={"duration": 8.0})
    delayed = simulate(sc, build_controller(sc))
    prompt = simulate(
        sc.model_copy(update={"timing": sc.timing.model_copy(update={"transport_delay_s": 0.0})}), build_controller(sc)
    )
    assert len(rig) == len(delayed) == 800
    # The same delay gives the same run, to within the frames' quantisation...
    assert np.max(np.abs(rig["true_angle"] - delayed["true_angle"])) < ANGLE_LSB
    # ...and the delay is not nothing: 4 ms of a 10 ms period moves the trajectory measurably.
    assert np.max(np.abs(delayed["true_angle"] - prompt["true_angle"])) > 10 * ANGLE_LSB
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["timing"]["cycles"] == 800
