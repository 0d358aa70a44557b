"""Scenario files: what to run, for how long, against which plant and stimulus."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from pydantic import Field, model_validator

from firmware_model import Controller, load_controller
from firmware_model.config import StrictModel, apply_overrides, load_yaml, validate
from firmware_model.failsafe import FailsafeConfig
from hilrig.faults.spec import FaultSpec
from hilrig.model.disturbance import DisturbanceComponent
from hilrig.model.dynamics import PlantConfig
from hilrig.model.reference import ReferenceConfig
from hilrig.model.sensors import SensorsConfig
from hilrig.model.servo import ServoConfig
from hilrig.paths import resolve_config
from hilrig.timing import TimingConfig

#: Real time: the controller stays armed this long past its run's length, for the STOP that ends it.
ARMED_MARGIN_S = 5.0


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
    failsafe: FailsafeConfig = FailsafeConfig()
    faults: list[FaultSpec] = Field(default_factory=list, max_length=255)
    # Set by load_scenario: where relative controller paths are resolved from.
    base_dir: str = "."

    @property
    def steps(self) -> int:
        return round(self.duration / self.sample_time)

    @property
    def failsafe_position(self) -> float:
        """Where the platform's servo goes when its watchdog fires."""
        return self.servo.failsafe if self.servo.failsafe is not None else self.servo.initial

    @property
    def max_armed_s(self) -> float:
        """Real time: how long the controller stays armed at most before it disarms itself.

        On a real rig an operator's ARM has no conductor's STOP to end it: this bounds what
        a forgotten run can do. By default the run's duration and 5 s more.
        """
        return self.armed_limit_s(None)

    def armed_limit_s(self, steps: int | None) -> float:
        """As max_armed_s, for a run of *steps* (the conductor's ARM says how many; None: the scenario's).

        A run given a `--duration` longer than its scenario's is armed that much longer.
        """
        if self.timing.max_armed_s is not None:
            return self.timing.max_armed_s
        return (self.duration if not steps else steps * self.sample_time) + ARMED_MARGIN_S

    def armed_limit_steps(self, steps: int) -> int | None:
        """A conductor's real-time run of *steps*: the run step at which the controller disarms itself.

        Counted in the platform's steps, not in seconds armed: a platform that cannot keep its
        rate takes longer than its steps' nominal time (under the VM's emulation the platform's
        mean period was seen at 54.7 to 61.5 ms for 50 ms), and a limit in seconds would end a
        healthy run short of its last step. None when `timing.max_armed_s` sets it in seconds.
        """
        if self.timing.max_armed_s is not None:
            return None
        return steps + math.ceil(ARMED_MARGIN_S / self.sample_time)

    @property
    def guard(self) -> FailsafeConfig:
        """The controller's failsafe, holding a loss as long as the platform's watchdog does: one rule.

        Its detectors are fitted to the platform this scenario declares: the servo check's model
        to its `servo:` and transport delay (unless `failsafe.servo` sets one), the frozen check's
        threshold widened by its sensors' resolution, noise and bias, its skew by their rates.
        """
        f, dt = self.failsafe, self.sample_time
        enc, gyro, servo = self.sensors.encoder, self.sensors.gyro, self.servo
        w = f.frozen.window_periods
        allowance = (
            2 * enc.resolution
            + 6 * enc.noise_std
            + w * dt * (abs(gyro.bias) + gyro.resolution)
            + 4 * math.sqrt(w) * dt * gyro.noise_std
        )
        skew = max([f.frozen.skew_periods] + [1 / (s.rate_hz * dt) for s in (enc, gyro) if s.rate_hz])
        # Both held between their samples repeat exactly for as long: no freeze.
        held = math.ceil(1 / (min(enc.rate_hz, gyro.rate_hz) * dt)) if enc.rate_hz and gyro.rate_hz else 0
        frozen = f.frozen.model_copy(
            update={
                "threshold_deg": f.frozen.threshold_deg + allowance,
                "skew_periods": skew,
                "repeat_periods": f.frozen.repeat_periods + held,
            }
        )
        model = {
            "delay_periods": servo.delay_samples + math.ceil(self.timing.transport_delay_s / dt - 1e-9),
            "time_constant_s": servo.time_constant,
            "rate_limit_deg_s": servo.rate_limit,
            "limits": servo.limits,
        }
        declared = f.servo.model_fields_set & set(model)
        checked = f.servo.model_copy(update={k: v for k, v in model.items() if k not in declared})
        return f.model_copy(update={"hold_s": self.timing.watchdog_s, "frozen": frozen, "servo": checked})

    @model_validator(mode="after")
    def _one_loss_rule(self) -> Scenario:
        if "hold_s" in self.failsafe.model_fields_set:
            raise ValueError(
                "failsafe.hold_s is not set on its own: the controller holds a loss as long as the"
                " platform's watchdog, timing.watchdog_s; set that instead"
            )
        return self

    @model_validator(mode="after")
    def _faults_within_run(self) -> Scenario:
        for i, f in enumerate(self.faults):
            if f.start >= self.duration:
                raise ValueError(
                    f"faults[{i}] ({f.kind}) starts at {f.start:g} s, after the run's end at {self.duration:g} s"
                )
        return self

    @model_validator(mode="after")
    def _delay_within_period(self) -> Scenario:
        if self.timing.transport_delay_s >= self.sample_time:
            raise ValueError(
                f"timing.transport_delay_s ({self.timing.transport_delay_s:g} s) must be shorter than"
                f" sample_time ({self.sample_time:g} s): a longer delay is servo.delay_samples"
            )
        return self


def resolve_scenario_path(spec: str | Path) -> Path:
    """A scenario given as a YAML path, or by name: one of the bundled configs/scenarios/."""
    return resolve_config("scenarios", spec)


def scenario_data(path: str | Path, overrides: dict[str, Any] | None = None) -> tuple[Path, dict[str, Any]]:
    """The scenario's file and its YAML mapping, *overrides* set over it, not yet validated."""
    path = resolve_scenario_path(path)
    data = load_yaml(path)
    data.setdefault("base_dir", str(Path(path).resolve().parent))
    if overrides:
        data = apply_overrides(data, overrides)  # a dotted key sets a nested one: "plant.k3"
    return path, data


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    path, data = scenario_data(path, overrides)
    return validate(Scenario, data, path)


def resolve_controller_path(spec: str, base_dir: str | Path = ".") -> Path:
    """A controller given as a YAML path or a name under configs/controllers/."""
    candidates = [Path(base_dir) / spec]
    if not spec.endswith((".yaml", ".yml")):
        candidates.append(Path(base_dir) / "../controllers" / f"{spec}.yaml")
    return resolve_config("controllers", spec, candidates).resolve()


def build_controller(scenario: Scenario, spec: str | None = None) -> Controller:
    """The scenario's controller (or *spec*), run at the scenario's sample time."""
    path = resolve_controller_path(spec or scenario.controller, scenario.base_dir)
    return load_controller(path, overrides={"sample_time": scenario.sample_time})
