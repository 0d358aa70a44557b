"""Offline closed loop: plant emulator and controller in one process, in simulated time."""

from __future__ import annotations

from collections.abc import Callable

from firmware_model import Controller
from firmware_model.failsafe import InputGuard
from hilrig.core import InProcessLink, PlantLoop, SimulatedClock
from hilrig.faults.inject import FaultBook, FrameFaultPair, PlatformFaults
from hilrig.faults.spec import Owner
from hilrig.model.emulator import PlantEmulator
from hilrig.model.reference import sample_reference
from hilrig.observe.trace import ControllerRow, PlantRow, ReferenceRow, Trace, assemble, columns_of
from hilrig.protocol import Codec
from hilrig.safety import CommandWatchdog
from hilrig.scenario import Scenario


def simulate(
    scenario: Scenario,
    controller: Controller,
    guarded: bool = True,
    on_guard: Callable[[InputGuard], None] | None = None,
) -> Trace:
    """Run *scenario* for its duration; sample k's command acts over [k Ts, (k+1) Ts).

    The same PlantLoop as the plant node's, with the controller called in process, behind
    its input guard as on the rig. *guarded* False runs the bare law, as the paper prints
    it: the reproduction's tables show a diverging law diverge (thousands of degrees)
    where the guard would stop it at its implausibility limit and latch the failsafe.
    *on_guard* is handed the guard at the end, to read its counts (tools/frozen_false_alarms.py).
    """
    n = scenario.steps
    dt = scenario.sample_time
    controller.reset()
    plant: list[PlantRow] = []
    refs: list[ReferenceRow] = []
    terms: list[ControllerRow] = []
    emu = PlantEmulator(scenario)
    plant_faults, controller_faults = (
        FaultBook(Owner.PLANT, scenario.faults),
        FaultBook(Owner.CONTROLLER, scenario.faults),
    )
    plant_faults.schedule_all(dt)
    codec = Codec() if scenario.faults else None  # the DBC: frames to fault, and the signals' ranges
    controller_faults.schedule_all(dt)
    link = InProcessLink(
        controller,
        sample_reference(scenario.reference, dt, n + 1),
        delay=scenario.timing.transport_delay_s,
        on_reference=refs.append,
        on_controller=terms.append,
        guard=scenario.guard if guarded else None,
        frames=FrameFaultPair(plant_faults, controller_faults, codec) if codec is not None else None,
    )
    platform = PlatformFaults(plant_faults, emu.servo, codec) if codec is not None else None
    loop = PlantLoop(
        emu,
        link,
        CommandWatchdog(scenario.timing.watchdog_s),
        scenario.failsafe_position,
        plant.append,
        faults=platform,
    )
    loop.arm(0.0)
    clock = SimulatedClock(dt)
    for k in range(n):
        loop.step(k, clock.now())
        clock.wait_until((k + 1) * dt)
    if on_guard is not None and link.guard is not None:
        on_guard(link.guard)
    return assemble(columns_of(plant), columns_of(refs), columns_of(terms), dt)
