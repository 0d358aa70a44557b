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

import json
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from hilrig.campaign.spec import Campaign, Case, expand
from hilrig.errors import ConfigError, HilrigError
from hilrig.run.provenance import code_version, sha256
from hilrig.scenario import Scenario, resolve_controller_path, resolve_scenario_path

if TYPE_CHECKING:
    from firmware_model.registry import Controller

#: The tracking figures each row carries (hilrig.observe.metrics.tracking_metrics), in this order.
METRICS = (
    "rmse_deg",
    "rmse_after_10s_deg",
    "max_abs_error_after_10s_deg",
    "command_rms_increment_deg",
    "saturated_fraction",
    "rate_limited_fraction",
    "finite",
)


#: The campaign, as it ran, in its directory.
CAMPAIGN_FILE = "campaign.json"


@dataclass(frozen=True)
class Job:
    """What a worker needs for one case: picklable, and nothing it must look up again."""

    case: Case
    key: str
    scenario: str
    base_dir: str
    engine: str = "offline"  # or "rig": over CAN in lockstep (hilrig run)


#: The local Dask cluster's dashboard: on loopback only, on a free port (":0" is every interface).
DASHBOARD = "127.0.0.1:0"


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


def case_data(job: Job) -> tuple[dict[str, Any], dict[str, Any]]:
    """The case's scenario and controller, as YAML mappings with its inputs set over them.

    What a worker runs and what the report writes out for a worst case to re-run: one
    function, so the two cannot differ.
    """
    from firmware_model.config import apply_overrides, load_yaml
    from hilrig.scenario import scenario_data

    _, scenario = scenario_data(job.scenario, job.case.overrides("scenario"))
    ctl_path = resolve_controller_path(job.case.controller, job.base_dir)
    controller = apply_overrides(load_yaml(ctl_path), job.case.overrides("controller"))
    return scenario, controller


def build_case(job: Job) -> tuple[Scenario, Controller]:
    from firmware_model import load_controller
    from firmware_model.config import validate

    scenario, controller_data = case_data(job)
    sc = validate(Scenario, scenario, job.scenario)
    return sc, load_controller(controller_data, overrides={"sample_time": sc.sample_time})


def input_value(v: Any) -> Any:
    """An input as its table column holds it: a number or a string as it is, anything else
    (a list of disturbances or of faults drawn by `choice`) as its JSON text."""
    return v if isinstance(v, (int, float, str, bool)) or v is None else json.dumps(v, sort_keys=True)


def write_case(job: Job, name: str, d: Path) -> Path:
    """The case as a scenario file, its controller beside it: `hilrig sim` or `hilrig run` re-runs it."""
    scenario, controller = case_data(job)
    d.mkdir(parents=True, exist_ok=True)
    ctl_file = d / f"{name}.controller.yaml"
    ctl_file.write_text(yaml.safe_dump(controller, sort_keys=False))
    scenario.pop("base_dir", None)  # the file's own directory, when it is loaded
    scenario.update(name=name, controller=ctl_file.name)
    path = d / f"{name}.yaml"
    path.write_text(
        f"# Case {job.case.index} of a campaign ({job.case.controller}), re-runnable:"
        f" hilrig sim {path.name}\n" + yaml.safe_dump(scenario, sort_keys=False)
    )
    return path


def run_job(job: Job) -> dict[str, Any]:
    """One case, in a worker: a row, with the error in it if the case failed."""
    case = job.case
    row: dict[str, Any] = {"case": case.index, "key": job.key, "controller": case.controller, "engine": job.engine}
    row.update({f"in.{k}": input_value(v) for k, v in case.inputs.items()})
    t0 = time.perf_counter()
    try:
        tracking, verdict = _run_rig(job) if job.engine == "rig" else (_run_offline(job), None)
        row.update({m: tracking[m] for m in METRICS})
        row["verdict"] = verdict
        row["error"] = None
    except (HilrigError, ValueError, ArithmeticError) as exc:
        row.update(dict.fromkeys(METRICS))
        row["verdict"] = None
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["run_time_s"] = time.perf_counter() - t0
    return row


def _run_offline(job: Job) -> dict[str, Any]:
    from hilrig.observe.metrics import tracking_metrics
    from hilrig.offline.simulation import simulate

    sc, ctl = build_case(job)
    return tracking_metrics(simulate(sc, ctl))


