"""A controller stopped by a signal, again and again: its misses are its own, not the host's.

The controller's process is stopped (SIGSTOP) for 3 to 15 ms, every 0.2 s on average. A
stopped process is not waiting for a CPU, and no sentinel sees it: nothing independent of
the controller shows the host took its time, so the rule (docs/verdict.md) does not excuse
it. A controller's own measures of where its time went are not evidence.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

import numpy as np
import pytest
from helpers import node_pid, short_scenario, start, wait_for_frame

from hilrig.verdict.attribution import Cause, RunEvidence, attribute, read_sentinels
from hilrig.verdict.reports import ControllerReport

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

CYCLES = 400  # 4 s at 100 Hz
PERIOD_S, DEADLINE_S = 0.01, 0.004
MISS_LIMIT = CYCLES // 100


class Staller:
    """Stop process *pid* for random spans, from a background thread; seeded, so each run stalls alike."""

    def __init__(self, pid: int, mean_gap_s: float = 0.2, span_s: tuple[float, float] = (0.003, 0.015)) -> None:
        self.pid = pid
        self.mean_gap_s, self.span_s = mean_gap_s, span_s
        self.spans: list[float] = []  # each stop it made, how long
        self.stops: list[tuple[float, float]] = []  # each stop's start and end, host monotonic clock
        self._rng = random.Random(1)
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> Staller:
        self._thread.start()
        return self

    def __exit__(self, *exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self._done.set()
        self._thread.join()

    def _run(self) -> None:
        # Event.wait is the stall's own length and the gap between stalls, not a wait for something.
        while not self._done.wait(self._rng.expovariate(1.0 / self.mean_gap_s)):
            try:
                os.kill(self.pid, signal.SIGSTOP)
            except ProcessLookupError:
                return  # the run is over
            t0 = time.perf_counter()
            span = self._rng.uniform(*self.span_s)
            try:
                self._done.wait(span)
            finally:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(self.pid, signal.SIGCONT)
            self.spans.append(span)
            self.stops.append((t0, time.perf_counter()))

    @property
    def stalls(self) -> int:
        return len(self.spans)


@dataclass(frozen=True)
class StalledRun:
    metrics: dict  # the run's metrics.json
    staller: Staller  # the stops it made


def stalled_run(tmp_path: Path, udp_bus: Path, *extra: str, **timing: float) -> StalledRun:
    """A 4 s real-time run with its controller stalled from the run's start."""
    sc = short_scenario(
        tmp_path,
        timing={"deadline_s": DEADLINE_S, "max_deadline_misses": MISS_LIMIT, **timing},
        acceptance={"max_rmse_after_10s_deg": None},
    )
    out = tmp_path / "run"
    argv = ["run", str(sc), "--mode", "realtime", "--bus", str(udp_bus), "--out", str(out), "--duration", "4"]
    run = start([*argv, "--no-monitor", "--quiet", *extra])
    wait_for_frame(udp_bus, "ServoCommand", peers={"hilrig run": run})
    with Staller(node_pid("controller", out)) as staller:
        _, stderr = run.communicate(timeout=120)
    assert "Traceback" not in stderr, stderr
    return StalledRun(json.loads((out / "metrics.json").read_text()), staller)


def test_a_controller_stopped_by_a_signal_is_not_excused_as_a_host_stall(tmp_path, udp_bus):
    run = stalled_run(tmp_path, udp_bus)
    m = run.metrics
    assert run.staller.stalls >= 5, run.staller.spans
    by_cause = m["timing"]["misses_by_cause"]
    # The stops cost deadlines (a 15 ms stop is past a 4 ms one), and they are the controller's:
    # only a miss that a real stall of the host explains (this host has them: the sentinel on
    # the controller's CPU saw each) may be the host's.
    assert by_cause["controller"] >= 1, by_cause
    # Each miss whose frame came while the controller was stopped, and too late in the stop to be
    # answered in time after it: the controller's, but where a real stall of the host coincided.
    out = tmp_path / "run"
    ctl = ControllerReport.read(out / "controller.json")
    ev = RunEvidence.read(out, "conductor", m["timing"]["deadline_misses"], ctl, read_sentinels(out))
    causes = np.array(attribute(ev.misses, ev.steps, ev.host, DEADLINE_S, PERIOD_S).causes)
    sent = ev.misses["t_sent"]
    stopped = np.zeros(len(sent), dtype=bool)
    for t0, t1 in run.staller.stops:
        stopped |= (sent >= t0) & (sent < t1 - DEADLINE_S)
    assert stopped.sum() >= 1, (run.staller.stops, sent)
    assert (causes[stopped] == Cause.CONTROLLER).mean() >= 0.9, list(zip(sent[stopped], causes[stopped], strict=True))
    assert sum(by_cause.values()) == m["timing"]["deadline_misses"], by_cause
    assert m["timing"]["cycles"] == CYCLES


def test_a_slow_controller_the_host_keeps_stopping_still_fails_on_its_own_misses(tmp_path, udp_bus):
    # 6 ms of CPU a step against a 4 ms deadline: every cycle is missed, stalls or not.
    # Late on every cycle: the plant would call it lost after 3 (peer_timeout_periods), so
    # that is raised here to let the run go on and count (as tests/test_rig_realtime.py does).
    run = stalled_run(tmp_path, udp_bus, "--slow-ms", "6", peer_timeout_periods=1000)
    m = run.metrics
    assert run.staller.stalls >= 5, run.staller.spans
    assert m["verdict"] == "fail", m["checks"]
    by_cause = m["timing"]["misses_by_cause"]
    assert by_cause["transport"] == 0 and sum(by_cause.values()) == m["timing"]["deadline_misses"], by_cause
    # Stopped or not, its law's 6 ms is its own: at least 90 % of its misses are the controller's.
    assert by_cause["controller"] >= 0.9 * m["timing"]["deadline_misses"], (by_cause, m["timing"]["misses_excused_by"])
