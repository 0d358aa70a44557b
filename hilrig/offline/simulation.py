"""Offline closed loop: plant emulator and controller in one process, in simulated time."""

from __future__ import annotations

from firmware_model import Controller
from hilrig.core import InProcessLink, PlantLoop, SimulatedClock
from hilrig.model.emulator import PlantEmulator
from hilrig.model.reference import sample_reference
from hilrig.observe.trace import ControllerRow, PlantRow, ReferenceRow, Trace, assemble, columns_of
from hilrig.safety import CommandWatchdog
from hilrig.scenario import Scenario


def simulate(scenario: Scenario, controller: Controller) -> Trace:
    """Run *scenario* for its duration; sample k's command acts over [k Ts, (k+1) Ts).

    The same PlantLoop as the plant node's, with the controller called in process.
    """
    n = scenario.steps
    dt = scenario.sample_time
    controller.reset()
    plant: list[PlantRow] = []
    refs: list[ReferenceRow] = []
    terms: list[ControllerRow] = []
    link = InProcessLink(
        controller,
        sample_reference(scenario.reference, dt, n + 1),
        delay=scenario.timing.transport_delay_s,
        on_reference=refs.append,
        on_controller=terms.append,
    )
    emu = PlantEmulator(scenario)
    loop = PlantLoop(emu, link, CommandWatchdog(scenario.timing.watchdog_s), scenario.failsafe_position, plant.append)
    clock = SimulatedClock(dt)
    for k in range(n):
        loop.step(k, clock.now())
        clock.wait_until((k + 1) * dt)
    return assemble(columns_of(plant), columns_of(refs), columns_of(terms), dt)
