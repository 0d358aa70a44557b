#!/usr/bin/env python3
"""What command latency does to the controller: the paper scenario offline, with the command
landing later and later in the period (`timing.transport_delay_s`), as the rig's physics now
model it (the servo holds the old command until the new one lands).

    .venv/bin/python tools/latency_effect.py
Prints a table and writes docs/generated/latency_effect.json.
"""

from __future__ import annotations

import json

from hilrig.observe.metrics import tracking_metrics
from hilrig.offline.simulation import simulate
from hilrig.paths import PROJECT_DIR
from hilrig.scenario import build_controller, load_scenario

DELAYS_S = (0.0, 0.0003, 0.001, 0.002, 0.005, 0.008)


def main() -> None:
    base = load_scenario("paper_fig4")
    rows = []
    print("delay     share of period   RMS after 10 s   max after 10 s")
    for d in DELAYS_S:
        sc = base.model_copy(update={"timing": base.timing.model_copy(update={"transport_delay_s": d})})
        m = tracking_metrics(simulate(sc, build_controller(sc)))
        rows.append(
            {
                "delay_s": d,
                "rmse_after_10s_deg": m["rmse_after_10s_deg"],
                "max_after_10s_deg": m["max_abs_error_after_10s_deg"],
            }
        )
        print(
            f"{d * 1000:5.1f} ms  {d / sc.sample_time:8.0%}          {m['rmse_after_10s_deg']:.4f} deg       {m['max_abs_error_after_10s_deg']:.4f} deg"
        )
    out = PROJECT_DIR / "docs" / "generated" / "latency_effect.json"
    out.write_text(
        json.dumps({"scenario": base.name, "sample_time_s": base.sample_time, "rows": rows}, indent=2) + "\n"
    )


if __name__ == "__main__":
    main()
