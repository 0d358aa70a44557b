"""Observer-based MFAC: the baseline of ref. [17] and the paper's enhanced law.

Both share the adaptive observer (11) and the estimator (13)-(14), written for the
CFDL data model (10): dy(k+1) = du(k) v(k) + dd(k), theta = [v, dd], Phi = [du, 1].

Step k, with y(k) just measured:

1. e_o(k) = y(k) - yhat(k).
2. Estimator (13)-(14), using Phi(k-1) and e_o(k-1):
   theta(k) = theta(k-1) + Phi(k-1) Gamma (e_o(k) - F e_o(k-1)),
   Gamma = g / (||Phi(k-1)||^2 + mu), with g = 2 in the paper.
3. PPD reset: |v(k)| <= epsilon puts v back to its initial value.
4. Control law, (16) for the baseline and (23) for the enhanced law:
   du = v (y*(k+1) - yhat(k) - K e_o(k) - dd(k) [- F(z) e_o(k)]) / (v^2 + alpha),
   then |du| <= delta.
5. Observer (11), with the increment actually applied after the output limits:
   yhat(k+1) = yhat(k) + du(k) v(k) + dd(k) + K e_o(k).
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator

from firmware_model.controller import Controller, ControllerConfig


class ObserverMFACConfig(ControllerConfig):
    observer_gain: float = Field(default=0.9, gt=0.0, lt=2.0, description="K of (11); F = 1 - K must lie in (-1, 1)")
    mu: float = Field(default=0.1, gt=0.0, description="mu of (14)")
    estimator_gain: float = Field(default=2.0, gt=0.0, le=2.0, description="the 2 of (14)")
    alpha: float = Field(default=0.01, gt=0.0, description="alpha of (16)/(23)")
    rate_bound: float = Field(default=0.2, gt=0.0, description="delta of (16)/(23): max |du| per step, deg")
    reset_threshold: float = Field(default=1e-10, ge=0.0, description="PPD reset when |v| <= this")
    ppd_initial: float = Field(default=10.0, description="v(1), must be non-zero")
    dd_initial: float = Field(default=0.0, description="initial disturbance-increment estimate")

    @model_validator(mode="after")
    def _ppd_initial_usable(self) -> ObserverMFACConfig:
        if abs(self.ppd_initial) <= self.reset_threshold:
            raise ValueError(
                f"ppd_initial ({self.ppd_initial}) must be non-zero and larger in magnitude than"
                f" reset_threshold ({self.reset_threshold})"
            )
        return self


class EnhancedMFACConfig(ObserverMFACConfig):
    zeta: float = Field(default=0.75, ge=0.0, lt=1.0, description="pole of the filter (22), in [0, 1)")


class BaselineMFAC(Controller):
    """Adaptive-observer MFAC with control law (16), ref. [17]."""

    type_name = "baseline_mfac"
    config_class = ObserverMFACConfig
    config: ObserverMFACConfig

    def _reset_state(self) -> None:
        c = self.config
        self._K = c.observer_gain
        self._F = 1.0 - c.observer_gain
        self._v = c.ppd_initial
        self._dd = c.dd_initial
        self._yhat = math.nan  # set from the first sample, so e_o(0) = 0
        self._eo_prev = 0.0
        self._du_prev = 0.0
        self._filtered = 0.0

    def _compensation(self, e_o: float) -> float:
        """The extra term subtracted in the control law; none for (16)."""
        return 0.0

    def _step(self, y: float, y_star: float, angle: float, rate: float, ref: float, ref_rate: float) -> float:
        c = self.config
        terms = self._internals
        if self._k == 0:
            self._yhat = y
        e_o = y - self._yhat
        if self._k > 0:
            du = self._du_prev
            gain = c.estimator_gain / (du * du + 1.0 + c.mu)
            innovation = e_o - self._F * self._eo_prev
            self._v += du * gain * innovation
            self._dd += gain * innovation
        reset = abs(self._v) <= c.reset_threshold
        if reset:
            self._v = c.ppd_initial
        comp = self._compensation(e_o)
        v = self._v
        du_cmd = v * (y_star - self._yhat - self._K * e_o - self._dd - comp) / (v * v + c.alpha)
        limited = abs(du_cmd) > c.rate_bound
        if limited:
            du_cmd = math.copysign(c.rate_bound, du_cmd)
        self._eo_prev = e_o
        terms.update(
            ppd=v, dd_hat=self._dd, observer_error=e_o, filtered_error=comp, rate_limited=limited, ppd_reset=reset
        )
        return self._u + du_cmd

    def _after_limits(self, u: float) -> None:
        du = u - self._u
        self._du_prev = du
        self._yhat = self._yhat + du * self._v + self._dd + self._K * self._eo_prev


class EnhancedMFAC(BaselineMFAC):
    """The paper's enhanced law (23): (16) minus the low-pass filtered observer error (22)."""

    type_name = "enhanced_mfac"
    config_class = EnhancedMFACConfig
    config: EnhancedMFACConfig

    def _compensation(self, e_o: float) -> float:
        # F(z) = (1 - zeta) / (1 - zeta z^-1)  ->  f(k) = zeta f(k-1) + (1 - zeta) e_o(k)
        zeta = self.config.zeta
        self._filtered = zeta * self._filtered + (1.0 - zeta) * e_o
        return self._filtered
