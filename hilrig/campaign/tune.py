"""A fair tuning: each controller searched on its own, with the same budget, objective and seed.

    name: paper_fair
    scenario: paper_fig4
    objective: rmse_after_10s_deg
    trials: 60
    seed: 0
    controllers:
      enhanced_mfac: {estimator_gain: {dist: loguniform, low: 0.01, high: 2.0}, ...}
      baseline_mfac: {estimator_gain: {dist: loguniform, low: 0.01, high: 2.0}, ...}

Each trial is one offline case of the campaign runner (the same worker function), so a
tuned controller is judged exactly as a campaign judges it. The controller's own YAML is
the first trial, so the tuned figure is never worse than the default. optuna's TPE
sampler, seeded, proposes the rest; trials run one after another (the law is pure
Python: threads would share one GIL).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import pyarrow as pa
import pyarrow.parquet as pq
from pydantic import Field

from firmware_model.config import StrictModel, load_yaml, validate
from hilrig.campaign.runner import METRICS, Job, _resolve, run_job
from hilrig.campaign.spec import Case, Choice, IntRange, LogUniform, Uniform
from hilrig.errors import ConfigError
from hilrig.scenario import resolve_controller_path

SearchDim = Annotated[Uniform | LogUniform | IntRange | Choice, Field(discriminator="dist")]
#: What a failed or non-finite trial scores: worse than any real one, and finite (optuna needs that).
PENALTY = 1.0e6


class Tuning(StrictModel):
    name: str = "tuning"
    scenario: str
    objective: str = Field(default="rmse_after_10s_deg", description="a tracking figure of the campaign table")
    trials: int = Field(default=50, ge=1, le=100_000, description="per controller, the same for each")
    seed: int = 0
    controllers: dict[str, dict[str, SearchDim]] = Field(min_length=1)
    base_dir: str = "."


def load_tuning(path: str | Path) -> Tuning:
    data = load_yaml(path)
    data.setdefault("base_dir", str(Path(path).resolve().parent))
    t = validate(Tuning, data, path)
    if t.objective not in METRICS or t.objective == "finite":
        raise ConfigError(f"{path}: key 'objective': {t.objective!r} is not one of {', '.join(METRICS[:-1])}")
    return t


@dataclass(frozen=True)
class Tuned:
    controller: str
    default_value: float
    best_value: float
    best_params: dict[str, Any]
    trials: int


def defaults(t: Tuning, controller: str, space: dict[str, SearchDim]) -> dict[str, Any]:
    """The controller's own values of the searched keys; each must lie in its range."""
    data: Any = load_yaml(resolve_controller_path(controller, t.base_dir))
    values = {}
    for key, dim in space.items():
        v = data
        for part in key.split("."):
            if not isinstance(v, dict) or part not in v:
                raise ConfigError(f"controllers.{controller}.{key}: the controller's YAML has no such key")
            v = v[part]
        inside = v in dim.values if isinstance(dim, Choice) else dim.low <= v <= dim.high
        if not inside:
            raise ConfigError(
                f"controllers.{controller}.{key}: its default {v!r} is outside the searched range; widen it"
            )
        values[key] = v
    return values


def _suggest(trial: Any, key: str, dim: SearchDim) -> Any:
    if isinstance(dim, LogUniform):
        return trial.suggest_float(key, dim.low, dim.high, log=True)
    if isinstance(dim, Uniform):
        return trial.suggest_float(key, dim.low, dim.high)
    if isinstance(dim, IntRange):
        return trial.suggest_int(key, dim.low, dim.high)
    return trial.suggest_categorical(key, dim.values)


def tune(t: Tuning, out: Path, progress: Callable[[str, int, float], None] | None = None) -> list[Tuned]:
    try:
        import optuna
    except ImportError:
        raise ConfigError("hilrig tune needs optuna, which is not installed: pip install 'hilrig[tune]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    scenario = _resolve(t.scenario, t.base_dir)
    rows: list[dict[str, Any]] = []
    results = []
    for ctl, space in t.controllers.items():

        def objective(trial: Any, ctl: str = ctl, space: dict[str, SearchDim] = space) -> float:
            inputs = {f"controller.{k}": _suggest(trial, k, dim) for k, dim in space.items()}
            row = run_job(Job(Case(trial.number, ctl, inputs), f"{ctl}-{trial.number}", scenario, t.base_dir))
            rows.append(row)
            v = row[t.objective]
            value = PENALTY if v is None or not math.isfinite(v) else float(v)
            if progress is not None:
                progress(ctl, trial.number + 1, value)
            return value

        study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=t.seed))
        # The default first: the controller's own YAML, so tuning never reports worse than it.
        study.enqueue_trial(defaults(t, ctl, space))
        study.optimize(objective, n_trials=t.trials)
        default = study.trials[0].value
        results.append(
            Tuned(
                ctl,
                float(default if default is not None else PENALTY),
                float(study.best_value),
                study.best_params,
                t.trials,
            )
        )
    pq.write_table(pa.Table.from_pylist(rows), out / "trials.parquet")
    (out / "tune.json").write_text(json.dumps([r.__dict__ for r in results], indent=2) + "\n")
    return results
