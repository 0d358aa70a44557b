"""The one rule for a report's lists of events: the first ones are kept, the rest counted.

Light on purpose (the standard library only): the stall sentinel keeps its stalls by it.
"""

from __future__ import annotations

from typing import TypeVar

from hilrig.verdict.evidence import EventFile

#: Events kept per report at most, so that memory stays bounded on a long, bad run.
MAX_EVENTS = 10_000

_E = TypeVar("_E")


def keep(events: list[_E], event: _E, limit: int | None = None, file: EventFile | None = None) -> bool:
    """Add *event* to one of a report's lists of events unless it holds *limit* (MAX_EVENTS) already.

    The one rule for every such list (misses, slow steps, late wakes, guard changes, the
    conductor's held silences, a sentinel's stalls): the first events are kept, the rest
    are counted where the report counts them. Returns whether it was kept. Every event
    goes to *file* as well, kept or not (hilrig.verdict.evidence): the lists a verdict is
    judged on are read whole from there.
    """
    if file is not None:
        file.add(event)
    if len(events) >= (MAX_EVENTS if limit is None else limit):
        return False
    events.append(event)
    return True
