"""Hou's compact-form dynamic-linearisation MFAC (CFDL-MFAC), the standard algorithm.

PPD estimator:  phi(k) = phi(k-1) + eta du(k-1) (dy(k) - phi(k-1) du(k-1)) / (mu + du(k-1)^2)
reset:          phi(k) = phi(1) when |phi(k)| <= epsilon or sign(phi(k)) != sign(phi(1))
control law:    u(k) = u(k-1) + rho phi(k) (y*(k+1) - y(k)) / (lambda + phi(k)^2)
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator

from firmware_model.controller import Controller, ControllerConfig


class CFDLMFACConfig(ControllerConfig):
    eta: float = Field(default=0.5, gt=0.0, le=2.0, description="estimator step size, (0, 2]")
    mu: float = Field(default=1.0, gt=0.0, description="estimator regularisation")
    rho: float = Field(default=0.5, gt=0.0, le=1.0, description="control step size, (0, 1]")
    lam: float = Field(default=1.0, gt=0.0, description="lambda: control-increment penalty")
    reset_threshold: float = Field(default=1e-5, ge=0.0, description="epsilon of the reset rule")
    ppd_initial: float = Field(default=1.0, description="phi(1), must be non-zero")
    rate_bound: float | None = Field(default=None, gt=0.0, description="optional max |du| per step, deg")

    @model_validator(mode="after")
    def _ppd_initial_usable(self) -> CFDLMFACConfig:
        if abs(self.ppd_initial) <= self.reset_threshold:
            raise ValueError(
                f"ppd_initial ({self.ppd_initial}) must be non-zero and larger in magnitude than"
                f" reset_threshold ({self.reset_threshold})"
            )
        return self


class CFDLMFAC(Controller):
    type_name = "cfdl_mfac"
    config_class = CFDLMFACConfig
    config: CFDLMFACConfig

    def _reset_state(self) -> None:
        self._phi = self.config.ppd_initial
        self._y_prev = math.nan
        self._du_prev = 0.0

    def _step(self, y: float, y_star: float, angle: float, rate: float, ref: float, ref_rate: float) -> float:
        c = self.config
        reset = False
        if self._k > 0:
            du = self._du_prev
            dy = y - self._y_prev
            self._phi += c.eta * du * (dy - self._phi * du) / (c.mu + du * du)
            if abs(self._phi) <= c.reset_threshold or (self._phi > 0) != (c.ppd_initial > 0):
                self._phi = c.ppd_initial
                reset = True
        self._y_prev = y
        phi = self._phi
        du_cmd = c.rho * phi * (y_star - y) / (c.lam + phi * phi)
        limited = c.rate_bound is not None and abs(du_cmd) > c.rate_bound
        if limited:
            assert c.rate_bound is not None
            du_cmd = math.copysign(c.rate_bound, du_cmd)
        self._internals.update(ppd=phi, rate_limited=limited, ppd_reset=reset)
        return self._u + du_cmd

    def _after_limits(self, u: float) -> None:
        self._du_prev = u - self._u