#: A rig case that has not ended in this long is killed and becomes an error row.
RIG_TIMEOUT_S = 600.0


def _run_rig(job: Job) -> tuple[dict[str, Any], str]:
    """The case over CAN, in lockstep: `hilrig run` in a process of its own, on a bus of its own.

    Without --bus every run gets a udp_loopback port of its own, so workers running at
    once never share frames. The row's figures are the run's metrics.json tracking, and
    its verdict; a run that failed its checks is still a result (its verdict says so).
    """
    import subprocess
    import sys
    import tempfile

    from hilrig.run.rundir import read_metrics

    with tempfile.TemporaryDirectory(prefix=f"hilrig-case{job.case.index}-") as tmp:
        d = Path(tmp)
        scenario = write_case(job, f"case{job.case.index}", d)
        cmd = [sys.executable, "-m", "hilrig", "run", str(scenario), "--mode", "lockstep", "--no-monitor"]
        try:
            p = subprocess.run(
                [*cmd, "--quiet", "--out", str(d / "run")], capture_output=True, text=True, timeout=RIG_TIMEOUT_S
            )
        except subprocess.TimeoutExpired:
            raise HilrigError(f"the rig run did not end within {RIG_TIMEOUT_S:g} s") from None
        try:
            m = read_metrics(d / "run")
        except OSError:
            tail = (p.stderr or p.stdout).strip().splitlines()[-3:]
            raise HilrigError(f"the rig run wrote no metrics (exit {p.returncode}): {' / '.join(tail)}") from None
        if not m["tracking"]:
            raise HilrigError(f"the rig run produced no trace: {'; '.join(m.get('verdict_reasons', []))}")
        return m["tracking"], str(m["verdict"])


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
    engine: str = "offline",
) -> CampaignResult:
    """Run *c*'s cases not yet in *out*: on *workers* local processes, or on Dask.

    *scheduler*: None for the local pool; "local" for an in-process Dask LocalCluster of
    *workers* processes; or a scheduler's address (tcp://HOST:8786), whose workers must
    have hilrig installed. *on_cluster* is told the Dask dashboard's address. *engine*:
    "offline" (the closed-loop core in the worker) or "rig" (hilrig run in lockstep, over
    CAN, a bus of its own per case).
    """
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    jobs = campaign_jobs(c, engine)
    # The campaign as it ran, for the report to write out its worst cases as scenarios.
    (out / CAMPAIGN_FILE).write_text(c.model_dump_json(indent=2) + "\n")
    todo = [j for j in jobs if not (parts / f"{j.key}.parquet").exists()]
    t0 = time.perf_counter()
    done = len(jobs) - len(todo)
    rows = execute(todo, workers) if scheduler is None else _execute_dask(todo, workers, scheduler, on_cluster)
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


def campaign_jobs(c: Campaign, engine: str = "offline") -> list[Job]:
    """Every case of *c* with its key, in case order.

    The engine is part of the key: offline and over CAN differ by the DBC's quantisation.
    """
    fp = fingerprint(c) + ("" if engine == "offline" else f"|{engine}")
    scenario = _resolve(c.scenario, c.base_dir)
    return [Job(case, case.key(fp), scenario, c.base_dir, engine) for case in expand(c)]


def load_campaign_dir(d: Path) -> Campaign:
    """The campaign a directory's results came from (written there when it ran)."""
    path = d / CAMPAIGN_FILE
    try:
        return Campaign.model_validate_json(path.read_text())
    except OSError:
        raise ConfigError(f"{path}: not found; is {d} a campaign's directory (hilrig campaign --out)?") from None


def execute(jobs: list[Job], workers: int, pool: Executor | None = None) -> Iterable[dict[str, Any]]:
    """The jobs' rows, as they finish, on *workers* local processes (in this one for 1).

    *pool*: one already running, for a caller that executes many small batches (a
    tuning's trials): starting a pool costs about a second a worker here, which a
    16-case trial would pay every time.
    """
    if pool is None and (workers <= 1 or len(jobs) <= 1):
        yield from map(run_job, jobs)
        return
    if pool is not None:
        for fut in as_completed([pool.submit(run_job, j) for j in jobs]):
            yield fut.result()
        return
    with ProcessPoolExecutor(max_workers=workers) as own:
        yield from execute(jobs, workers, own)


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
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=DASHBOARD)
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
