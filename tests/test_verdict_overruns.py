"""The real-time verdict against a controller slow in ways the rig does not plan for, and against a real stall.

Real processes on a real udp_loopback bus. A controller slow on some steps only, burning
or blocking, alone or in bursts, or depending on its own state, is failed on its own
misses: a second run of its law would be fast, and no evidence independent of its timing
shows the host took its time (docs/verdict.md). A process at a real-time priority above
the sentinel's, pinned to the controller's CPU, takes that CPU for a few ms: the misses
inside its spans are the host's. An outside controller is never excused by this host.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import LateController, hilrig_argv, node_pid, run_rig, short_scenario, start, wait_for_frame

from hilrig.verdict.attribution import Cause, RunEvidence, attribute, read_sentinels
from hilrig.verdict.reports import ControllerReport

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)

DEADLINE_S = 0.002
TIMING = {"deadline_s": DEADLINE_S, "max_deadline_misses": 0, "peer_timeout_periods": 1000}
NO_TRACKING = {"max_rmse_after_10s_deg": None}


def _metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text())


def _assert_the_controllers(m: dict) -> None:
    by_cause = m["timing"]["misses_by_cause"]
    misses = m["timing"]["deadline_misses"]
    assert misses >= 5, m["timing"]
    assert sum(by_cause.values()) == misses, by_cause
    assert by_cause["controller"] >= 0.9 * misses, (by_cause, m["timing"]["misses_excused_by"])
    assert m["verdict"] == "fail", m["verdict_reasons"]
    assert any(r.startswith("deadline_misses") for r in m["verdict_reasons"]), m["verdict_reasons"]


def test_overruns_burned_and_blocked_every_few_steps_and_in_bursts_are_the_controllers(tmp_path, udp_bus):
    faults = [
        {"kind": "overrun", "start": 0.0, "duration": 2.0, "every": 20, "extra_ms": 5.0, "how": "burn"},
        {"kind": "overrun", "start": 2.0, "duration": 2.0, "every": 50, "burst": 3, "extra_ms": 4.0, "how": "block"},
    ]
    sc = short_scenario(tmp_path, timing=TIMING, acceptance=NO_TRACKING, faults=faults)
    run_rig(sc, "realtime", udp_bus, tmp_path / "run", "--duration", "4", "--no-monitor", timeout=120)
    m = _metrics(tmp_path / "run")
    _assert_the_controllers(m)
    # Each fault slowed the steps it names (10 single steps, then 4 bursts of 3), and passed its check.
    injected = [f["injected"] for f in m["faults"]]
    assert injected == [10, 12], m["faults"]
    assert all(c["passed"] for c in m["checks"] if c["name"].startswith("fault_")), m["checks"]


#: A law whose cost depends on its own state: it blocks 4 ms whenever its command's fourth
#: decimal is 0 (one step in ten, at no schedule), patched in from outside the tree.
STATEFUL = textwrap.dedent(
    """
    import os, sys, time
    if os.environ.get("HILRIG_TEST_STATEFUL_LAW") and "controller" in sys.argv[1:3]:
        import firmware_model.controller as c
        real = c.Controller.step
        def step(self, angle, rate, ref, ref_rate):
            u = real(self, angle, rate, ref, ref_rate)
            if int(abs(u) * 1e4) % 10 == 0:
                time.sleep(0.004)
            return u
        c.Controller.step = step
    """
)


def test_a_law_slow_depending_on_its_own_state_is_the_controllers(tmp_path, udp_bus):
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(STATEFUL)
    sc = short_scenario(tmp_path, timing=TIMING, acceptance=NO_TRACKING)
    argv = ["run", str(sc), "--mode", "realtime", "--bus", str(udp_bus), "--out", str(tmp_path / "run"), "--quiet"]
    env = {**os.environ, "PYTHONPATH": f"{site}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    env["HILRIG_TEST_STATEFUL_LAW"] = "1"
    subprocess.run(hilrig_argv(*argv, "--duration", "4", "--no-monitor"), env=env, capture_output=True, timeout=120)
    _assert_the_controllers(_metrics(tmp_path / "run"))


#: Takes CPU *cpu* at SCHED_FIFO 60, above the sentinel's 50, for BURST_S at a time, when told to go.
HOG = textwrap.dedent(
    """
    import json, os, resource, sys, time
    cpu, bursts, burst_s, gap_s = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    os.sched_setaffinity(0, {cpu})
    resource.setrlimit(resource.RLIMIT_RTTIME, (200_000, 200_000))  # its own limit: 0.2 s of CPU unblocked
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(60))
    print("ready", flush=True)
    sys.stdin.readline()
    spans = []
    for _ in range(bursts):
        t0 = time.perf_counter()
        while time.perf_counter() < t0 + burst_s:
            pass
        spans.append((t0, time.perf_counter()))
        time.sleep(gap_s)
    print(json.dumps(spans), flush=True)
    """
)
BURSTS, BURST_S = 5, 0.012


def _hog(cpu: int) -> subprocess.Popen[str]:
    p = subprocess.Popen(
        [sys.executable, "-c", HOG, str(cpu), str(BURSTS), str(BURST_S), "0.3"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert p.stdout is not None and p.stdout.readline().strip() == "ready", "a real-time hog needs root"
    return p


def _hogged_run(tmp_path: Path, udp_bus: Path, *extra: str, **timing: object) -> tuple[Path, list[tuple[float, float]]]:
    """A 4 s real-time run whose controller's CPU a real-time hog takes BURSTS times, BURST_S each, mid-run."""
    sc = short_scenario(tmp_path, timing={**TIMING, **timing}, acceptance=NO_TRACKING)
    out = tmp_path / "run"
    argv = ["run", str(sc), "--mode", "realtime", "--bus", str(udp_bus), "--out", str(out), "--duration", "4"]
    run = start([*argv, "--no-monitor", "--quiet", *extra])
    try:
        wait_for_frame(udp_bus, "ServoCommand", peers={"hilrig run": run})
        # The controller's CPU; an outside controller has none here: the one ours would have (pinned_cpu(1)).
        external = "external" in extra
        (cpu,) = {sorted(os.sched_getaffinity(0))[1]} if external else os.sched_getaffinity(node_pid("controller", out))
        hog = _hog(cpu)
        out_text, _ = hog.communicate("go\n", timeout=60)
        spans = [tuple(s) for s in json.loads(out_text)]
    finally:
        _, stderr = run.communicate(timeout=120)
    assert "Traceback" not in stderr, stderr
    return out, spans


