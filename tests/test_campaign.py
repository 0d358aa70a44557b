"""Campaigns: cases expand deterministically, run on a process pool into one Parquet table, resume,
and keep failures as rows."""

from __future__ import annotations

import json
import re

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from firmware_model import ConfigError
from hilrig.campaign.runner import run_campaign
from hilrig.campaign.spec import expand, load_campaign
from hilrig.protocol import Codec
from hilrig.scenario import resolve_scenario_path

ANGLE_SCALE = Codec().db.get_message_by_name("Sensor").get_signal_by_name("YawAngle").scale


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
    # Every controller's worst cases are written out as scenarios that re-run to their figures.
    report = tmp_path / "report"
    worst = [x for x in rows if x["controller"] == "pid" and x["error"] is None]
    worst = max(worst, key=lambda x: x["rmse_deg"])
    written = report / "worst" / f"pid-case{worst['case']}.yaml"
    assert f"(worst/{written.name})" in text
    from hilrig.observe.metrics import tracking_metrics
    from hilrig.offline.simulation import simulate
    from hilrig.scenario import build_controller, load_scenario

    sc = load_scenario(written)
    assert sc.plant.k3 == worst["in.scenario.plant.k3"]
    again = tracking_metrics(simulate(sc, build_controller(sc)))["rmse_deg"]
    assert again == pytest.approx(worst["rmse_deg"], rel=1e-12), "the written scenario is the case"
    assert (report / "worst" / f"pid-case{worst['case']}.png").stat().st_size > 1000, "the worst case's trace"


def test_the_report_gives_the_chance_of_staying_under_a_bound_and_ranks_the_inputs(tmp_path):
    from hilrig.campaign.report import sensitivities, wilson, write_campaign_report

    # k3 orders pid's error (a smaller servo gain tracks worse); the seed of a noise that is
    # zero changes nothing: its rank correlation is not significant.
    c = _campaign(
        tmp_path,
        controllers=["pid"],
        mode="random",
        samples=12,
        seed=3,
        vary={
            "scenario.plant.k3": {"dist": "uniform", "low": 20.0, "high": 70.0},
            "scenario.sensors.gyro.bias": {"dist": "uniform", "low": 0.0, "high": 1.0e-9},
        },
    )
    r = run_campaign(c, tmp_path / "c", workers=1)
    rows = pq.read_table(r.table).to_pylist()
    ranked = sensitivities(rows, "rmse_deg", ["in.scenario.plant.k3", "in.scenario.sensors.gyro.bias"])
    assert ranked[0].input == "scenario.plant.k3" and abs(ranked[0].rho) > 0.8 and ranked[0].p_value < 0.01, ranked
    text = write_campaign_report(tmp_path / "c", tmp_path / "report").read_text()
    assert "| pid | scenario.plant.k3 |" in text
    under = sum(x["rmse_deg"] <= 1.0 for x in rows)
    lo, hi = wilson(under, len(rows))
    assert f"{under / len(rows):.3f} [{lo:.3f}, {hi:.3f}]" in text, text
    # The Wilson interval: a proportion of 0 or 1 still has width; 0.5 of 100 is about +-0.1.
    assert wilson(0, 10)[0] == 0.0 and wilson(0, 10)[1] > 0.2
    assert wilson(50, 100) == pytest.approx((0.404, 0.596), abs=0.001)


def test_an_override_indexes_a_list_and_an_index_past_its_end_names_the_key():
    from firmware_model.config import apply_overrides

    data = {"faults": [{"kind": "drop", "start": 1.0}, {"kind": "stuck", "start": 2.0}]}
    out = apply_overrides(data, {"faults.1.start": 5.0})
    assert out["faults"][1] == {"kind": "stuck", "start": 5.0} and data["faults"][1]["start"] == 2.0, "copied"
    with pytest.raises(ConfigError, match=re.escape("'faults.2.start'")):
        apply_overrides(data, {"faults.2.start": 5.0})


