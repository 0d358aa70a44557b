"""The run directory: resolved config, trace, metrics and figure, written the same way by every command."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import yaml

from firmware_model import Controller
from hilrig.scenario import Scenario


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


#: What a run's nodes write into its directory that a verdict is judged on: an earlier run's
#: copy must not stand in for this run's (a node that dies writes none).
RUN_OUTPUTS = ("evidence", "metrics.json", "conductor.json", "controller.json", "plant.json", "sentinel*.json")


def prepare(out: str | Path, fresh: bool = False) -> Path:
    """The run directory, made; *fresh*: with what an earlier run's nodes wrote there removed."""
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    if fresh:
        for pattern in RUN_OUTPUTS:
            for p in d.glob(pattern):
                if p.is_dir():
                    shutil.rmtree(p)
                else:
                    p.unlink()
    return d


def resolved_config(scenario: Scenario, controller: Controller, **extra: Any) -> dict[str, Any]:
    return {
        "scenario": scenario.model_dump(mode="json"),
        "controller": controller.config.model_dump(mode="json"),
        **extra,
    }


def write_config(d: Path, config: dict[str, Any]) -> None:
    (d / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))


def write_metrics(d: Path, metrics: dict[str, Any]) -> None:
    """Written to a temporary file and renamed: a reader never sees half of it."""
    tmp = d / "metrics.json.tmp"
    tmp.write_text(json.dumps(_json_safe(metrics), indent=2) + "\n")
    tmp.replace(d / "metrics.json")


def read_metrics(d: str | Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((Path(d) / "metrics.json").read_text())
    return data
