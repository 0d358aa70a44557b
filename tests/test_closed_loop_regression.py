"""Closed loop on the paper's scenario: the working default's figures, and a regression band.

The band (+-15 % around the figure measured when the default was chosen) is far tighter
than what a wrong sign, a wrong sample index or a swapped term would give: each of those
changes the RMS error by a factor of several or makes the loop diverge.
"""

import pytest

from hilrig.observe.metrics import tracking_metrics
from hilrig.offline.simulation import simulate
from hilrig.paths import CONFIG_DIR
from hilrig.scenario import build_controller, load_scenario

SCENARIO = CONFIG_DIR / "scenarios" / "paper_fig4.yaml"


def after(controller: str, **overrides) -> float:
    sc = load_scenario(SCENARIO, overrides)
    m = tracking_metrics(simulate(sc, build_controller(sc, controller)))
    assert m["finite"]
    return m["rmse_after_10s_deg"]


def test_working_default_meets_the_issue_figures():
    enhanced = after("enhanced_mfac")
    baseline = after("baseline_mfac")
    assert enhanced <= 0.05
    assert baseline >= 5 * enhanced
    assert enhanced == pytest.approx(0.0319, rel=0.15)
    assert baseline == pytest.approx(0.332, rel=0.15)


def test_paper_literal_parameters_do_not_track_at_10_ms():
    # The paper's printed parameters, run at 100 Hz: the loop does not hold the reference.
    assert after("paper_literal_enhanced") > 5.0


def test_the_offline_run_is_deterministic():
    sc = load_scenario(SCENARIO)
    a = simulate(sc, build_controller(sc))
    b = simulate(sc, build_controller(sc))
    assert (a["command"] == b["command"]).all()
