"""`hilrig run SCENARIO.yaml`: the whole rig, plant + controller + logger, as separate processes."""

from __future__ import annotations

import argparse
from pathlib import Path

from hilrig.cli.busargs import add_binding_arg, add_bus_args, add_consent_args, consent_of, resolve_bus
from hilrig.cli.viewer_args import add_viewer_args, viewer_spec


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run the rig: plant, controller and logger over CAN")
    p.add_argument("scenario")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    p.add_argument("--duration", type=float, help="seconds of the scenario to run (default: all)")
    p.add_argument("--controller", help="controller name or YAML path (default: the scenario's)")
    p.add_argument("--out", help="run directory (default: runs/<scenario>-<mode>)")
    p.add_argument("--junit", help="also write the checks as JUnit XML")
    p.add_argument("--slow-ms", type=float, default=0.0, help="fault injection: slow the controller by this much")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--no-monitor", action="store_true", help="do not start the Rerun monitor node")
    p.add_argument(
        "--plant",
        choices=["emulator", "external"],
        default="emulator",
        help="external: drive an outside platform already on the bus (a real rig, another emulator); real time only",
    )
    p.add_argument(
        "--controller-node",
        choices=["internal", "external"],
        default="internal",
        help="external: test a controller ECU already on the bus against the emulator (classic HIL)",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="real time: the controller computes and logs every command and sends none (DryRunCommand instead)",
    )
    p.add_argument(
        "--rerun-inconclusive",
        type=int,
        default=0,
        metavar="N",
        help="real time: run an inconclusive run again, up to N times, keeping each attempt's directory",
    )
    add_consent_args(p, emulator=True)
    add_viewer_args(p, default="auto")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from hilrig.cli.validate import steps_for
    from hilrig.errors import ConfigError
    from hilrig.nodes.process import install_signal_handlers
    from hilrig.run.attempts import run_attempts
    from hilrig.run.supervisor import Orchestrator, RunOptions
    from hilrig.scenario import load_scenario, resolve_scenario_path

    if args.rerun_inconclusive < 0:
        raise ConfigError(f"--rerun-inconclusive {args.rerun_inconclusive}: give a number of runs, 0 or more")
    if args.rerun_inconclusive and args.mode != "realtime":
        raise ConfigError("--rerun-inconclusive: only a real-time run can be inconclusive; add --mode realtime")
    install_signal_handlers()
    sc = load_scenario(args.scenario)
    name = sc.name
    steps_for(sc, args.duration)
    opts = RunOptions(
        scenario=resolve_scenario_path(args.scenario).resolve(),
        bus=resolve_bus(args, isolated=True),
        mode=args.mode,
        duration=args.duration,
        controller=args.controller,
        out=Path(args.out or f"runs/{name}-{args.mode}"),
        junit=Path(args.junit) if args.junit else None,
        slow_ms=args.slow_ms,
        quiet=args.quiet,
        viewer=viewer_spec(args),
        monitor=not args.no_monitor,
        plant=args.plant,
        controller_node=args.controller_node,
        dry_run=args.dry_run,
        binding=Path(args.binding) if args.binding else None,
        consent=consent_of(args),
    )
    return run_attempts(
        lambda out: Orchestrator(dataclasses.replace(opts, out=out)).run(), opts.out, args.rerun_inconclusive
    )
