"""Tune the comparison PID on the paper's scenario and print the gains.

Nelder-Mead on (kp, ki, kd), minimising the RMS yaw error after 10 s. Its result is
what configs/controllers/pid.yaml holds, so the PID in the comparison is a tuned one.
    .venv/bin/python tools/tune_pid.py
"""

from __future__ import annotations

import math

from scipy.optimize import minimize

from hilrig.offline.experiments import controller_dict, run_case


def main() -> None:
    base = controller_dict("pid")

    def cost(x: list[float]) -> float:
        kp, ki, kd = (float(v) for v in x)
        m = run_case({**base, "kp": kp, "ki": ki, "kd": kd})
        e = m["rmse_after_10s_deg"]
        return e if math.isfinite(e) else 1e6

    x0 = [base["kp"], base["ki"], base["kd"]]
    res = minimize(cost, x0, method="Nelder-Mead", options={"maxfev": 200, "xatol": 1e-3, "fatol": 1e-5})
    kp, ki, kd = res.x
    print(f"kp: {kp:.4g}\nki: {ki:.4g}\nkd: {kd:.4g}\n# rmse_after_10s_deg = {res.fun:.4f}")


if __name__ == "__main__":
    main()
