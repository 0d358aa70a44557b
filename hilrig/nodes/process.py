"""What every node process does as a process: stop on a signal, and say when it is ready.

Light on purpose (the standard library only): the stall sentinel, which imports nothing
heavy, uses it as the bus nodes do.
"""

from __future__ import annotations

import signal
from types import FrameType


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: stop, flush and exit (the nodes' `finally` blocks do)."""


def install_signal_handlers() -> None:
    def handler(signum: int, frame: FrameType | None) -> None:
        # The first one stops the node; a second (a Ctrl-C reaches the whole group, and the
        # supervisor's SIGTERM follows) must not cut its flush and report short.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise Interrupted(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def announce_ready(name: str) -> None:
    """Tell a parent `hilrig run` that this node is ready (a bus node: its bus is open)."""
    print(f"READY {name}", flush=True)
