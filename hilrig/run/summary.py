"""Short text summaries printed at the end of a run."""

from __future__ import annotations

from typing import Any


def print_tracking(tr: dict[str, Any]) -> None:
    print(f"  yaw RMS error            {tr['rmse_deg']:10.4f} deg")
    print(f"  yaw RMS error after 10 s {tr['rmse_after_10s_deg']:10.4f} deg")
    print(f"  max |error| after 10 s   {tr['max_abs_error_after_10s_deg']:10.4f} deg")
