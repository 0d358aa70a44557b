"""A campaign as its YAML writes it, and the cases it expands to.

    name: plant_uncertainty
    scenario: paper_fig4
    controllers: [enhanced_mfac, baseline_mfac]
    samples: 200            # random draws (mode: random), seeded
    seed: 1
    vary:
      scenario.plant.k3: {dist: normal, mean: 63.09, std: 3.0}
      scenario.servo.delay_samples: {dist: int, low: 0, high: 2}
      controller.rate_bound: {dist: uniform, low: 0.1, high: 0.3}

A key names what it varies: `scenario.` then any scenario key (dotted), or `controller.`
then any key of the controller's YAML. In `mode: grid` every dimension lists its
`values` (dist: choice), and the cases are their product. Each case is keyed by a hash
of its inputs and of the code and configs it runs with, so an interrupted campaign
resumes without running a case twice.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from firmware_model.config import StrictModel, load_yaml, validate


class Uniform(StrictModel):
    dist: Literal["uniform"]
    low: float
    high: float

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


class LogUniform(StrictModel):
    """Uniform in log(x): a positive gain searched over decades."""

    dist: Literal["loguniform"]
    low: float = Field(gt=0.0)
    high: float = Field(gt=0.0)

    def draw(self, rng: np.random.Generator) -> float:
        return float(np.exp(rng.uniform(np.log(self.low), np.log(self.high))))


class Normal(StrictModel):
    dist: Literal["normal"]
    mean: float
    std: float = Field(gt=0.0)

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.normal(self.mean, self.std))


class LogNormal(StrictModel):
    """exp(N(log(median), sigma)): a positive coefficient known within a factor."""

    dist: Literal["lognormal"]
    median: float = Field(gt=0.0)
    sigma: float = Field(gt=0.0)

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.lognormal(np.log(self.median), self.sigma))


class IntRange(StrictModel):
    """An integer from low to high, both included."""

    dist: Literal["int"]
    low: int
    high: int

    def draw(self, rng: np.random.Generator) -> int:
        return int(rng.integers(self.low, self.high + 1))


class Choice(StrictModel):
    dist: Literal["choice"]
    values: list[Any] = Field(min_length=1)

    def draw(self, rng: np.random.Generator) -> Any:
        return self.values[int(rng.integers(len(self.values)))]


Dimension = Annotated[Uniform | LogUniform | Normal | LogNormal | IntRange | Choice, Field(discriminator="dist")]


class Campaign(StrictModel):
    name: str = "campaign"
    scenario: str = Field(description="base scenario: a name or a YAML path")
    controllers: list[str] = Field(default_factory=lambda: ["enhanced_mfac"], min_length=1)
    mode: Literal["random", "grid"] = "random"
    samples: int = Field(default=10, ge=1, le=1_000_000, description="random mode: draws per controller")
    seed: int = 0
    vary: dict[str, Dimension] = Field(default_factory=dict)
    base_dir: str = "."

    @model_validator(mode="after")
    def _keys(self) -> Campaign:
        for key, dim in self.vary.items():
            if not key.startswith(("scenario.", "controller.")) or key.count(".") < 1 or key.endswith("."):
                raise ValueError(f"vary key {key!r} must be 'scenario.<key>' or 'controller.<key>' (dotted)")
            if self.mode == "grid" and not isinstance(dim, Choice):
                raise ValueError(f"vary key {key!r}: a grid needs `dist: choice` with its values, got {dim.dist}")
        return self


@dataclass(frozen=True)
class Case:
    """One run: a controller and the inputs drawn for it."""

    index: int
    controller: str
    inputs: dict[str, Any]

    def overrides(self, part: str) -> dict[str, Any]:
        prefix = part + "."
        return {k.removeprefix(prefix): v for k, v in self.inputs.items() if k.startswith(prefix)}

    def key(self, fingerprint: str) -> str:
        """A hash of what makes the case's result: its inputs, its controller, and the code and configs."""
        text = json.dumps({"controller": self.controller, "inputs": self.inputs, "fp": fingerprint}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def expand(c: Campaign) -> list[Case]:
    """The campaign's cases, in a fixed order: the same for any number of workers."""
    cases: list[Case] = []
    keys = list(c.vary)
    if c.mode == "grid":
        axes = [dim.values for dim in c.vary.values() if isinstance(dim, Choice)]
        points = [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*axes)]
    else:
        rng = np.random.default_rng(c.seed)
        points = [{k: c.vary[k].draw(rng) for k in keys} for _ in range(c.samples)]
    for ctl in c.controllers:
        for p in points:
            cases.append(Case(len(cases), ctl, p))
    return cases


def load_campaign(path: str | Path) -> Campaign:
    data = load_yaml(path)
    data.setdefault("base_dir", str(Path(path).resolve().parent))
    return validate(Campaign, data, path)
