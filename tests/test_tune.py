"""hilrig tune: each controller tuned on its own (optuna, seeded), from its default, with the same budget."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from helpers import run_hilrig

from firmware_model import ConfigError
from hilrig.campaign.tune import load_tuning, tune
from hilrig.scenario import resolve_scenario_path

SPACE = {
    "estimator_gain": {"dist": "loguniform", "low": 0.01, "high": 2.0},
    "observer_gain": {"dist": "uniform", "low": 0.5, "high": 0.95},
}


def _tuning(tmp_path, **extra):
    sc = yaml.safe_load(resolve_scenario_path("paper_fig4").read_text())
    sc["duration"] = 2.0
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(sc))
    spec = {
        "name": "t",
        "scenario": "short.yaml",
        "objective": "rmse_deg",
        "trials": 4,
        "seed": 3,
        "controllers": {"enhanced_mfac": SPACE, "baseline_mfac": SPACE},
        **extra,
    }
    path = tmp_path / "tune.yaml"
    path.write_text(yaml.safe_dump(spec))
    return load_tuning(path)


def test_each_controller_is_tuned_from_its_default_with_the_same_budget_and_the_result_is_seeded(tmp_path):
    t = _tuning(tmp_path)
    a = tune(t, tmp_path / "a")
    b = tune(t, tmp_path / "b")
    assert sorted(r.controller for r in a) == ["baseline_mfac", "enhanced_mfac"]
    assert all(r.trials == 4 for r in a)
    for r in a:
        assert r.best_value <= r.default_value, "the default is the first trial: tuning is never worse"
        assert 0.01 <= r.best_params["estimator_gain"] <= 2.0
    assert [(r.best_value, r.best_params) for r in a] == [(r.best_value, r.best_params) for r in b]
    saved = json.loads((tmp_path / "a" / "tune.json").read_text())
    assert saved[0]["best_value"] == a[0].best_value
    assert (tmp_path / "a" / "trials.parquet").is_file()


def test_a_default_outside_its_range_and_an_unknown_objective_are_named(tmp_path):
    narrow = {"estimator_gain": {"dist": "uniform", "low": 0.5, "high": 1.0}}
    with pytest.raises(ConfigError, match=r"estimator_gain: its default 0\.09 is outside"):
        tune(_tuning(tmp_path, controllers={"enhanced_mfac": narrow}), tmp_path / "x")
    with pytest.raises(ConfigError, match="objective"):
        _tuning(tmp_path, objective="speed")


def test_a_robust_tuning_scores_a_quantile_over_the_campaigns_draws_and_writes_the_tuned_config(tmp_path):
    from hilrig.campaign.tune import draws, score
    from hilrig.observe.metrics import tracking_metrics
    from hilrig.offline.simulation import simulate
    from hilrig.scenario import build_controller, load_scenario

    campaign = {
        "name": "over",
        "scenario": "short.yaml",
        "samples": 4,
        "seed": 5,
        "vary": {"scenario.plant.k3": {"dist": "uniform", "low": 40.0, "high": 80.0}},
    }
    (tmp_path / "over.yaml").write_text(yaml.safe_dump(campaign))
    t = _tuning(tmp_path, campaign="over.yaml", quantile=0.75, trials=3, controllers={"enhanced_mfac": SPACE})
    points = draws(t)
    assert len(points) == 4 and len({p["scenario.plant.k3"] for p in points}) == 4
    (r,) = tune(t, tmp_path / "a", workers=2)
    # The default trial's value is the 0.75 quantile of the default's figure over the 4 draws.
    figures = [
        tracking_metrics(simulate(sc, build_controller(sc)))["rmse_deg"]
        for sc in (load_scenario(tmp_path / "short.yaml", {"plant.k3": p["scenario.plant.k3"]}) for p in points)
    ]
    assert r.default_value == pytest.approx(float(np.quantile(figures, 0.75)), rel=1e-12)
    assert score([{"rmse_deg": 1.0}, {"rmse_deg": None}], "rmse_deg", 0.95) > 1e5, "a failed case is a bad one"
    # The tuned config is the controller's YAML with the best values in it, and it loads.
    tuned = load_scenario(tmp_path / "short.yaml", {"controller": str(tmp_path / "a" / "enhanced_mfac.yaml")})
    ctl = build_controller(tuned)
    assert ctl.config.estimator_gain == pytest.approx(r.best_params["estimator_gain"])
    assert ctl.config.observer_gain == pytest.approx(r.best_params["observer_gain"])


def test_the_cli_tunes_only_the_controllers_named_and_names_an_unknown_one(tmp_path):
    _tuning(tmp_path)
    spec, out = tmp_path / "tune.yaml", tmp_path / "out"
    r = run_hilrig("tune", str(spec), "--controller", "baseline_mfac", "--trials", "2", "--out", str(out), timeout=120)
    assert r.returncode == 0, r.stderr
    assert [t["controller"] for t in json.loads((out / "tune.json").read_text())] == ["baseline_mfac"]
    assert (out / "baseline_mfac.yaml").exists() and not (out / "enhanced_mfac.yaml").exists()
    r = run_hilrig("tune", str(spec), "--controller", "pid", "--out", str(out))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--controller pid: not a controller of" in r.stderr and "it tunes baseline_mfac, enhanced_mfac" in r.stderr
