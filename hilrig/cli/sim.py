"""`hilrig sim SCENARIO.yaml`: plant and controller in one process, in simulated time."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from hilrig.run.summary import print_tracking


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="run a scenario offline, in simulated time")
    p.add_argument("scenario", help="scenario YAML")
    p.add_argument("--controller", help="controller name under configs/controllers or a YAML path")
    p.add_argument("--out", help="run directory (default: runs/sim-<scenario>)")
    p.add_argument("--no-figure", action="store_true", help="skip the PNG figure")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.observe.metrics import tracking_metrics
    from hilrig.offline.simulation import simulate
    from hilrig.run import rundir
    from hilrig.scenario import build_controller, load_scenario

    scenario = load_scenario(args.scenario)
    controller = build_controller(scenario, args.controller)
    out = rundir.prepare(args.out or Path("runs") / f"sim-{scenario.name}")
    t0 = time.perf_counter()
    trace = simulate(scenario, controller)
    elapsed = time.perf_counter() - t0
    metrics: dict[str, Any] = {
        "mode": "offline",
        "controller": controller.type_name,
        "tracking": tracking_metrics(trace),
        "wall_time_s": elapsed,
    }
    rundir.write_config(out, rundir.resolved_config(scenario, controller))
    trace.write_csv(out / "trace.csv")
    rundir.write_metrics(out, metrics)
    if not args.no_figure:
        from hilrig.observe.figure import plot_run

        plot_run(trace, out / "figure.png", f"{scenario.name}: {controller.type_name}")
    print(f"hilrig sim: {scenario.name} with {controller.type_name}, {len(trace)} steps in {elapsed * 1000:.0f} ms")
    print_tracking(metrics["tracking"])
    print(f"  written to {out}/")
    return 0
