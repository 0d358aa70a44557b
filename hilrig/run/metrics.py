"""Tracking metrics from a trace."""

from __future__ import annotations

from typing import Any

import numpy as np

from hilrig.observe.trace import Trace

#: The 'after' window skips the start-up transient, as the paper's figures do.
AFTER_S = 10.0


def tracking_metrics(trace: Trace) -> dict[str, Any]:
    """RMS and peak yaw error (true angle - phi_d), over the run and after 10 s.

    On an outside platform the truth is unknown (NaN): the error is then the encoder's.
    """
    t = trace["t"]
    truth = trace["true_angle"]
    source = "truth" if len(truth) == 0 or np.isfinite(truth).any() else "sensor"
    err = (truth if source == "truth" else trace["angle"]) - trace["ref_angle"]
    after = t > AFTER_S
    finite = bool(np.all(np.isfinite(err)))

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")

    du = np.diff(trace["command"])
    return {
        "rmse_deg": rms(err),
        "rmse_after_10s_deg": rms(err[after]),
        "max_abs_error_after_10s_deg": float(np.max(np.abs(err[after]))) if after.any() else float("nan"),
        "finite": finite,
        "error_source": source,
        "samples": len(t),
        "command_rms_increment_deg": rms(du),
        "saturated_fraction": float(np.mean(trace["saturated"] > 0)),
        "rate_limited_fraction": float(np.mean(trace["rate_limited"] > 0)),
    }
