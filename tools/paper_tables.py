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


#: The four controllers the fair tunings tune, in the table's order.
TUNED = ("enhanced_mfac", "baseline_mfac", "cfdl_mfac", "pid")


def fair_tuning() -> str:
    """Each law at its default and at its own best, on the nominal plant and over the robust draws.

    It evaluates the tuned configs committed under configs/controllers/tuned/ (written by
    `hilrig tune configs/tuning/paper_fair.yaml` and `robust_fair.yaml`); it does not tune:
    tuning takes minutes and never runs in CI.
    """
    from concurrent.futures import ProcessPoolExecutor

    from hilrig.campaign.runner import Job, execute
    from hilrig.campaign.spec import Case
    from hilrig.campaign.tune import draws, load_tuning, score

    robust = load_tuning(CONFIG_DIR / "tuning" / "robust_fair.yaml")
    nominal = load_tuning(CONFIG_DIR / "tuning" / "paper_fair.yaml")
    points = draws(robust)
    scenario = str(CONFIG_DIR / "scenarios" / "paper_fig4.yaml")

    # One pool for the twelve batches, not one each: 72.9 s against 75.2 s here (the sims are the cost).
    pool = ProcessPoolExecutor(max_workers=2)

    def figures(ctl: str) -> tuple[float, float]:
        """RMS after 10 s on the nominal plant, and its 95th percentile over the robust draws."""
        jobs = [Job(Case(i, ctl, p), str(i), scenario, str(CONFIG_DIR)) for i, p in enumerate([{}, *points])]
        rows = sorted(execute(jobs, 2, pool), key=lambda r: r["case"])
        return score(rows[:1], robust.objective, robust.quantile), score(rows[1:], robust.objective, robust.quantile)

    q = f"p{robust.quantile * 100:g} over {len(points)} draws"
    rows = [
        f"| controller | default: nominal | default: {q} | tuned on the nominal plant ({nominal.trials} trials):"
        f" nominal | ...: {q} | tuned robustly ({robust.trials} trials): nominal | ...: {q} |",
        "|---|---|---|---|---|---|---|",
    ]
    ratios: dict[str, list[float]] = {}
    with pool:
        for name in TUNED:
            cells: list[float] = []
            for spec in (name, f"tuned/paper_fair/{name}", f"tuned/robust_fair/{name}"):
                cells += figures(spec)
            ratios[name] = cells
            rows.append(f"| {name} | " + " | ".join(fmt(x) for x in cells) + " |")
    enh, base = ratios["enhanced_mfac"], ratios["baseline_mfac"]
    rows.append("| baseline / enhanced | " + " | ".join(f"{b / e:.2f}x" for b, e in zip(base, enh, strict=True)) + " |")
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

        def fill(m: re.Match[str], t: str = table) -> str:
            return m.group(1) + t + "\n" + m.group(2)

        text = pattern.sub(fill, text)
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
