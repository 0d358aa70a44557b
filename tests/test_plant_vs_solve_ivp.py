"""The fixed-step plant integrator against scipy's adaptive solve_ivp at tight tolerance."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hilrig.model.disturbance import Paper25, build_disturbance
from hilrig.model.dynamics import PlantConfig, YawPlant


def reference_solution(cfg, d, inputs, dt):
    """solve_ivp over each held-input interval, restarted at every input change."""
    lin = cfg.k3 + cfg.k5 * cfg.omega
    y = np.array([cfg.phi0, cfg.r0])
    out = [y.copy()]
    for k, th in enumerate(inputs):

        def f(t, s, th=th):
            return [s[1], cfg.k1 * s[1] + cfg.k2 * s[0] + (lin + cfg.k4 * th) * th + d(t)]

        sol = solve_ivp(f, (k * dt, (k + 1) * dt), y, method="DOP853", rtol=1e-12, atol=1e-12)
        y = sol.y[:, -1]
        out.append(y.copy())
    return np.array(out)


@pytest.mark.parametrize("substeps", [2, 10])
def test_rk4_matches_solve_ivp_with_the_paper_disturbance(substeps):
    cfg = PlantConfig(substeps=substeps)
    # Switched on before t = 0 so the right-hand side is smooth: at a switch-on step no
    # fixed-step method keeps its order, and that is not what this test is about.
    d = build_disturbance([Paper25(type="paper_eq25", t_on=-1.0)])
    dt = 0.01
    rng = np.random.default_rng(3)
    inputs = 9.16 + 0.3 * rng.standard_normal(300)  # 3 s of a jittery command around trim
    plant = YawPlant(cfg, d)
    states = [(plant.phi, plant.r)]
    for th in inputs:
        plant.advance(dt, float(th))
        states.append((plant.phi, plant.r))
    ref = reference_solution(cfg, d, inputs, dt)
    err = np.max(np.abs(np.array(states) - ref))
    # RK4's global error is O(h^4): at h = 5 ms it is ~1e-7 deg here, at 1 ms ~1e-10.
    assert err < (2e-6 if substeps == 2 else 1e-8)
    assert plant.t == pytest.approx(3.0)


def test_two_trims_and_the_input_gain_sign_flip():
    cfg = PlantConfig()
    plant = YawPlant(cfg, build_disturbance([]))
    lin = cfg.k3 + cfg.k5 * cfg.omega
    # At phi = 5 the equilibrium k2 phi + lin th + k4 th^2 = 0 has two roots.
    roots = np.roots([cfg.k4, lin, cfg.k2 * 5.0])
    assert sorted(roots) == pytest.approx([-0.1566, 9.1618], abs=1e-3)
    assert plant.input_gain(0.0) == pytest.approx(-104.91)
    assert plant.input_gain(4.5) < 0 < plant.input_gain(4.51)
    for th in roots:
        plant.reset()
        plant.advance(1.0, float(th))
        assert plant.phi == pytest.approx(5.0, abs=1e-9)
