"""Scenario files: what to run, for how long, against which plant and stimulus."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import Field

from firmware_model import ConfigError, Controller, load_controller
from firmware_model.config import StrictModel, load_yaml, validate
from hilrig.disturbance import DisturbanceComponent
from hilrig.paths import CONFIG_DIR
from hilrig.plant import PlantConfig
from hilrig.reference import ReferenceConfig
from hilrig.sensors import SensorsConfig
from hilrig.servo import ServoConfig
from hilrig.timing import TimingConfig


class Acceptance(StrictModel):
    """Tracking figures a rig run must meet to pass."""

    max_rmse_after_10s_deg: float | None = Field(default=None, gt=0.0)


class Scenario(StrictModel):
    name: str = "scenario"
    description: str = ""
    duration: float = Field(default=60.0, gt=0.0, le=86400.0, description="seconds")
    sample_time: float = Field(default=0.01, gt=0.0, le=10.0, description="control period, s")
    controller: str = Field(default="enhanced_mfac", description="controller name or YAML path")
    plant: PlantConfig = PlantConfig()
    disturbance: list[DisturbanceComponent] = Field(default_factory=list)
    reference: ReferenceConfig = ReferenceConfig()
    sensors: SensorsConfig = SensorsConfig()
    servo: ServoConfig = ServoConfig()
    timing: TimingConfig = TimingConfig()
    acceptance: Acceptance = Acceptance()
    # Set by load_scenario: where relative controller paths are resolved from.
    base_dir: str = "."

    @property
    def steps(self) -> int:
        return round(self.duration / self.sample_time)


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    data = load_yaml(path)
    data.setdefault("base_dir", str(Path(path).resolve().parent))
    if overrides:
        data.update(overrides)
    return validate(Scenario, data, path)


def resolve_controller_path(spec: str, base_dir: str | Path = ".") -> Path:
    """A controller given as a YAML path or a name under configs/controllers/."""
    candidates = [Path(spec), Path(base_dir) / spec]
    if not spec.endswith((".yaml", ".yml")):
        candidates += [Path(base_dir) / "../controllers" / f"{spec}.yaml", CONFIG_DIR / "controllers" / f"{spec}.yaml"]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    known = sorted(p.stem for p in (CONFIG_DIR / "controllers").glob("*.yaml"))
    raise ConfigError(f"controller {spec!r} not found: give a YAML path or one of: {', '.join(known)}")


def build_controller(scenario: Scenario, spec: str | None = None) -> Controller:
    """The scenario's controller (or *spec*), run at the scenario's sample time."""
    path = resolve_controller_path(spec or scenario.controller, scenario.base_dir)
    return load_controller(path, overrides={"sample_time": scenario.sample_time})
