"""A campaign's report: error distributions per controller, the worst cases, the failures (markdown and PNG)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

#: The figure a campaign is judged on, and the one used when a run is too short to have it.
PRIMARY, FALLBACK = "rmse_after_10s_deg", "rmse_deg"
WORST = 5


def _metric(rows: list[dict[str, Any]]) -> str:
    ok = [r for r in rows if r["error"] is None]
    if ok and all(r[PRIMARY] is not None and math.isfinite(r[PRIMARY]) for r in ok):
        return PRIMARY
    return FALLBACK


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
    lines += ["", f"## The {WORST} worst cases per controller", ""]
    lines += ["| controller | case | " + " | ".join(k.removeprefix("in.") for k in inputs) + f" | {metric} |"]
    lines += ["|---|---|" + "---|" * (len(inputs) + 1)]
    for c in controllers:
        ok = sorted((r for r in rows if r["controller"] == c and r["error"] is None), key=lambda r: -r[metric])
        for r in ok[:WORST]:
            lines.append(
                f"| {c} | {r['case']} | "
                + " | ".join(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]) for k in inputs)
                + f" | {r[metric]:.4f} |"
            )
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


def _plot(values: dict[str, np.ndarray], metric: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    names = [c for c, v in values.items() if v.size]
    if names:
        ax.boxplot([values[c] for c in names], tick_labels=names, whis=(5, 95), showfliers=True)
        ax.set_yscale("log")
    ax.set_ylabel(f"{metric} (deg)")
    ax.set_title("error distribution per controller (whiskers: p5-p95)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
