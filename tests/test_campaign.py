"""Campaigns: cases expand deterministically, run on a process pool into one Parquet table, resume,
and keep failures as rows."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from firmware_model import ConfigError
from hilrig.campaign.runner import run_campaign
from hilrig.campaign.spec import expand, load_campaign
from hilrig.scenario import resolve_scenario_path


def _campaign(tmp_path, **extra):
    sc = yaml.safe_load(resolve_scenario_path("paper_fig4").read_text())
    sc["duration"] = 1.0
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(sc))
    spec = {
        "name": "t",
        "scenario": "short.yaml",
        "controllers": ["enhanced_mfac", "pid"],
        "mode": "grid",
        "vary": {
            "scenario.plant.k3": {"dist": "choice", "values": [55.0, 63.09]},
            "controller.trim": {"dist": "choice", "values": [9.0, 9.16]},
        },
        **extra,
    }
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(spec))
    return load_campaign(path)


def _rows(path):
    """The rows without the run time, as JSON text: NaN figures (a 1 s run has none after 10 s) compare equal."""
    return json.dumps(pq.read_table(path).drop_columns(["run_time_s"]).to_pylist(), sort_keys=True)


def test_a_grid_is_the_product_of_its_values_for_each_controller(tmp_path):
    cases = expand(_campaign(tmp_path))
    assert len(cases) == 8
    assert {c.controller for c in cases} == {"enhanced_mfac", "pid"}
    assert {(c.inputs["scenario.plant.k3"], c.inputs["controller.trim"]) for c in cases[:4]} == {
        (55.0, 9.0),
        (55.0, 9.16),
        (63.09, 9.0),
        (63.09, 9.16),
    }


def test_random_draws_are_seeded_and_shared_by_the_controllers(tmp_path):
    c = _campaign(
        tmp_path, mode="random", samples=5, vary={"scenario.plant.k3": {"dist": "normal", "mean": 63.0, "std": 3.0}}
    )
    a, b = expand(c), expand(c)
    assert [x.inputs for x in a] == [x.inputs for x in b]
    assert [x.inputs for x in a[:5]] == [x.inputs for x in a[5:]], "common random numbers across controllers"
    assert len({x.inputs["scenario.plant.k3"] for x in a[:5]}) == 5


def test_the_table_is_the_same_on_one_worker_or_two_and_a_campaign_resumes(tmp_path):
    c = _campaign(tmp_path)
    one = run_campaign(c, tmp_path / "one", workers=1)
    two = run_campaign(c, tmp_path / "two", workers=2)
    assert one.cases == two.cases == 8 and one.failed == 0
    rows = _rows(one.table)
    assert rows == _rows(two.table), "apart from run time, the table does not depend on the pool"
    table = json.loads(rows)
    assert [r["case"] for r in table] == list(range(8))
    # The inputs act: a different k3 gives a different error.
    assert table[0]["rmse_deg"] != table[2]["rmse_deg"]
    # Interrupted after all but one case (its part file gone): only that one runs again.
    parts = sorted((tmp_path / "one" / "parts").glob("*.parquet"))
    parts[3].unlink()
    again = run_campaign(c, tmp_path / "one", workers=1)
    assert (again.ran, again.resumed) == (1, 7)
    assert _rows(again.table) == rows


def test_dask_gives_the_same_table_as_the_local_pool(tmp_path):
    """A real Dask LocalCluster of two worker processes (distributed, from hilrig[cluster])."""
    c = _campaign(tmp_path)
    local = run_campaign(c, tmp_path / "local", workers=2)
    dashboards = []
    dask = run_campaign(c, tmp_path / "dask", workers=2, scheduler="local", on_cluster=dashboards.append)
    assert _rows(dask.table) == _rows(local.table)
    assert dashboards and dashboards[0].startswith("http")


def test_a_failed_case_is_a_row_with_its_error_not_a_dead_campaign(tmp_path):
    c = _campaign(tmp_path, vary={"scenario.sample_time": {"dist": "choice", "values": [0.01, -1.0]}})
    r = run_campaign(c, tmp_path / "out", workers=1)
    rows = json.loads(_rows(r.table))
    assert r.failed == 2 and len(rows) == 4
    bad = [x for x in rows if x["error"]]
    assert all(x["in.scenario.sample_time"] == -1.0 for x in bad)
    assert all("sample_time" in x["error"] and x["rmse_deg"] is None for x in bad)


def test_a_bad_campaign_names_the_key(tmp_path):
    with pytest.raises(ConfigError, match=r"vary key 'plant\.k3'"):
        _campaign(tmp_path, vary={"plant.k3": {"dist": "choice", "values": [1.0]}})
    with pytest.raises(ConfigError, match="a grid needs"):
        _campaign(tmp_path, vary={"scenario.plant.k3": {"dist": "uniform", "low": 1.0, "high": 2.0}})


def test_the_campaign_report_gives_each_controllers_distribution_worst_cases_and_failures(tmp_path):
    from hilrig.campaign.report import write_campaign_report

    c = _campaign(tmp_path, vary={"scenario.plant.k3": {"dist": "choice", "values": [55.0, 63.09, -1.0e9]}})
    r = run_campaign(c, tmp_path / "c", workers=1)
    rows = json.loads(_rows(r.table))
    path = write_campaign_report(tmp_path / "c", tmp_path / "report")
    text = path.read_text()
    for ctl in ("enhanced_mfac", "pid"):
        errors = sorted(x["rmse_deg"] for x in rows if x["controller"] == ctl and x["error"] is None)
        assert f"| {ctl} | {len(errors)} | {float(np.median(errors)):.4f} |" in text, text
        worst = max(errors)
        assert f"{worst:.4f} |" in text, "the worst case is listed"
    assert (tmp_path / "report" / "distribution.png").stat().st_size > 1000
