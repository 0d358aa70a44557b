"""Checks on command-line values that the parser alone cannot make, with messages that say the fix."""

from __future__ import annotations

from hilrig.errors import ConfigError
from hilrig.scenario import Scenario


def steps_for(sc: Scenario, duration: float | None) -> int | None:
    """The steps of `--duration`, or None for the whole scenario. A run of no steps is an error."""
    if duration is None:
        return None
    steps = round(duration / sc.sample_time)
    if steps < 1:
        raise ConfigError(
            f"--duration {duration:g} is shorter than one sample ({sc.sample_time:g} s): give at least"
            f" {sc.sample_time:g} s, or leave it out to run the whole scenario ({sc.duration:g} s)"
        )
    return steps