def test_rig_cases_run_over_can_each_on_its_own_bus_and_match_offline_to_the_dbcs_quantisation(tmp_path):
    # Two cases at once on two workers: each `hilrig run` gets a udp_loopback port of its
    # own, so neither hears the other's frames (they would fail its E2E checks and its trace).
    c = _campaign(tmp_path, controllers=["enhanced_mfac"])
    offline = pq.read_table(run_campaign(c, tmp_path / "off", workers=1).table).to_pylist()
    rig = pq.read_table(run_campaign(c, tmp_path / "rig", workers=2, engine="rig").table).to_pylist()
    assert len(rig) == len(offline) == 4
    for a, b in zip(offline, rig, strict=True):
        assert b["engine"] == "rig" and b["error"] is None, b
        assert b["verdict"] in ("pass", "fail"), b
        assert a["key"] != b["key"], "offline and rig results are not the same result"
        assert {k: v for k, v in a.items() if k.startswith("in.")} == {
            k: v for k, v in b.items() if k.startswith("in.")
        }
        # The rig's angle is the DBC's, quantised to its YawAngle scale; the error is within two steps.
        assert b["rmse_deg"] == pytest.approx(a["rmse_deg"], abs=2 * ANGLE_SCALE), (a, b)


def _fault_campaign(tmp_path, vary):
    spec = {"name": "f", "scenario": "faults/sensor_drop_burst", "controllers": ["pid"], "mode": "grid", "vary": vary}
    path = tmp_path / "faults.yaml"
    path.write_text(yaml.safe_dump(spec))
    return load_campaign(path)


def test_a_fault_events_parameter_is_a_dimension_and_the_watchdog_boundary_shows(tmp_path):
    # The base scenario's first fault, a drop of Sensor frames, for 20 ms and for 60 ms: the
    # one rule holds a loss up to timing.watchdog_s (30 ms) at no cost, and latches the
    # failsafe past it (a ramp to trim: the error grows for the rest of the run).
    c = _fault_campaign(tmp_path, {"scenario.faults.0.duration": {"dist": "choice", "values": [0.02, 0.06]}})
    rows = pq.read_table(run_campaign(c, tmp_path / "c").table).to_pylist()
    short, long_ = (r["rmse_deg"] for r in rows)
    assert [r["in.scenario.faults.0.duration"] for r in rows] == [0.02, 0.06]
    assert long_ > 2 * short, rows


def test_whole_fault_lists_are_a_choice_and_the_table_holds_them_as_json(tmp_path):
    drop = {"kind": "drop", "target": "Sensor", "start": 3.0, "duration": 0.02}
    c = _fault_campaign(tmp_path, {"scenario.faults": {"dist": "choice", "values": [[], [drop]]}})
    rows = pq.read_table(run_campaign(c, tmp_path / "c").table).to_pylist()
    assert [json.loads(r["in.scenario.faults"]) for r in rows] == [[], [drop]]
    none, held = (r["rmse_deg"] for r in rows)
    assert held == pytest.approx(none, rel=1e-3), "a 20 ms loss is held and released without a bump"
    assert held != none, "the fault did run: the held samples are not the same run"


def test_an_effect_that_grows_both_ways_is_ranked_by_the_inputs_distance_from_its_median():
    # A gyro bias of either sign costs the enhanced MFAC c * |bias|: its own rank says
    # nothing (rho ~ 0), its distance from the median says everything.
    from hilrig.campaign.report import sensitivities

    xs = np.linspace(-0.5, 0.5, 41)
    rows = [{"controller": "c", "error": None, "rmse_deg": 1.7 * abs(x), "in.bias": float(x)} for x in xs]
    (s,) = sensitivities(rows, "rmse_deg", ["in.bias"])
    assert s.shape == "distance" and s.rho > 0.99, s


def test_a_campaign_killed_mid_run_resumes_and_runs_only_the_cases_not_done(tmp_path):
    import signal
    import subprocess
    import sys

    # The full 60 s scenario, so that a case takes a few tenths of a second and the kill
    # lands mid-campaign: after the first progress line, which comes a second in.
    spec = {
        "name": "k",
        "scenario": "paper_fig4",
        "controllers": ["pid"],
        "samples": 24,
        "seed": 2,
        "vary": {"scenario.plant.k3": {"dist": "uniform", "low": 55.0, "high": 70.0}},
    }
    path = tmp_path / "k.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "c"
    p = subprocess.Popen(
        [sys.executable, "-m", "hilrig", "campaign", str(path), "--out", str(out)],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    assert p.stderr is not None
    line = p.stderr.readline()  # blocks until the campaign reports progress
    assert "cases" in line, line
    p.send_signal(signal.SIGKILL)
    p.wait()
    done = len(list((out / "parts").glob("*.parquet")))
    assert 0 < done < 24, f"the kill should land mid-campaign: {done} of 24 parts"
    again = run_campaign(load_campaign(path), out)
    assert (again.resumed, again.ran) == (done, 24 - done), "no case ran twice, none was skipped"
    rows = pq.read_table(again.table).to_pylist()
    assert [r["case"] for r in rows] == list(range(24)) and all(r["error"] is None for r in rows)
