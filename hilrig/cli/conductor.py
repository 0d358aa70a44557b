"""`hilrig conductor SCENARIO.yaml`: the test sequencer node (reference, arming, start and end of a run)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hilrig.cli.busargs import add_binding_arg, add_bus_args, add_consent_args, consent_of, resolve_binding, resolve_bus


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("conductor", help="run a scenario's timeline on a CAN bus: reference, arm, start, stop")
    p.add_argument("scenario")
    add_bus_args(p)
    add_binding_arg(p)
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    p.add_argument("--duration", type=float, help="seconds of the scenario to run (default: all)")
    p.add_argument("--out", default=".", help="directory for its trace share and conductor.json")
    p.add_argument(
        "--controller-watched",
        action="store_true",
        help="the controller is a process of this host whose death is signalled (hilrig run sets this):"
        " a live controller's silence is held up to timing.peer_stall_s instead of lost at 3 periods",
    )
    p.add_argument(
        "--supervised",
        action="store_true",
        help="hilrig run sets this: the run's verdict is its own to print and exit on; on its own the conductor"
        " prints the verdict it judged from the bus and exits 0 (pass), 1 (fail) or 5 (inconclusive)",
    )
    add_consent_args(p)
    # hilrig run has probed the bus and had the operator's consent before it starts this node.
    p.add_argument("--authorized", action="store_true", help=argparse.SUPPRESS)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hilrig.cli.validate import steps_for
    from hilrig.errors import EXIT_OK
    from hilrig.nodes.conductor import ConductorNode, run_conductor
    from hilrig.nodes.process import install_signal_handlers
    from hilrig.scenario import load_scenario

    install_signal_handlers()
    sc = load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bus, binding = resolve_bus(args).config, resolve_binding(args)
    if not args.authorized:
        # On its own, the conductor arms whatever is on the bus: the same gate as hilrig run's.
        from hilrig.rig.arming import Plan, authorize
        from hilrig.scenario import build_controller

        authorize(Plan.of(sc, bus, binding, args.binding, build_controller(sc)), consent_of(args))
    node = ConductorNode(
        sc, bus, args.mode, out, steps_for(sc, args.duration), watched=args.controller_watched, binding=binding
    )
    code = run_conductor(node)
    if args.supervised or code != EXIT_OK:
        return code  # a run that did not end as planned says why in its own exit code
    r = node.report
    print(f"hilrig conductor: {sc.name}, {args.mode}, {r.steps} of {r.steps_planned} steps; written to {out}/")
    for c in r.checks:
        print(f"  [{c.verdict}] {c.name}: {c.detail}")
    print(f"  {r.verdict.upper()} (the conductor's verdict, from the bus)")
    return node.exit_code
