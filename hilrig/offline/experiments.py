"""Batch runs of the offline loop for tools: one scenario, one controller, overrides on either."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from firmware_model import load_controller
from firmware_model.config import load_yaml
from hilrig.observe.metrics import tracking_metrics
from hilrig.offline.simulation import simulate
from hilrig.paths import CONFIG_DIR
from hilrig.scenario import load_scenario, resolve_controller_path

PAPER_SCENARIO = CONFIG_DIR / "scenarios" / "paper_fig4.yaml"


def controller_dict(name: str) -> dict[str, Any]:
    """The YAML of a named controller as a dict, to modify before loading."""
    return load_yaml(resolve_controller_path(name))


def run_case(
    controller: str | Mapping[str, Any],
    scenario: str | Path = PAPER_SCENARIO,
    scenario_overrides: Mapping[str, Any] | None = None,
    controller_overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Tracking metrics of one offline run; the scenario's sample time is the controller's."""
    sc = load_scenario(scenario, dict(scenario_overrides or {}))
    cfg = controller_dict(controller) if isinstance(controller, str) else dict(controller)
    cfg.update(controller_overrides or {})
    cfg["sample_time"] = sc.sample_time
    return tracking_metrics(simulate(sc, load_controller(cfg), guarded=False))  # the law as printed
