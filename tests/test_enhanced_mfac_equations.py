"""The first steps of the enhanced MFAC, worked by hand from (11), (13)-(14), (22), (23)."""

import math

import pytest

from firmware_model import load_controller

CFG = {
    "type": "enhanced_mfac",
    "observer_gain": 0.5,  # K, so F = 0.5
    "mu": 0.1,
    "estimator_gain": 2.0,
    "alpha": 0.01,
    "rate_bound": 0.2,
    "reset_threshold": 1e-10,
    "ppd_initial": 10.0,
    "zeta": 0.75,
    "trim": 0.0,
    "output_limits": [-30, 30],
}


def test_first_two_steps_match_the_printed_equations():
    c = load_controller(CFG)
    # k = 0: yhat(0) is initialised to y(0), so e_o(0) = 0 and there is no estimator update.
    u0 = c.step(1.0, 0.0, 1.5, 0.0)
    du0 = 10.0 * (1.5 - 1.0) / (10.0**2 + 0.01)
    assert u0 == pytest.approx(du0, abs=1e-12)
    assert c.internals["observer_error"] == 0.0
    assert c.internals["rate_limited"] is False
    yhat1 = 1.0 + du0 * 10.0  # (11): yhat + du v + dd + K e_o

    # k = 1: y(1) = 1.2, y*(2) = 5.0.
    u1 = c.step(1.2, 0.0, 5.0, 0.0)
    eo1 = 1.2 - yhat1
    gamma = 2.0 / (du0**2 + 1.0 + 0.1)  # (14): ||Phi||^2 = du^2 + 1
    innov = eo1 - 0.5 * 0.0  # e_o(1) - F e_o(0)
    v1 = 10.0 + du0 * gamma * innov  # (13), first row
    dd1 = 0.0 + 1.0 * gamma * innov  # (13), second row
    f1 = 0.75 * 0.0 + 0.25 * eo1  # (22)
    du1 = v1 * (5.0 - yhat1 - 0.5 * eo1 - dd1 - f1) / (v1**2 + 0.01)  # (23)
    assert abs(du1) > 0.2, "this input is chosen so that the rate bound acts"
    assert u1 == pytest.approx(du0 + math.copysign(0.2, du1), abs=1e-12)
    i = c.internals
    assert i["ppd"] == pytest.approx(v1, abs=1e-12)
    assert i["dd_hat"] == pytest.approx(dd1, abs=1e-12)
    assert i["observer_error"] == pytest.approx(eo1, abs=1e-12)
    assert i["filtered_error"] == pytest.approx(f1, abs=1e-12)
    assert i["rate_limited"] is True


def test_baseline_differs_from_enhanced_only_by_the_filtered_term():
    shared = {k: v for k, v in CFG.items() if k != "zeta"}
    base = load_controller({**shared, "type": "baseline_mfac", "rate_bound": 100.0})
    enh = load_controller({**CFG, "rate_bound": 100.0})
    for c in (base, enh):
        c.step(1.0, 0.0, 1.5, 0.0)
    ub, ue = base.step(1.2, 0.0, 2.0, 0.0), enh.step(1.2, 0.0, 2.0, 0.0)
    v, f = enh.internals["ppd"], enh.internals["filtered_error"]
    # (23) - (16): the enhanced increment is smaller by v f / (v^2 + alpha).
    assert ub - ue == pytest.approx(v * f / (v**2 + 0.01), abs=1e-12)
    assert base.internals["filtered_error"] == 0.0


def test_ppd_resets_when_it_falls_below_the_threshold():
    # A large threshold makes the reset fire on the first update.
    c = load_controller({**CFG, "reset_threshold": 9.99, "rate_bound": 100.0})
    c.step(1.0, 0.0, 1.5, 0.0)
    c.step(0.5, 0.0, 1.5, 0.0)  # y fell while u rose: the PPD estimate drops below 9.99
    assert c.internals["ppd_reset"] is True
    assert c.internals["ppd"] == 10.0


def test_combined_output_uses_angle_plus_c_times_rate():
    c = load_controller({**CFG, "output": {"kind": "angle_plus_rate", "c": 0.5}})
    c.step(1.0, 2.0, 3.0, 4.0)
    assert c.internals["y"] == 1.0 + 0.5 * 2.0
    assert c.internals["y_star"] == 3.0 + 0.5 * 4.0
