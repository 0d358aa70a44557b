"""Produce the tables of docs/paper-reproduction.md from fresh offline runs.

Each table sits in the document between `<!-- BEGIN:name -->` and `<!-- END:name -->`;
this script rewrites what is between the markers and nothing else.
    .venv/bin/python tools/paper_tables.py           # rewrite the document
    .venv/bin/python tools/paper_tables.py --check   # exit 1 if the document is stale
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable
from typing import Any

from hilrig.offline.experiments import controller_dict, run_case
from hilrig.paths import CONFIG_DIR, PROJECT_DIR

DOC = PROJECT_DIR / "docs" / "paper-reproduction.md"
LITERAL = CONFIG_DIR / "scenarios" / "paper_literal.yaml"
DELAY = {"servo": {"delay_samples": 1}}

#: The working default's departures from the printed parameters: key, paper value, label.
DEPARTURES: list[tuple[str, Any, str]] = [
    ("output", {"kind": "angle"}, "output y = phi (paper) instead of phi + c r"),
    ("estimator_gain", 2.0, "estimator gain 2 of (14)"),
    ("alpha", 0.01, "alpha = 0.01"),
    ("observer_gain", 0.9, "K = 0.9"),
    ("zeta", 0.75, "zeta = 0.75"),
]


def fmt(x: float) -> str:
    if not math.isfinite(x):
        return "not finite"
    return f"{x:.4f}" if abs(x) < 100 else f"{x:.1f}"


def baseline_of(cfg: dict[str, Any]) -> dict[str, Any]:
    return {**{k: v for k, v in cfg.items() if k != "zeta"}, "type": "baseline_mfac"}


def comparison() -> str:
    rows = [
        "| controller | RMS error (deg) | RMS after 10 s | max after 10 s | RMS du (deg) | rate-bound hits | "
        "after 10 s vs enhanced |",
        "|---|---|---|---|---|---|---|",
    ]
    ref = run_case("enhanced_mfac")["rmse_after_10s_deg"]
    for name, label in [
        ("enhanced_mfac", "enhanced MFAC (23), working default"),
        ("baseline_mfac", "[17] baseline (16), same shared parameters"),
        ("cfdl_mfac", "Hou's CFDL-MFAC"),
        ("pid", "PID, tuned by tools/tune_pid.py"),
    ]:
        m = run_case(name)
        rows.append(
            f"| {label} | {fmt(m['rmse_deg'])} | {fmt(m['rmse_after_10s_deg'])} | "
            f"{fmt(m['max_abs_error_after_10s_deg'])} | {fmt(m['command_rms_increment_deg'])} | "
            f"{m['rate_limited_fraction']:.0%} | {m['rmse_after_10s_deg'] / ref:.2f}x |"
        )
    return "\n".join(rows)


def literal_vs_default() -> str:
    rows = [
        "| configuration | Ts | enhanced: RMS after 10 s | baseline: RMS after 10 s | baseline / enhanced |",
        "|---|---|---|---|---|",
    ]
    lit = controller_dict("paper_literal_enhanced")
    cases: list[tuple[str, str, dict[str, Any], dict[str, Any]]] = [
        ("paper-literal parameters", "1 s", lit, {"__scenario": LITERAL}),
        ("paper-literal parameters", "10 ms", lit, {"sample_time": 0.01}),
        ("working default", "10 ms", controller_dict("enhanced_mfac"), {}),
    ]
    for label, ts, cfg, over in cases:
        scen = over.pop("__scenario", None)
        kw: dict[str, Any] = {"scenario_overrides": over}
        if scen is not None:
            kw["scenario"] = scen
        e = run_case(cfg, **kw)["rmse_after_10s_deg"]
        b = run_case(baseline_of(cfg), **kw)["rmse_after_10s_deg"]
        rows.append(f"| {label} | {ts} | {fmt(e)} | {fmt(b)} | {b / e:.2f}x |")
    return "\n".join(rows)


def departures() -> str:
    rows = [
        "| the default with one change put back to the paper | enhanced: after 10 s | baseline: after 10 s | "
        "enhanced, +1 sample delay |",
        "|---|---|---|---|",
    ]
    default = controller_dict("enhanced_mfac")
    variants = [("none (the working default)", default)]
    variants += [(label, {**default, key: value}) for key, value, label in DEPARTURES]
    for label, cfg in variants:
        e = run_case(cfg)["rmse_after_10s_deg"]
        b = run_case(baseline_of(cfg))["rmse_after_10s_deg"]
        d = run_case(cfg, scenario_overrides=DELAY)["rmse_after_10s_deg"]
        rows.append(f"| {label} | {fmt(e)} | {fmt(b)} | {fmt(d)} |")
    return "\n".join(rows)


def robustness() -> str:
    import robustness_sweep  # the sibling script in tools/

    return robustness_sweep.table({c: robustness_sweep.sweep(c) for c in ("enhanced_mfac", "baseline_mfac", "pid")})


def fair_tuning() -> str:
    """Each law tuned on its own (hilrig tune, configs/tuning/paper_fair.yaml), then compared."""
    import tempfile
    from pathlib import Path

    from hilrig.campaign.tune import load_tuning, tune

    t = load_tuning(CONFIG_DIR / "tuning" / "paper_fair.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        results = {r.controller: r for r in tune(t, Path(tmp))}
    rows = [
        f"| controller | default: RMS after 10 s | tuned ({t.trials} trials): RMS after 10 s | tuned parameters |",
        "|---|---|---|---|",
    ]
    for name, r in results.items():
        params = ", ".join(f"{k} {v:.3g}" for k, v in r.best_params.items())
        rows.append(f"| {name} | {fmt(r.default_value)} | {fmt(r.best_value)} | {params} |")
    enh, base = results["enhanced_mfac"], results["baseline_mfac"]
    rows.append(
        f"| baseline / enhanced | {base.default_value / enh.default_value:.2f}x | "
        f"{base.best_value / enh.best_value:.2f}x | |"
    )
    return "\n".join(rows)


TABLES: dict[str, Callable[[], str]] = {
    "fair-tuning": fair_tuning,
    "robustness": robustness,
    "comparison": comparison,
    "literal-vs-default": literal_vs_default,
    "departures": departures,
}


def render(text: str) -> str:
    for name, make in TABLES.items():
        pattern = re.compile(rf"(<!-- BEGIN:{name} -->\n)(?:.*?\n)?(<!-- END:{name} -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"{DOC}: no <!-- BEGIN:{name} --> ... <!-- END:{name} --> markers")
        table = make()
        text = pattern.sub(lambda m, t=table: m.group(1) + t + "\n" + m.group(2), text)
    return text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the document's tables are stale")
    args = ap.parse_args()
    old = DOC.read_text()
    new = render(old)
    if args.check:
        if new != old:
            print(f"{DOC} is stale: run tools/paper_tables.py", file=sys.stderr)
            return 1
        print(f"{DOC} is up to date")
        return 0
    DOC.write_text(new)
    print(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
