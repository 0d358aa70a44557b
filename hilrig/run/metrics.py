"""Tracking metrics from a trace."""

from __future__ import annotations

from typing import Any

import numpy as np

from hilrig.observe.trace import Trace

#: The 'after' window skips the start-up transient, as the paper's figures do.
AFTER_S = 10.0


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def error_figures(t: np.ndarray, err: np.ndarray) -> dict[str, float]:
    """The tracking error's RMS over the run, and its RMS and peak after 10 s (NaN where no sample is)."""
    after = t > AFTER_S
    return {
        "rmse_deg": rms(err),
        "rmse_after_10s_deg": rms(err[after]),
        "max_abs_error_after_10s_deg": float(np.max(np.abs(err[after]))) if after.any() else float("nan"),
    }


def tracking_metrics(trace: Trace) -> dict[str, Any]:
    """RMS and peak yaw error (true angle - phi_d), over the run and after 10 s.

    On an outside platform the truth is unknown (NaN): the error is then the encoder's.
    """
    t = trace["t"]
    truth = trace["true_angle"]
    source = "truth" if len(truth) == 0 or np.isfinite(truth).any() else "sensor"
    err = (truth if source == "truth" else trace["angle"]) - trace["ref_angle"]
    finite = bool(np.all(np.isfinite(err)))
    du = np.diff(trace["command"])
    return {
        **error_figures(t, err),
        "finite": finite,
        "error_source": source,
        "samples": len(t),
        "command_rms_increment_deg": rms(du),
        "saturated_fraction": float(np.mean(trace["saturated"] > 0)),
        "rate_limited_fraction": float(np.mean(trace["rate_limited"] > 0)),
    }
