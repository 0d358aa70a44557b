"""hilrig tune: each controller tuned on its own (optuna, seeded), from its default, with the same budget."""

from __future__ import annotations

import json

import pytest
import yaml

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
