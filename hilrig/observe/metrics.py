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


def tracking_error(trace: Trace) -> tuple[np.ndarray, str]:
    """The yaw error (true angle - phi_d) and its source; on an outside platform the truth is unknown: the encoder's."""
    truth = trace["true_angle"]
    source = "truth" if len(truth) == 0 or np.isfinite(truth).any() else "sensor"
    return (truth if source == "truth" else trace["angle"]) - trace["ref_angle"], source


def rmse_after_10s_before(trace: Trace, end_s: float) -> tuple[float, float]:
    """The RMS error after 10 s and before *end_s*, and how many seconds of the run that is (NaN: none)."""
    t = trace["t"]
    err, _ = tracking_error(trace)
    window = (t > AFTER_S) & (t < end_s)
    return rms(err[window]), float(t[window][-1] - t[window][0]) if window.any() else 0.0


def tracking_metrics(trace: Trace) -> dict[str, Any]:
    """RMS and peak yaw error (tracking_error), over the run and after 10 s."""
    t = trace["t"]
    err, source = tracking_error(trace)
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
