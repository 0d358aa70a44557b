"""A controller the host keeps stopping: its misses are the host's, and the run is never failed for them.

The controller's process is stopped (SIGSTOP) for 3 to 15 ms, every 0.2 s on average, as a
vCPU taken away stops it: these hosts stall a process 1 to 10 ms dozens of times a
minute, and one CI run here had 65 deadline misses of the host's in 12 s. The stalls are
real (the process does not run), made on purpose so that the verdict can be tested on any
host, not only on a noisy one. The sentinels see none of them: the controller's own
measures (its frame queued, its step preempted) must say where the time went.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import signal
import threading
from pathlib import Path
from types import TracebackType

from helpers import short_scenario
from test_rig_processes import node_pid, start, wait_for_frame

CYCLES = 400  # 4 s at 100 Hz
MISS_LIMIT = CYCLES // 100


class Staller:
    """Stop process *pid* for random spans, from a background thread; seeded, so each run stalls alike."""

    def __init__(self, pid: int, mean_gap_s: float = 0.2, span_s: tuple[float, float] = (0.003, 0.015)) -> None:
        self.pid = pid
        self.mean_gap_s, self.span_s = mean_gap_s, span_s
        self.stalls = 0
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
            try:
                self._done.wait(self._rng.uniform(*self.span_s))
            finally:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(self.pid, signal.SIGCONT)
            self.stalls += 1


def stalled_run(tmp_path: Path, udp_bus: Path, *extra: str, **timing: float) -> tuple[dict, int]:
    """A 4 s real-time run with its controller stalled from the run's start: its metrics and the stalls made."""
    sc = short_scenario(
        tmp_path,
        timing={"deadline_s": 0.004, "max_deadline_misses": MISS_LIMIT, **timing},
        acceptance={"max_rmse_after_10s_deg": None},
    )
    out = tmp_path / "run"
    argv = ["run", str(sc), "--mode", "realtime", "--bus", str(udp_bus), "--out", str(out), "--duration", "4"]
    run = start([*argv, "--no-monitor", "--quiet", *extra])
    wait_for_frame(udp_bus, "ServoCommand", peers={"hilrig run": run})
    with Staller(node_pid("controller", out)) as staller:
        _, stderr = run.communicate(timeout=120)
    assert "Traceback" not in stderr, stderr
    return json.loads((out / "metrics.json").read_text()), staller.stalls


def test_a_controller_the_host_keeps_stopping_is_never_failed_for_it(tmp_path, udp_bus):
    m, stalls = stalled_run(tmp_path, udp_bus)
    assert stalls >= 5, stalls
    by_cause = m["timing"]["misses_by_cause"]
    # The stalls cost deadlines (a 15 ms stop is past a 4 ms one), and each is the host's.
    assert by_cause["host_stall"] >= 1, by_cause
    assert by_cause["controller"] + by_cause["transport"] <= MISS_LIMIT, by_cause
    assert m["verdict"] in ("pass", "inconclusive"), m["checks"]
    assert m["timing"]["cycles"] == CYCLES


def test_a_slow_controller_the_host_keeps_stopping_still_fails_on_its_own_misses(tmp_path, udp_bus):
    # 6 ms of CPU a step against a 4 ms deadline: every cycle is missed, stalls or not.
    # Late on every cycle: the plant would call it lost after 3 (peer_timeout_periods), so
    # that is raised here to let the run go on and count (as tests/test_rig_realtime.py does).
    m, stalls = stalled_run(tmp_path, udp_bus, "--slow-ms", "6", peer_timeout_periods=1000)
    assert stalls >= 5, stalls
    assert m["verdict"] == "fail", m["checks"]
    by_cause = m["timing"]["misses_by_cause"]
    assert by_cause["controller"] > CYCLES * 0.9, by_cause
