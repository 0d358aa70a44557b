"""The measured output the model-free controllers work on.

The paper uses the yaw angle alone (y = phi). That output has relative degree two,
and a one-step-ahead law that inverts it excites the sampled zero near -1, so the loop
diverges at realistic sample rates (see docs/paper-reproduction.md). Adding the gyro
rate, y = phi + c r, makes the output relative degree one, the remedy also used in
published MFAC heading control.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from firmware_model.config import StrictModel


class OutputConfig(StrictModel):
    """Which combination of the sensors is the controlled output."""

    kind: Literal["angle", "angle_plus_rate"] = "angle"
    # Weight on the rate in seconds; used only by angle_plus_rate.
    c: float = Field(default=1.0, ge=0.0, le=100.0)


class OutputMap:
    """Maps (angle, rate) and (ref, ref_rate) onto y and y*."""

    __slots__ = ("_c",)

    def __init__(self, cfg: OutputConfig) -> None:
        self._c = cfg.c if cfg.kind == "angle_plus_rate" else 0.0

    def __call__(self, angle: float, rate: float) -> float:
        return angle + self._c * rate
