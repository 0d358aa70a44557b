"""Every event a verdict is judged on reaches its evidence file, and attribution reads them all.

A report keeps its first MAX_EVENTS of each list; the hour at 1 kHz attributed 4 804 of its
487 267 misses from them. The files (hilrig.nodes.evidence) keep every event, are read
whole, and are judged in batches that must give the same causes as the whole lists.
"""

import math
import random

import pytest
from pydantic import BaseModel

from hilrig.errors import EvidenceError
from hilrig.nodes.bounded import MAX_EVENTS, keep
from hilrig.nodes.evidence import BUFFER_BYTES, EventFile, Layout, event_file, values_of
from hilrig.nodes.reports import LATE_WAKES, MISSES, SLOW_STEPS, DeadlineMiss, LateWake, SlowStep, layout_of
from hilrig.nodes.sentinel import STALLS
from hilrig.run.attribution import (
    Cause,
    Evidence,
    Stall,
    attribute,
    attribute_evidence,
    read_events,
)
from hilrig.run.checks import Verdict, deadline_check

DEADLINE = 0.001


def _slow(step: int, t_rx: float, compute: float, queued: float = 0.0, cpu: float | None = None) -> SlowStep:
    return SlowStep(step=step & 0xFF, t_rx=t_rx, compute_s=compute, queued_s=queued, cpu_s=cpu)


def test_a_slow_step_comes_back_from_its_file_as_it_went_in_none_included(tmp_path):
    f = event_file(tmp_path, "controller", SLOW_STEPS)
    assert f is not None
    steps = [_slow(3, 10.0, 0.0007, queued=0.0002, cpu=0.0003), _slow(4, 10.001, 0.0009)]  # cpu_s None
    for s in steps:
        f.add(s)
    f.close()
    f.close()  # idempotent, as the nodes' close() may run twice
    f.add(steps[0])  # past its close: dropped, not an error
    back = read_events(SLOW_STEPS.path(tmp_path, "controller"), SLOW_STEPS)
    assert back is not None and len(back) == 2
    ev = Evidence.read(_misses_file(tmp_path, []), "conductor")
    assert ev is not None and len(ev.slow) == 2
    assert math.isnan(back["cpu_s"][1]) and back["cpu_s"][0] == pytest.approx(0.0003)


def test_a_file_cut_short_by_a_kill_reads_up_to_its_last_whole_record(tmp_path):
    path = MISSES.path(tmp_path, "conductor")
    f = EventFile(path, MISSES, values_of(MISSES))
    for k in range(5):
        f.add(DeadlineMiss(step=k, t_sent=float(k), latency_s=None, wake_late_s=0.0))
    f.close()
    whole = path.read_bytes()
    path.write_bytes(whole[: len(whole) - 7])  # the last record half written
    back = read_events(path, MISSES)
    assert back is not None and back["step"].tolist() == [0, 1, 2, 3]
    assert read_events(tmp_path / "no-such.bin", MISSES) is None


def test_what_a_kill_can_lose_is_what_its_buffer_held(tmp_path):
    # Written out in blocks of BUFFER_BYTES: an event older than one block is on disk while the node still runs.
    f = event_file(tmp_path, "plant", LATE_WAKES)
    assert f is not None
    n = BUFFER_BYTES // LATE_WAKES.record.size + 10
    for k in range(n):
        f.add(LateWake(step=k, t=float(k), woke_s=0.002, late_s=0.003))
    on_disk = read_events(LATE_WAKES.path(tmp_path, "plant"), LATE_WAKES)
    assert on_disk is not None and len(on_disk) >= n - BUFFER_BYTES // LATE_WAKES.record.size
    f.close()


def test_a_field_no_record_can_hold_is_refused_by_name():
    class Odd(BaseModel):
        step: int
        label: str

    with pytest.raises(TypeError, match=r"Odd\.label"):
        layout_of(Odd, "odd")


def _misses_file(run_dir, misses):
    f = event_file(run_dir, "conductor", MISSES)
    assert f is not None
    for m in misses:
        f.add(m)
    f.close()
    return run_dir


def _write(run_dir, misses, slow, stalls, wakes=()):
    _misses_file(run_dir, misses)
    for node, layout, events in (("controller", SLOW_STEPS, slow), ("plant", LATE_WAKES, wakes)):
        f = event_file(run_dir, node, layout)
        assert f is not None
        for e in events:
            f.add(e)
        f.close()
    f = EventFile(STALLS.path(run_dir, "sentinel-cpu0"), STALLS, tuple)
    for s in stalls:
        f.add((s.t, s.late))
    f.close()


