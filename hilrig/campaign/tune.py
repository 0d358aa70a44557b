"""A fair tuning: each controller searched on its own, with the same budget, objective and seed.

    name: paper_fair
    scenario: paper_fig4
    objective: rmse_after_10s_deg
    trials: 60
    seed: 0
    controllers:
      enhanced_mfac: {estimator_gain: {dist: loguniform, low: 0.01, high: 2.0}, ...}
      baseline_mfac: {estimator_gain: {dist: loguniform, low: 0.01, high: 2.0}, ...}

Each trial is offline cases of the campaign runner (the same worker function), so a
tuned controller is judged exactly as a campaign judges it. The controller's own YAML is
the first trial, so the tuned figure is never worse than the default. optuna's TPE
sampler, seeded, proposes the rest; trials run one after another.

**Robust tuning.** With `campaign: CAMPAIGN.yaml` a trial is not one run on the nominal
plant but the campaign's draws (its `vary`, `samples` of them, seeded): the objective is
the `quantile` of the figure over them (0.95: the 95th percentile), so the tuning is not
fitted to the nominal plant. A failed case counts as the penalty. The draws are the same
for every trial and every controller, and run on `--workers` processes.

**Tuned configs.** Each controller's best is written as a controller YAML,
`<out>/<controller>.yaml`: its own YAML with the tuned values set over it. Tuning takes
minutes and never runs in CI; the tuned configs are committed
(configs/controllers/tuned/), and the docs' stale check only evaluates them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml
from pydantic import Field

from firmware_model.config import StrictModel, apply_overrides, load_yaml, validate
from hilrig.campaign.runner import METRICS, Job, _resolve, execute
from hilrig.campaign.spec import Case, Choice, IntRange, LogUniform, Uniform, expand, load_campaign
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
    #: Robust tuning: the campaign whose draws a trial runs over (its controllers are not used).
    campaign: str | None = None
    samples: int | None = Field(default=None, ge=1, description="draws of the campaign (default: its own)")
    quantile: float = Field(default=0.95, gt=0.0, le=1.0, description="of the figure over the draws")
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


def draws(t: Tuning) -> list[dict[str, Any]]:
    """The inputs of each case a trial runs: the campaign's draws, or the nominal plant alone."""
    if t.campaign is None:
        return [{}]
    c = load_campaign(Path(t.base_dir) / t.campaign)
    if t.samples is not None:
        c = c.model_copy(update={"samples": t.samples})
    return [case.inputs for case in expand(c.model_copy(update={"controllers": ["-"]}))]


def score(rows: list[dict[str, Any]], objective: str, q: float) -> float:
    """The trial's value: its one figure, or the quantile *q* of its figures over the draws.

    A failed or non-finite case scores the penalty, so it weighs on the quantile as a bad case.
    """
    values = [PENALTY if r[objective] is None or not math.isfinite(r[objective]) else r[objective] for r in rows]
    return float(values[0]) if len(values) == 1 else float(np.quantile(values, q))


def write_tuned(t: Tuning, r: Tuned, out: Path) -> Path:
    """The controller's own YAML with the tuned values set over it."""
    data = apply_overrides(load_yaml(resolve_controller_path(r.controller, t.base_dir)), r.best_params)
    how = f"the {t.quantile:g} quantile over {t.campaign}" if t.campaign else "the nominal plant"
    path = out / f"{r.controller}.yaml"
    path.write_text(
        f"# {r.controller} tuned by `hilrig tune` ({t.name}): {r.trials} trials, objective {t.objective} on {how};\n"
        f"# {r.default_value:.4g} deg at its default, {r.best_value:.4g} deg tuned.\n"
        + yaml.safe_dump(data, sort_keys=False)
    )
    return path


def tune(
    t: Tuning, out: Path, progress: Callable[[str, int, float], None] | None = None, workers: int = 1
) -> list[Tuned]:
    try:
        import optuna
    except ImportError:
        raise ConfigError("hilrig tune needs optuna, which is not installed: pip install 'hilrig[tune]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    scenario = _resolve(t.scenario, t.base_dir)
    points = draws(t)
    rows: list[dict[str, Any]] = []
    results = []
    # One pool for every trial: a pool's start would cost each trial more than its cases.
    pool = ProcessPoolExecutor(max_workers=workers) if workers > 1 and len(points) > 1 else None
    try:
        results = _tune_each(t, scenario, points, rows, progress, pool)
    finally:
        if pool is not None:
            pool.shutdown()
    pq.write_table(pa.Table.from_pylist(rows), out / "trials.parquet")
    (out / "tune.json").write_text(json.dumps([r.__dict__ for r in results], indent=2) + "\n")
    for r in results:
        write_tuned(t, r, out)
    return results


def _tune_each(
    t: Tuning,
    scenario: str,
    points: list[dict[str, Any]],
    rows: list[dict[str, Any]],
    progress: Callable[[str, int, float], None] | None,
    pool: Executor | None,
) -> list[Tuned]:
    """Each controller tuned in turn; a trial's draws run on *pool*, or in this process without one."""
    import optuna

    results = []
    for ctl, space in t.controllers.items():

        def objective(trial: Any, ctl: str = ctl, space: dict[str, SearchDim] = space) -> float:
            params = {f"controller.{k}": _suggest(trial, k, dim) for k, dim in space.items()}
            jobs = [
                Job(Case(i, ctl, {**p, **params}), f"{ctl}-{trial.number}-{i}", scenario, t.base_dir)
                for i, p in enumerate(points)
            ]
            trial_rows = [{**row, "trial": trial.number} for row in execute(jobs, 1, pool)]
            rows.extend(trial_rows)
            value = score(trial_rows, t.objective, t.quantile)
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
    return results
