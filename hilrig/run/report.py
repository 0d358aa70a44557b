"""Run reports: a Fig. 3/4 style figure per run and a markdown table comparing runs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hilrig.errors import HilrigError
from hilrig.observe.figure import plot_run
from hilrig.observe.trace import Trace
from hilrig.run.rundir import read_metrics

COLUMNS = (
    ("run", "run"),
    ("controller", "controller"),
    ("mode", "mode"),
    ("tracking.rmse_deg", "RMS (deg)"),
    ("tracking.rmse_after_10s_deg", "RMS after 10 s"),
    ("tracking.max_abs_error_after_10s_deg", "max after 10 s"),
    ("timing.latency_us.p50", "latency p50 (us)"),
    ("timing.latency_us.p99", "p99"),
    ("timing.latency_us.max", "max"),
    ("timing.deadline_misses", "deadline misses"),
    ("frames.lost", "frames lost"),
    ("frames.crc_errors", "CRC errors"),
    ("passed", "passed"),
)


def _get(m: dict[str, Any], dotted: str) -> Any:
    cur: Any = m
    for part in dotted.split("."):
        if not isinstance(cur, dict) or part not in cur:
            return None
        cur = cur[part]
    return cur


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if isinstance(v, float):
        return f"{v:.4f}" if abs(v) < 10 else f"{v:.0f}"
    return str(v)


def write_report(run_dirs: list[Path], out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for d in run_dirs:
        if not (d / "metrics.json").exists():
            raise HilrigError(f"{d}: not a run directory (no metrics.json); give directories written by run or sim")
        m = read_metrics(d)
        m["run"] = d.name
        rows.append(m)
        if (d / "trace.csv").exists():
            title = f"{d.name}: {m.get('controller', '')} ({m.get('mode', '')})"
            plot_run(Trace.read_csv(d / "trace.csv"), out / f"{d.name}.png", title)
    header = "| " + " | ".join(label for _, label in COLUMNS) + " |"
    lines = [header, "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(_cell(_get(m, key)) for key, _ in COLUMNS) + " |" for m in rows]
    figures = [f"![{m['run']}]({m['run']}.png)" for m in rows if (out / f"{m['run']}.png").exists()]
    text = "# hilrig run report\n\n" + "\n".join(lines) + "\n\n" + "\n\n".join(figures) + "\n"
    path = out / "report.md"
    path.write_text(text)
    return path
