"""The operator's step before a run arms a real bus: which buses are real, the probe, the consent.

A bus is virtual when nothing on it can move a servo: python-can's ``virtual``, hilrig's
``udp_loopback``, ``udp_multicast``, or a SocketCAN link whose rtnetlink kind is ``vcan``
(``ip -details -json link``: a real adapter's kind is ``can``; vxcan, which hands a
container a real bus, is real).
Anything else is real, and so is a bus whose config says ``real_rig: true`` (a UDP bus a
gateway bridges to a rig). What cannot be told is real: the rule fails closed.

On a real bus the run's conductor arms only after the listen-only probe passes and the
operator consents: ``--yes``, or typing ``arm`` at a terminal that was shown the bus, the
binding and the controller's limits. Without either, it refuses (exit 2).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from firmware_model.controller import Controller
from firmware_model.failsafe import FailsafeConfig
from hilrig.bus import BusConfig
from hilrig.errors import HilrigError
from hilrig.protocol.binding import Binding, hilrig_binding

if TYPE_CHECKING:
    from hilrig.scenario import Scenario

#: Interfaces that cannot reach a servo, whatever their channel.
VIRTUAL_INTERFACES = frozenset({"virtual", "udp_loopback", "udp_multicast"})
#: rtnetlink link kinds of SocketCAN's virtual devices. Not vxcan: it is how a container is
#: handed a real bus (a vxcan pair and a cangw route to can0). A vcan that cangw routes to a
#: real adapter is real too: its bus config says so with real_rig: true.
VIRTUAL_LINK_KINDS = frozenset({"vcan"})
#: How long the run's probe listens before it arms (hilrig arm's too).
PROBE_S = 2.0
#: What the operator types at the prompt to arm; anything else refuses.
CONSENT_WORD = "arm"

#: Asks the operator a question and returns the answer; None where there is no terminal.
Ask = Callable[[str], str]


class ArmingRefused(HilrigError):
    """A run that may not arm the bus it is on; the message names the flag or key to change."""


@dataclass(frozen=True)
class Reach:
    """Whether a bus can reach a servo, and why the rule says so."""

    real: bool
    why: str


def link_kind(channel: str) -> str | None:
    """The rtnetlink kind of network link *channel* (``vcan``, ``can``, ...), or None when it has none or is unknown."""
    ip = shutil.which("ip")
    if ip is None:
        return None
    try:
        out = subprocess.run(
            [ip, "-details", "-json", "link", "show", "dev", channel], capture_output=True, text=True, timeout=10
        )
        links = json.loads(out.stdout) if out.returncode == 0 else []
        kind = links[0]["linkinfo"]["info_kind"]
    except (OSError, subprocess.TimeoutExpired, ValueError, LookupError, TypeError, AttributeError):
        return None  # no such link, no kind, or output not as iproute2 writes it: cannot be told
    return kind if isinstance(kind, str) else None


def bus_reach(cfg: BusConfig, kind_of: Callable[[str], str | None] = link_kind) -> Reach:
    """Whether *cfg* is a real bus (see the module's docstring); *kind_of* tells a SocketCAN link's kind."""
    name = f"{cfg.interface} {cfg.channel or ''}".strip()
    if cfg.real_rig:
        return Reach(True, f"{name}: its config says real_rig: true")
    if cfg.interface in VIRTUAL_INTERFACES:
        return Reach(False, f"{name}: a virtual interface")
    if cfg.interface == "socketcan" and cfg.channel:
        kind = kind_of(cfg.channel)
        if kind in VIRTUAL_LINK_KINDS:
            return Reach(False, f"{name}: a {kind} link")
        return Reach(True, f"{name}: link kind {kind or 'unknown'}, not vcan")
    return Reach(True, f"{name}: an adapter's interface")


@dataclass(frozen=True)
class Plan:
    """What a run is about to do on its bus: what the gate judges and what the operator is shown."""

    bus: BusConfig
    binding: Binding
    binding_name: str
    controller: Controller | None  # None: an outside controller
    sample_time: float
    guard: FailsafeConfig
    plant: str = "external"  # "emulator": hilrig's own platform emulator joins the bus
    dry_run: bool = False

    @classmethod
    def of(
        cls,
        sc: Scenario,
        bus: BusConfig,
        binding: Binding | None,
        binding_name: str | None,
        controller: Controller | None,
        **roles: Any,
    ) -> Plan:
        """The plan of a run of scenario *sc*; *binding* None (and *binding_name*) for hilrig's own DBC."""
        return cls(
            bus=bus,
            binding=binding or hilrig_binding(),
            binding_name=binding_name or "hilrig's own DBC",
            controller=controller,
            sample_time=sc.sample_time,
            guard=sc.guard,
            **roles,
        )


@dataclass(frozen=True)
class Consent:
    """The operator's say: ``--yes``, ``--emulator-on-real-bus``, and a terminal to ask (None: none)."""

    yes: bool = False
    emulator_on_real_bus: bool = False
    ask: Ask | None = None


def terminal_ask() -> Ask | None:
    """A prompt on this process's terminal, or None when stdin is not one."""
    if not sys.stdin.isatty():
        return None

    def ask(text: str) -> str:
        print(text, end="", file=sys.stderr, flush=True)
        try:
            return sys.stdin.readline()
        except (OSError, KeyboardInterrupt):
            return ""

    return ask


def limits_text(controller: Controller | None) -> str:
    """The controller's output limits and rate bound, as the operator is shown them."""
    if controller is None:
        return "an outside controller's own limits (hilrig's do not apply)"
    name = controller.type_name
    lo, hi = controller.config.output_limits
    bound = getattr(controller.config, "rate_bound", None)
    rate = (
        f"rate bound {bound:g} deg a step ({bound / controller.sample_time:g} deg/s)"
        if bound is not None
        else "no rate bound"
    )
    return f"{name}: servo command [{lo:g}, {hi:g}] deg, {rate}"


def prompt_text(plan: Plan, reach: Reach) -> str:
    cfg = plan.bus
    return (
        f"hilrig: about to ARM: {reach.why}, {cfg.bitrate / 1000:g} kbit/s\n"
        f"  binding: {plan.binding_name} ({plan.binding.dbc_path.name})\n"
        f"  controller: {limits_text(plan.controller)}\n"
        f"  the servo may move once armed. Type {CONSENT_WORD!r} to arm, anything else to stop: "
    )


def check_emulator(reach: Reach, consent: Consent) -> None:
    """Refuse hilrig's plant emulator on a real bus unless the operator said it is a bench."""
    if reach.real and not consent.emulator_on_real_bus:
        raise ArmingRefused(
            f"--plant emulator on a real bus ({reach.why}): the emulator's sensor frames would sit beside a real"
            " platform's. Use a virtual bus, or give --emulator-on-real-bus for a bench with no platform on it"
        )


def authorize(plan: Plan, consent: Consent, reach: Reach | None = None) -> Reach:
    """Refuse (ArmingRefused) unless *plan* may arm its bus; the reach it judged, when it may.

    Order: the static refusals first, then the consent's source (so that a run with no way
    to consent refuses before it listens), then the probe, then the consent itself.
    """
    reach = reach or bus_reach(plan.bus)
    if not reach.real:
        return reach
    if plan.plant == "emulator":
        check_emulator(reach, consent)
    if plan.dry_run:
        # It commands nothing (the controller sends DryRunCommand frames only); but a bench's
        # emulator must still find no platform there.
        if plan.plant == "emulator":
            _probe(plan)
        return reach
    confirm(plan, consent, reach)
    return reach


def confirm(plan: Plan, consent: Consent, reach: Reach, probe: bool = True) -> None:
    """The operator's step: a way to consent, then the probe (unless *probe* is False), then the consent."""
    if not consent.yes and consent.ask is None:
        raise ArmingRefused(
            f"not arming ({reach.why}) without the operator: repeat with --yes, or run it from a terminal to confirm"
        )
    if probe:
        _probe(plan)
    if not consent.yes:
        assert consent.ask is not None
        answer = consent.ask(prompt_text(plan, reach)).strip().lower()
        if answer != CONSENT_WORD:
            raise ArmingRefused(f"not arming: the operator answered {answer!r}, not {CONSENT_WORD!r}")


def _probe(plan: Plan) -> None:
    from hilrig.rig.probe import probe_bus

    findings = probe_bus(
        plan.bus, plan.sample_time, plan.guard, PROBE_S, plan.binding, platform=plan.plant == "external"
    )
    failed = [f for f in findings if not f.ok]
    if failed:
        lines = "; ".join(f"{f.name}: {f.detail} (fix: {f.fix})" for f in failed)
        raise ArmingRefused(f"not arming: the probe of the bus failed: {lines}")