def _random_run(seed: int, n: int):
    """Misses of every cause, slow steps whose 8-bit steps repeat, and stalls short and long, in a run of *n* steps."""
    rnd = random.Random(seed)
    misses, slow, stalls = [], [], []
    for k in range(n):
        t = 100.0 + k * 0.001
        if rnd.random() < 0.5:
            slow.append(
                _slow(k, t + rnd.uniform(0, 0.002), rnd.uniform(0, 0.002), queued=rnd.uniform(0, 0.0015), cpu=None)
            )
        if rnd.random() < 0.3:
            misses.append(DeadlineMiss(step=k, t_sent=t, latency_s=rnd.choice([None, 0.0015]), wake_late_s=0.0))
        if rnd.random() < 0.05:
            stalls.append(Stall(t + rnd.uniform(-0.001, 0.001), rnd.choice([0.0015, 0.004, 0.15])))
    return misses, slow, stalls


@pytest.mark.parametrize("batch", [1, 7, 256, 10_000])
def test_judged_in_batches_from_the_files_each_miss_has_the_cause_the_whole_lists_give(tmp_path, batch):
    misses, slow, stalls = _random_run(seed=batch, n=3000)
    wakes = [LateWake(step=k, t=100.0 + k * 0.001, woke_s=0.0015, late_s=0.002) for k in range(0, 3000, 97)]
    _write(tmp_path, misses, slow, stalls, wakes)
    ev = Evidence.read(tmp_path, "conductor")
    assert ev is not None and ev.sentinel_stalls == len(stalls)
    whole = attribute(misses, slow, stalls + [Stall(w.t, w.late_s) for w in wakes], DEADLINE)
    batched = attribute_evidence(ev, DEADLINE, batch=batch)
    # In the order they were sent (the misses here are), the very same causes, one by one.
    assert batched.causes == whole.causes
    assert {c for c in whole.causes} == set(Cause), "the run must exercise every cause"


def test_a_run_longer_than_its_reports_keep_has_every_miss_attributed(tmp_path):
    # Through keep(), as the nodes call it: a report stops at MAX_EVENTS, its file does not.
    # The controller's list fills first, with steps that took a fifth of the deadline (a
    # 1 kHz run here had one step in three recorded slow); its slow steps come after.
    n = MAX_EVENTS + 2500
    kept: list[DeadlineMiss] = []
    kept_slow: list[SlowStep] = []
    f = event_file(tmp_path, "conductor", MISSES)
    g = event_file(tmp_path, "controller", SLOW_STEPS)
    for k in range(n):
        t = 10.0 + k * 0.002
        keep(kept, DeadlineMiss(step=k, t_sent=t, latency_s=0.0012, wake_late_s=0.0), file=f)
        compute = 0.0009 if k >= MAX_EVENTS else 0.0002  # the last 2500: 0.9 ms of a 1 ms deadline, its own CPU
        keep(kept_slow, _slow(k, t + 0.0001, compute, cpu=compute), file=g)
    for h in (f, g):
        assert h is not None
        h.close()
    assert len(kept) == len(kept_slow) == MAX_EVENTS
    # From the reports' lists, the controller's own misses read as the transport's.
    assert attribute(kept, kept_slow, [], DEADLINE).count(Cause.CONTROLLER) == 0
    ev = Evidence.read(tmp_path, "conductor")
    assert ev is not None and len(ev.misses) == n and ev.sentinel_stalls is None  # no sentinel wrote a file
    att = attribute_evidence(ev, DEADLINE)
    assert len(att.causes) == n
    assert att.count(Cause.CONTROLLER) == 2500 and att.count(Cause.TRANSPORT) == MAX_EVENTS
    check = deadline_check(att, n, 0)
    assert check.verdict is Verdict.FAIL and "not attributed" not in check.detail


def test_a_run_whose_judge_wrote_no_misses_file_has_no_evidence(tmp_path):
    # hilrig run then judges on the reports' lists, as before the files.
    assert Evidence.read(tmp_path, "conductor") is None


def test_a_node_that_learns_its_mode_from_the_bus_leaves_no_file_when_it_had_no_event(tmp_path):
    # The controller's files are made at their first event: a lockstep run leaves none.
    lazy = event_file(tmp_path, "controller", SLOW_STEPS, lazy=True)
    eager = event_file(tmp_path, "conductor", MISSES)
    for f in (lazy, eager):
        assert f is not None
        f.close()
    assert not SLOW_STEPS.path(tmp_path, "controller").exists()
    there = read_events(MISSES.path(tmp_path, "conductor"), MISSES)
    assert there is not None and len(there) == 0  # there: the conductor judged, and none missed


def test_a_file_of_another_layout_is_refused_by_name_not_misread(tmp_path):
    # A run of another version (a slow step had 13 fields before `sent`), judged by this one.
    path = SLOW_STEPS.path(tmp_path, "controller")
    older = Layout(SLOW_STEPS.kind, SLOW_STEPS.fields[:-1])
    f = EventFile(path, older, values_of(older))
    f.add(_slow(1, 10.0, 0.001))
    f.close()
    with pytest.raises(EvidenceError, match=r"controller\.slow_steps\.bin.*another version"):
        read_events(path, SLOW_STEPS)
