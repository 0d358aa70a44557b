"""A campaign's report, in markdown and PNG.

- the error's distribution per controller, and a box plot;
- the probability of staying under each of a ladder of bounds, with its 95 % interval;
- a sensitivity ranking of the varied inputs (Spearman's rank correlation with the error);
- the worst cases per controller, each written out as a scenario that re-runs it
  (`hilrig sim` or `hilrig run`), the worst few re-run offline for a trace figure;
- the failed cases, with their errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from hilrig.campaign.runner import Job, build_case, campaign_jobs, load_campaign_dir, write_case

#: The figure a campaign is judged on, and the one used when a run is too short to have it.
PRIMARY, FALLBACK = "rmse_after_10s_deg", "rmse_deg"
#: Worst cases listed, and written out as scenarios, per controller.
WORST = 10
#: Of those, the worst re-run offline for a trace figure (a second or so each).
TRACED = 3
#: Bounds on the figure, deg: the paper scenario's acceptance (0.05) and a ladder above it.
BOUNDS = (0.05, 0.1, 0.5, 1.0, 5.0)
#: The worst cases' scenarios and figures, in the report's directory.
WORST_DIR = "worst"


def _metric(rows: list[dict[str, Any]]) -> str:
    ok = [r for r in rows if r["error"] is None]
    if ok and all(r[PRIMARY] is not None and math.isfinite(r[PRIMARY]) for r in ok):
        return PRIMARY
    return FALLBACK


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a proportion k/n: sound at 0 and n, unlike p +- z*se."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass(frozen=True)
class Sensitivity:
    """How strongly one varied input orders the error, for one controller."""

    controller: str
    input: str
    rho: float  # Spearman's rank correlation with the error: the sign says which way
    p_value: float
    cases: int
    #: "value", or "distance": |input - its median|, for an effect that grows both ways
    #: (a sensor bias of either sign), which the input's own rank cannot see.
    shape: str = "value"


def sensitivities(rows: list[dict[str, Any]], metric: str, inputs: list[str]) -> list[Sensitivity]:
    """Per controller, each numeric input that varied, ranked by |rho|, strongest first."""
    from scipy.stats import spearmanr

    out: list[Sensitivity] = []
    for ctl in sorted({r["controller"] for r in rows}):
        ok = [r for r in rows if r["controller"] == ctl and r["error"] is None and math.isfinite(r[metric])]
        ranked = []
        for key in inputs:
            x = [r[key] for r in ok]
            if len(x) < 3 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in x):
                continue  # a choice of lists (disturbances, faults) has no order to correlate
            if len(set(x)) < 2:
                continue
            y = [r[metric] for r in ok]
            centre = float(np.median(x))
            candidates = []
            for shape, xs in (("value", x), ("distance", [abs(v - centre) for v in x])):
                res = spearmanr(xs, y)
                rho, p = float(res.statistic), float(res.pvalue)
                if math.isfinite(rho):
                    candidates.append(Sensitivity(ctl, key.removeprefix("in."), rho, p, len(x), shape))
            if candidates:
                ranked.append(max(candidates, key=lambda c: abs(c.rho)))
        out += sorted(ranked, key=lambda s: -abs(s.rho))
    return out


def write_campaign_report(campaign_dir: Path, out: Path) -> Path:
    rows = pq.read_table(campaign_dir / "results.parquet").to_pylist()
    out.mkdir(parents=True, exist_ok=True)
    metric = _metric(rows)
    inputs = [k for k in rows[0] if k.startswith("in.")] if rows else []
    controllers = sorted({r["controller"] for r in rows})
    values = {
        c: np.array([r[metric] for r in rows if r["controller"] == c and r["error"] is None]) for c in controllers
    }
    lines = [
        f"# Campaign report: {campaign_dir.name}",
        "",
        f"{len(rows)} cases, {sum(r['error'] is not None for r in rows)} failed. Figure: `{metric}`, deg.",
        "",
        "| controller | cases | median | p95 | max | mean |",
        "|---|---|---|---|---|---|",
    ]
    for c in controllers:
        v = values[c]
        if v.size:
            lines.append(
                f"| {c} | {v.size} | {np.median(v):.4f} | {np.percentile(v, 95):.4f} | {v.max():.4f} | {v.mean():.4f} |"
            )
        else:
            lines.append(f"| {c} | 0 | - | - | - | - |")
    lines += _bounds_table(values, {c: sum(r["controller"] == c for r in rows) for c in controllers})
    lines += _sensitivity_table(sensitivities(rows, metric, inputs))
    lines += _worst_cases(campaign_dir, out, rows, metric, inputs, controllers)
    failed = [r for r in rows if r["error"] is not None]
    if failed:
        lines += ["", "## Failed cases", "", "| controller | case | error |", "|---|---|---|"]
        lines += [f"| {r['controller']} | {r['case']} | {r['error']} |" for r in failed]
    figure = out / "distribution.png"
    _plot(values, metric, figure)
    lines += ["", f"![distribution]({figure.name})", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def _bounds_table(values: dict[str, np.ndarray], totals: dict[str, int]) -> list[str]:
    lines = [
        "",
        "## Probability of staying under a bound",
        "",
        "Share of the controller's cases whose figure is at or under the bound, with its 95 % (Wilson)"
        " interval. A failed case counts as over.",
        "",
        "| controller | " + " | ".join(f"<= {b:g} deg" for b in BOUNDS) + " |",
        "|---|" + "---|" * len(BOUNDS),
    ]
    for c, v in values.items():
        n, cells = totals[c], []
        for b in BOUNDS:
            k = int(np.sum(v <= b))
            lo, hi = wilson(k, n)
            cells.append(f"{k / n:.3f} [{lo:.3f}, {hi:.3f}]" if n else "-")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return lines


def _sensitivity_table(sens: list[Sensitivity]) -> list[str]:
    lines = [
        "",
        "## Sensitivity: which inputs order the error",
        "",
        "Spearman's rank correlation of each varied input with the figure, per controller, strongest"
        " first: +1 when a larger input always means a larger error. Where the input's distance from"
        " its median orders the error better (an effect that grows both ways, as a bias of either sign),"
        " that is the one shown, as |input - median|. A choice of lists (disturbances, faults) is not ranked.",
        "",
        "| controller | input | rho | p-value | cases |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {s.controller} | {s.input if s.shape == 'value' else f'abs({s.input} - median)'} | {s.rho:+.3f}"
        f" | {s.p_value:.2g} | {s.cases} |"
        for s in sens
    ]
    if not sens:
        lines.append("| - | no numeric input varied | - | - | - |")
    return lines


def _worst_cases(
    campaign_dir: Path, out: Path, rows: list[dict[str, Any]], metric: str, inputs: list[str], controllers: list[str]
) -> list[str]:
    jobs = campaign_jobs(load_campaign_dir(campaign_dir), rows[0].get("engine") or "offline" if rows else "offline")
    d = out / WORST_DIR
    lines = [
        "",
        f"## The {WORST} worst cases per controller",
        "",
        f"Each is written out as a scenario in `{WORST_DIR}/`, with its controller beside it:"
        f" `hilrig sim {WORST_DIR}/<file>` re-runs it offline, `hilrig run` over CAN.",
        "",
        "| controller | case | " + " | ".join(k.removeprefix("in.") for k in inputs) + f" | {metric} | scenario |",
        "|---|---|" + "---|" * (len(inputs) + 2),
    ]
    traced: list[str] = []
    for c in controllers:
        ok = sorted((r for r in rows if r["controller"] == c and r["error"] is None), key=lambda r: -r[metric])
        for rank, r in enumerate(ok[:WORST]):
            job = jobs[r["case"]]
            name = f"{c}-case{r['case']}"
            path = write_case(job, name, d)
            stale = "" if job.key == r["key"] else " (it ran on an earlier version of the code or configs)"
            lines.append(
                f"| {c} | {r['case']} | "
                + " | ".join(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]) for k in inputs)
                + f" | {r[metric]:.4f} | [{path.name}]({WORST_DIR}/{path.name}){stale} |"
            )
            if rank < TRACED:
                traced.append(_trace_figure(job, name, d))
    if traced:
        lines += ["", f"## The {TRACED} worst cases per controller, re-run offline", ""]
        lines += [f"![{Path(f).stem}]({WORST_DIR}/{Path(f).name})" for f in traced]
    return lines


def _trace_figure(job: Job, name: str, d: Path) -> str:
    from hilrig.observe.figure import plot_run
    from hilrig.offline.simulation import simulate

    sc, ctl = build_case(job)
    path = d / f"{name}.png"
    plot_run(simulate(sc, ctl), path, f"{name}: {job.case.controller}, offline")
    return str(path)


def _plot(values: dict[str, np.ndarray], metric: str, path: Path) -> None:
    from matplotlib.figure import Figure  # as hilrig.observe.figure: no pyplot state

    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    names = [c for c, v in values.items() if v.size]
    if names:
        ax.boxplot([values[c] for c in names], tick_labels=names, whis=(5, 95), showfliers=True)
        ax.set_yscale("log")
    ax.set_ylabel(f"{metric} (deg)")
    ax.set_title("error distribution per controller (whiskers: p5-p95)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
