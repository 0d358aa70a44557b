"""First steps of the [17] baseline (16) and of Hou's CFDL-MFAC, worked by hand."""

import pytest

from firmware_model import load_controller


def test_baseline_law_16_first_steps():
    c = load_controller(
        {
            "type": "baseline_mfac",
            "observer_gain": 0.9,
            "mu": 0.1,
            "estimator_gain": 2.0,
            "alpha": 0.01,
            "rate_bound": 5.0,
            "ppd_initial": 2.0,
            "trim": 1.0,
        }
    )
    u0 = c.step(0.0, 0.0, 0.1, 0.0)
    du0 = 2.0 * (0.1 - 0.0) / (4.0 + 0.01)
    assert u0 == pytest.approx(1.0 + du0, abs=1e-12)
    yhat1 = 0.0 + du0 * 2.0
    u1 = c.step(0.05, 0.0, 0.2, 0.0)
    eo = 0.05 - yhat1
    g = 2.0 / (du0**2 + 1.1)
    v = 2.0 + du0 * g * eo
    dd = g * eo
    du1 = v * (0.2 - yhat1 - 0.9 * eo - dd) / (v**2 + 0.01)
    assert u1 == pytest.approx(1.0 + du0 + du1, abs=1e-12)
    assert c.internals["filtered_error"] == 0.0
    assert c.internals["ppd"] == pytest.approx(v, abs=1e-12)


def test_cfdl_mfac_first_steps_and_sign_reset():
    cfg = {
        "type": "cfdl_mfac",
        "eta": 1.0,
        "mu": 1.0,
        "rho": 0.5,
        "lam": 1.0,
        "ppd_initial": 2.0,
        "reset_threshold": 1e-5,
        "trim": 0.0,
    }
    c = load_controller(cfg)
    u0 = c.step(0.0, 0.0, 1.0, 0.0)
    du0 = 0.5 * 2.0 * (1.0 - 0.0) / (1.0 + 4.0)
    assert u0 == pytest.approx(du0, abs=1e-12)
    u1 = c.step(0.1, 0.0, 1.0, 0.0)
    phi1 = 2.0 + 1.0 * du0 * (0.1 - 2.0 * du0) / (1.0 + du0**2)
    assert c.internals["ppd"] == pytest.approx(phi1, abs=1e-12)
    assert u1 == pytest.approx(du0 + 0.5 * phi1 * (1.0 - 0.1) / (1.0 + phi1**2), abs=1e-12)
    assert c.internals["ppd_reset"] is False
    # A large fall in y after a rise in u drives phi negative: the sign rule resets it.
    c.step(-50.0, 0.0, 1.0, 0.0)
    assert c.internals["ppd_reset"] is True
    assert c.internals["ppd"] == 2.0


def test_pid_terms_and_conditional_integration():
    c = load_controller(
        {"type": "pid", "kp": 2.0, "ki": 10.0, "kd": 0.5, "trim": 1.0, "sample_time": 0.1, "output_limits": [-3, 3]}
    )
    u = c.step(0.0, 1.0, 0.5, 0.0)
    # e = 0.5, P = 1.0, I = 10 * 0.5 * 0.1 = 0.5, D = 0.5 * (0 - 1) = -0.5
    assert u == pytest.approx(1.0 + 1.0 + 0.5 - 0.5)
    assert (c.internals["p_term"], c.internals["i_term"], c.internals["d_term"]) == pytest.approx((1.0, 0.5, -0.5))
    # A large error saturates the output; I must not keep charging while it does.
    for _ in range(20):
        c.step(-10.0, 0.0, 0.0, 0.0)
    assert c.command == 3.0
    assert c.internals["saturated"] is True
    i_held = c.internals["i_term"]
    c.step(-10.0, 0.0, 0.0, 0.0)
    assert c.internals["i_term"] == i_held
    # Once the error reverses, the output leaves the limit at once instead of unwinding.
    assert c.step(0.5, 0.0, 0.0, 0.0) < 3.0
