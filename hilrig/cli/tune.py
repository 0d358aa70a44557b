"""`hilrig tune TUNE.yaml`: tune each controller on its own, with the same budget and objective (optuna)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="tune each controller on its own, same budget and objective (needs hilrig[tune])")
    p.add_argument("tuning", help="tuning YAML")
    p.add_argument("--trials", type=int, help="trials per controller (default: the YAML's)")
    p.add_argument("--out", help="directory (default: runs/tune-<name>)")
    p.add_argument("--workers", type=int, default=1, help="processes for a robust trial's draws (default 1)")
    p.add_argument(
        "--controller",
        action="append",
        help="tune only this one of the YAML's controllers (repeatable); each keeps the same budget and objective",
    )
    p.add_argument("--campaign", help="judge each trial over this campaign's draws instead of the YAML's (robust)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.campaign.tune import load_tuning, tune
    from hilrig.errors import ConfigError

    t = load_tuning(args.tuning)
    if args.trials is not None:
        if args.trials < 1:
            raise ConfigError(f"--trials {args.trials}: give 1 or more")
        t = t.model_copy(update={"trials": args.trials})
    if args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: give 1 or more")
    if args.controller:
        unknown = [c for c in args.controller if c not in t.controllers]
        if unknown:
            raise ConfigError(
                f"--controller {unknown[0]}: not a controller of {args.tuning}; it tunes {', '.join(t.controllers)}"
            )
        t = t.model_copy(update={"controllers": {c: t.controllers[c] for c in args.controller}})
    if args.campaign is not None:
        campaign = Path(args.campaign).resolve()
        if not campaign.is_file():
            raise ConfigError(f"--campaign {args.campaign}: no such file")
        t = t.model_copy(update={"campaign": str(campaign)})
    out = Path(args.out or Path("runs") / f"tune-{t.name}")

    def progress(ctl: str, n: int, value: float) -> None:
        print(f"hilrig tune: {ctl} trial {n}/{t.trials}: {t.objective} {value:.4f}", file=sys.stderr, flush=True)

    results = tune(t, out, progress, workers=args.workers)
    over = f", the {t.quantile:g} quantile over {t.campaign}" if t.campaign else ""
    print(f"hilrig tune: {t.name}, {t.trials} trials each, objective {t.objective}{over}")
    for r in results:
        params = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.best_params.items())
        print(f"  {r.controller:16s} default {r.default_value:.4f} -> tuned {r.best_value:.4f}  ({params})")
    print(f"  written to {out}/ (tuned configs: {', '.join(f'{r.controller}.yaml' for r in results)})")
    return 0
