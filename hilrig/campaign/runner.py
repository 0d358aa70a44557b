"""Running a campaign's cases on a local process pool, as Parquet part files that resume.

Each case runs offline through the closed-loop core (hilrig.offline.simulate) in a
worker process and comes back as one row: its index and key, the controller, every
input (`in.<key>`), every tracking figure, the run time, and the error if it failed (a
failed case is a row, not a dead campaign). The parent writes each row as
`parts/<key>.parquet` when it arrives, since a Parquet file cannot be appended to; a
case whose part exists is not run again. At the end the parts are gathered into
`results.parquet`, ordered by case index, so the table does not depend on the number
of workers or the order they finished in.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from hilrig.campaign.spec import Campaign, Case, expand
from hilrig.errors import ConfigError, HilrigError
from hilrig.run.provenance import code_version, sha256
from hilrig.scenario import resolve_controller_path, resolve_scenario_path

#: The tracking figures each row carries (hilrig.run.metrics.tracking_metrics), in this order.
METRICS = (
    "rmse_deg",
    "rmse_after_10s_deg",
    "max_abs_error_after_10s_deg",
    "command_rms_increment_deg",
    "saturated_fraction",
    "rate_limited_fraction",
    "finite",
)


@dataclass(frozen=True)
class Job:
    """What a worker needs for one case: picklable, and nothing it must look up again."""

    case: Case
    key: str
    scenario: str
    base_dir: str


def fingerprint(c: Campaign) -> str:
    """The code and the configs a campaign's results depend on: a case key includes it."""
    scenario = resolve_scenario_path(_resolve(c.scenario, c.base_dir))
    parts = [code_version(), sha256(scenario)]
    from hilrig.protocol.codec import DBC_PATH

    parts.append(sha256(DBC_PATH))
    for ctl in c.controllers:
        parts.append(sha256(resolve_controller_path(ctl, c.base_dir)))
    return "|".join(parts)


def _resolve(spec: str, base_dir: str) -> str:
    p = Path(base_dir) / spec
    return str(p) if spec.endswith((".yaml", ".yml")) and p.is_file() else spec


def run_job(job: Job) -> dict[str, Any]:
    """One case, in a worker: a row, with the error in it if the case failed."""
    from firmware_model import load_controller
    from firmware_model.config import load_yaml
    from hilrig.offline.simulation import simulate
    from hilrig.run.metrics import tracking_metrics
    from hilrig.scenario import load_scenario

    case = job.case
    row: dict[str, Any] = {"case": case.index, "key": job.key, "controller": case.controller}
    row.update({f"in.{k}": v for k, v in case.inputs.items()})
    t0 = time.perf_counter()
    try:
        sc = load_scenario(job.scenario, case.overrides("scenario"))
        data = load_yaml(resolve_controller_path(case.controller, job.base_dir))
        ctl = load_controller(data, overrides={**case.overrides("controller"), "sample_time": sc.sample_time})
        tracking = tracking_metrics(simulate(sc, ctl))
        row.update({m: tracking[m] for m in METRICS})
        row["error"] = None
    except (HilrigError, ValueError, ArithmeticError) as exc:
        row.update(dict.fromkeys(METRICS))
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["run_time_s"] = time.perf_counter() - t0
    return row


@dataclass(frozen=True)
class CampaignResult:
    table: Path
    cases: int
    ran: int
    resumed: int  # cases whose part file was already there
    failed: int


def _write_part(parts: Path, row: dict[str, Any]) -> None:
    tmp = parts / f"{row['key']}.parquet.tmp"
    pq.write_table(pa.Table.from_pylist([row]), tmp)
    tmp.replace(parts / f"{row['key']}.parquet")  # a part is whole or absent, even after a kill


def run_campaign(
    c: Campaign,
    out: Path,
    workers: int = 1,
    progress: Callable[[int, int, float], None] | None = None,
    scheduler: str | None = None,
    on_cluster: Callable[[str], None] | None = None,
) -> CampaignResult:
    """Run *c*'s cases not yet in *out*: on *workers* local processes, or on Dask.

    *scheduler*: None for the local pool; "local" for an in-process Dask LocalCluster of
    *workers* processes; or a scheduler's address (tcp://HOST:8786), whose workers must
    have hilrig installed. *on_cluster* is told the Dask dashboard's address.
    """
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    fp = fingerprint(c)
    scenario = _resolve(c.scenario, c.base_dir)
    cases = expand(c)
    jobs = [Job(case, case.key(fp), scenario, c.base_dir) for case in cases]
    todo = [j for j in jobs if not (parts / f"{j.key}.parquet").exists()]
    t0 = time.perf_counter()
    done = len(jobs) - len(todo)
    rows = _execute(todo, workers) if scheduler is None else _execute_dask(todo, workers, scheduler, on_cluster)
    for row in rows:
        _write_part(parts, row)
        done += 1
        if progress is not None:
            progress(done, len(jobs), time.perf_counter() - t0)
    table = gather(parts, [j.key for j in jobs])
    path = out / "results.parquet"
    pq.write_table(table, path)
    failed = sum(e is not None for e in table.column("error").to_pylist())
    return CampaignResult(path, len(jobs), len(todo), len(jobs) - len(todo), failed)


def _execute(jobs: list[Job], workers: int) -> Iterable[dict[str, Any]]:
    if workers <= 1 or len(jobs) <= 1:
        yield from map(run_job, jobs)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for fut in as_completed([pool.submit(run_job, j) for j in jobs]):
            yield fut.result()


def _execute_dask(
    jobs: list[Job], workers: int, scheduler: str, on_cluster: Callable[[str], None] | None
) -> Iterable[dict[str, Any]]:
    try:
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError:
        raise ConfigError(
            "--scheduler needs Dask distributed, which is not installed: pip install 'hilrig[cluster]'"
        ) from None
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout="10s")
    except OSError as exc:
        raise ConfigError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc})") from None
    try:
        if on_cluster is not None:
            on_cluster(str(client.dashboard_link))
        futures = client.map(run_job, jobs, pure=False)
        for fut in dask_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def gather(parts: Path, keys: list[str]) -> pa.Table:
    """The campaign's parts, one row per case, ordered by case index."""
    tables = [pq.read_table(parts / f"{k}.parquet") for k in keys]
    table = pa.concat_tables(tables, promote_options="default")
    return table.sort_by("case")