@pytest.mark.skipif(os.geteuid() != 0 or len(os.sched_getaffinity(0)) < 2, reason="needs root and two CPUs")
@pytest.mark.parametrize("evidence", ["sentinel", "run_queue"])
def test_a_real_stall_of_the_controllers_cpu_is_still_the_hosts(tmp_path, udp_bus, evidence):
    # With the sentinel pinned beside the controller, its late wakes show the stall; unpinned,
    # it shows nothing of that CPU, and the controller's own run-queue wait is all there is.
    out, spans = _hogged_run(tmp_path, udp_bus, pinned_sentinels=evidence == "sentinel")
    m = _metrics(out)
    ctl = ControllerReport.read(out / "controller.json")
    ev = RunEvidence.read(out, "conductor", m["timing"]["deadline_misses"], ctl, read_sentinels(out))
    causes = np.array(attribute(ev.misses, ev.steps, ev.host, DEADLINE_S, 0.01).causes)
    sent = ev.misses["t_sent"]
    inside = np.zeros(len(sent), dtype=bool)
    for t0, t1 in spans:
        # Its frame came while the hog held the CPU, and it could not have answered in time before it let go.
        inside |= (sent >= t0) & (sent < t1 - DEADLINE_S)
    assert inside.sum() >= BURSTS - 1, (spans, ev.misses)
    assert set(causes[inside]) == {Cause.HOST_STALL}, list(zip(sent[inside], causes[inside], strict=True))
    by = m["timing"]["misses_excused_by"]
    if evidence == "run_queue":  # no sentinel beside it: the kernel's count alone showed each
        assert by["sentinel"] == 0 and by["run_queue"] >= inside.sum(), by
    else:  # the sentinel's late wakes alone show each, without the run-queue count
        steps = np.array(ev.steps)
        steps["runq_s"] = np.nan
        alone = np.array(attribute(ev.misses, steps, ev.host, DEADLINE_S, 0.01).causes)
        assert set(alone[inside]) == {Cause.HOST_STALL}, list(zip(sent[inside], alone[inside], strict=True))


@pytest.mark.skipif(os.geteuid() != 0 or len(os.sched_getaffinity(0)) < 2, reason="needs root and two CPUs")
def test_an_outside_controller_is_not_excused_by_a_stall_of_this_host(tmp_path, udp_bus):
    # A controller ECU on the bus, a period behind on every frame, and the host stalled beside it.
    ecu = LateController(udp_bus, behind=1)
    ecu.start()
    try:
        out, _ = _hogged_run(tmp_path, udp_bus, "--controller-node", "external")
    finally:
        ecu.close()
    m = _metrics(out)
    assert m["timing"]["host_stalls"] >= 1, "the sentinel on the hogged CPU saw it"
    by_cause = m["timing"]["misses_by_cause"]
    assert by_cause["controller"] == m["timing"]["deadline_misses"] > 100, by_cause
    assert m["verdict"] == "fail"
