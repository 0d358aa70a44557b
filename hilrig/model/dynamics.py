"""The helicopter-on-arm yaw platform, equation (24) of the paper.

    phi_dot = r
    r_dot   = k1 r + k2 phi + k3 th + k4 th^2 + k5 Omega th + d(t)

phi in deg, r in deg/s, th (tail-rotor pitch, the servo position) in deg. Integrated with
fixed-step RK4 in plain floats, which is what a real-time loop can afford; a test
compares it with scipy's solve_ivp at tight tolerance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pydantic import Field

from firmware_model.config import StrictModel


class PlantConfig(StrictModel):
    k1: float = -1.38
    k2: float = -3.33
    k3: float = 63.09
    k4: float = 11.65
    k5: float = -0.14
    omega: float = Field(default=1200.0, description="main-rotor speed Omega of (24)")
    phi0: float = Field(default=5.0, description="initial yaw angle, deg")
    r0: float = Field(default=0.0, description="initial yaw rate, deg/s")
    substeps: int = Field(default=2, ge=1, le=1000, description="RK4 steps per control sample")


@dataclass(frozen=True, slots=True)
class PlantState:
    phi: float
    r: float


class YawPlant:
    """State and fixed-step integration of (24). The input is held over each call."""

    def __init__(self, cfg: PlantConfig, disturbance: Callable[[float], float]) -> None:
        self.cfg = cfg
        self._d = disturbance
        self._lin = cfg.k3 + cfg.k5 * cfg.omega
        self.reset()

    def set_disturbance(self, disturbance: Callable[[float], float]) -> None:
        self._d = disturbance

    def reset(self) -> None:
        self.phi = self.cfg.phi0
        self.r = self.cfg.r0
        self.t = 0.0

    @property
    def state(self) -> PlantState:
        return PlantState(self.phi, self.r)

    def input_gain(self, th: float) -> float:
        """d(r_dot)/d(th) at th: the sign flips at th = -(k3 + k5 Omega) / (2 k4)."""
        return self._lin + 2.0 * self.cfg.k4 * th

    def accel(self, t: float, phi: float, r: float, th: float) -> float:
        c = self.cfg
        return c.k1 * r + c.k2 * phi + (self._lin + c.k4 * th) * th + self._d(t)

    def advance(self, dt: float, th: float, substeps: int | None = None) -> None:
        """Integrate over *dt* seconds with the input *th* held, by RK4."""
        n = substeps or self.cfg.substeps
        h = dt / n
        c = self.cfg
        k1, k2 = c.k1, c.k2
        u_term = (self._lin + c.k4 * th) * th
        d = self._d
        phi, r, t = self.phi, self.r, self.t
        for i in range(n):
            t0 = t + i * h
            dm = d(t0 + 0.5 * h)
            a1 = k1 * r + k2 * phi + u_term + d(t0)
            p2, r2 = phi + 0.5 * h * r, r + 0.5 * h * a1
            a2 = k1 * r2 + k2 * p2 + u_term + dm
            p3, r3 = phi + 0.5 * h * r2, r + 0.5 * h * a2
            a3 = k1 * r3 + k2 * p3 + u_term + dm
            p4, r4 = phi + h * r3, r + h * a3
            a4 = k1 * r4 + k2 * p4 + u_term + d(t0 + h)
            phi += h / 6.0 * (r + 2.0 * r2 + 2.0 * r3 + r4)
            r += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.phi, self.r = phi, r
        self.t = t + dt
