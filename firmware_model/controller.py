"""The controller base class: shared policy around a small per-algorithm hook.

As in python-can's ``BusABC.recv`` / ``_recv_internal``, the public :meth:`Controller.step`
does the policy every algorithm shares: rejecting non-finite samples, mapping sensors
to the controlled output, clamping to the output limits and recording the internal
terms. Subclasses implement :meth:`Controller._step` only.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

from pydantic import Field, model_validator

from firmware_model.config import StrictModel
from firmware_model.output import OutputConfig, OutputMap

NAN = float("nan")

#: Internal terms every controller reports, so telemetry has one fixed layout.
#: Terms that do not apply to an algorithm are NaN (floats) or False (flags).
INTERNAL_KEYS: tuple[str, ...] = (
    "y",  # controlled output at step k
    "y_star",  # its reference at step k+1
    "u",  # command after all limits
    "ppd",  # pseudo-partial-derivative estimate
    "dd_hat",  # disturbance-increment estimate
    "observer_error",  # e_o(k) = y(k) - yhat(k)
    "filtered_error",  # F(z) e_o(k), enhanced law only
    "rate_limited",  # |du| was cut to the rate bound
    "saturated",  # u was cut to the output limits
    "ppd_reset",  # the PPD estimate was reset this step
    "input_fault",  # the sample was not finite and was ignored
)


class ControllerConfig(StrictModel):
    """Keys every controller has."""

    type: str
    sample_time: float = Field(default=0.01, gt=0.0, le=10.0, description="period in seconds")
    trim: float = Field(default=0.0, description="initial servo command, deg")
    output_limits: tuple[float, float] = Field(default=(-30.0, 30.0), description="servo command range, deg")
    output: OutputConfig = OutputConfig()

    @model_validator(mode="after")
    def _limits_ordered(self) -> ControllerConfig:
        lo, hi = self.output_limits
        if not lo < hi:
            raise ValueError(f"output_limits must be [low, high] with low < high, got [{lo}, {hi}]")
        if not lo <= self.trim <= hi:
            raise ValueError(f"trim {self.trim} must lie inside output_limits [{lo}, {hi}]")
        return self


class Controller(ABC):
    """A fixed-step controller: one :meth:`step` per sample, no I/O and no clock."""

    #: Registry name, used as ``type:`` in YAML.
    type_name: ClassVar[str]
    config_class: ClassVar[type[ControllerConfig]]

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        self._lo, self._hi = config.output_limits
        self._output = OutputMap(config.output)
        self._internals: dict[str, Any] = {}
        self.reset()

    @property
    def sample_time(self) -> float:
        """The period in seconds the algorithm was tuned for."""
        return self.config.sample_time

    @property
    def internals(self) -> Mapping[str, Any]:
        """The internal terms of the last step (read-only view)."""
        return MappingProxyType(self._internals)

    @property
    def command(self) -> float:
        """The last command returned (the trim before the first step)."""
        return self._u

    def reset(self) -> None:
        """Restore the state the controller had when it was built."""
        self._u = self.config.trim
        self._k = 0
        self._internals = dict.fromkeys(INTERNAL_KEYS, NAN)
        self._internals.update(rate_limited=False, saturated=False, ppd_reset=False, input_fault=False, u=self._u)
        self._reset_state()

    def step(self, angle_deg: float, rate_deg_s: float, ref_deg: float, ref_rate_deg_s: float) -> float:
        """Take the sample at step k and the reference for step k+1; return the servo command, deg."""
        if not all(map(math.isfinite, (angle_deg, rate_deg_s, ref_deg, ref_rate_deg_s))):
            # A firmware loop never feeds NaN into its state: hold the last command.
            self._internals["input_fault"] = True
            return self._u
        y = self._output(angle_deg, rate_deg_s)
        y_star = self._output(ref_deg, ref_rate_deg_s)
        terms = self._internals
        terms.update(rate_limited=False, saturated=False, ppd_reset=False, input_fault=False)
        raw = self._step(y, y_star, angle_deg, rate_deg_s, ref_deg, ref_rate_deg_s)
        u = raw
        if u > self._hi:
            u = self._hi
        elif u < self._lo:
            u = self._lo
        if not math.isfinite(u):
            u = self._u
        terms["saturated"] = u != raw
        terms["y"] = y
        terms["y_star"] = y_star
        terms["u"] = u
        self._after_limits(u)
        self._u = u
        self._k += 1
        return u

    @abstractmethod
    def _reset_state(self) -> None:
        """Reset the algorithm's own state."""

    @abstractmethod
    def _step(self, y: float, y_star: float, angle: float, rate: float, ref: float, ref_rate: float) -> float:
        """Compute the unclamped command for this sample; record internal terms."""

    def _after_limits(self, u: float) -> None:  # noqa: B027 - optional hook
        """See the command actually applied (after the output limits)."""

    @classmethod
    def from_config(cls, config: ControllerConfig) -> Controller:
        return cls(config)
