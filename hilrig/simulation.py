"""Offline closed loop: plant emulator and controller in one process, in simulated time."""

from __future__ import annotations

from firmware_model import Controller
from hilrig.emulator import PlantEmulator
from hilrig.reference import sample_reference
from hilrig.scenario import Scenario
from hilrig.trace import Trace


def simulate(scenario: Scenario, controller: Controller) -> Trace:
    """Run *scenario* for its duration; sample k's command acts over [k Ts, (k+1) Ts)."""
    n = scenario.steps
    ref = sample_reference(scenario.reference, scenario.sample_time, n + 1)
    emu = PlantEmulator(scenario)
    controller.reset()
    ang, rate, cmd = ref.angle.tolist(), ref.rate.tolist(), ref.command.tolist()
    terms = controller.internals
    rows = []
    for k in range(n):
        s = emu.sample()
        u = controller.step(s.angle, s.rate, ang[k + 1], rate[k + 1])
        rows.append(
            (
                s.t,
                cmd[k],
                ang[k],
                rate[k],
                s.angle,
                s.rate,
                s.true_angle,
                s.true_rate,
                u,
                s.servo_position,
                s.disturbance,
                terms["ppd"],
                terms["dd_hat"],
                terms["observer_error"],
                terms["filtered_error"],
                terms["rate_limited"],
                terms["saturated"],
            )
        )
        emu.apply(u)
    return Trace.from_rows(rows)
