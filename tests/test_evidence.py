"""Every event a verdict is judged on reaches its evidence file, and attribution reads them all.

A report keeps its first MAX_EVENTS of each list; the files (hilrig.verdict.evidence) keep
every event and are read whole, so a long run's misses are all attributed.
"""

import math

import pytest
from pydantic import BaseModel

from hilrig.errors import EvidenceError
from hilrig.nodes.bounded import MAX_EVENTS, keep
from hilrig.verdict.attribution import Cause, RunEvidence, Spans, attribute, read_events
from hilrig.verdict.checks import Verdict, deadline_check
from hilrig.verdict.evidence import BUFFER_BYTES, EventFile, Layout, event_file, values_of
from hilrig.verdict.reports import (
    LATE_WAKES,
    MISSES,
    STEPS,
    ControllerReport,
    DeadlineMiss,
    LateWake,
    Outcome,
    StepTiming,
    layout_of,
)

DEADLINE = 0.001


def _slow(step: int, arrived: float, took: float, runq: float | None = 0.0) -> StepTiming:
    end = arrived + took
    return StepTiming(step=step & 0xFF, arrived=arrived, law_begin=arrived, law_end=end, sent=end, runq_s=runq)


def test_a_slow_step_comes_back_from_its_file_as_it_went_in_none_included(tmp_path):
    f = event_file(tmp_path, "controller", STEPS)
    assert f is not None
    steps = [_slow(3, 10.0, 0.0007, runq=0.0003), _slow(4, 10.001, 0.0009, runq=None)]
    for s in steps:
        f.add(s)
    f.close()
    f.close()  # idempotent, as the nodes' close() may run twice
    f.add(steps[0])  # past its close: dropped, not an error
    back = read_events(STEPS.path(tmp_path, "controller"), STEPS)
    assert back is not None and len(back) == 2
    assert math.isnan(back["runq_s"][1]) and back["runq_s"][0] == pytest.approx(0.0003)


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


def test_a_run_longer_than_its_reports_keep_has_every_miss_attributed(tmp_path):
    # Through keep(), as the conductor calls it: its report stops at MAX_EVENTS, its file does not.
    n = MAX_EVENTS + 2500
    kept: list[DeadlineMiss] = []
    f = event_file(tmp_path, "conductor", MISSES)
    g = event_file(tmp_path, "controller", STEPS)
    assert f is not None and g is not None
    for k in range(n):
        t = 10.0 + k * 0.002
        keep(kept, DeadlineMiss(step=k, t_sent=t, latency_s=0.0012, wake_late_s=0.0), file=f)
        if k >= MAX_EVENTS:  # the last 2500: 0.9 ms of a 1 ms deadline, its own
            g.add(_slow(k, t, 0.0009))
    f.close()
    g.close()
    assert len(kept) == MAX_EVENTS
    ctl = ControllerReport(outcome=Outcome.COMPLETED, cpu=1, slow_steps=2500)
    ev = RunEvidence.read(tmp_path, "conductor", n, ctl, [])
    att = attribute(ev.misses, ev.steps, Spans(), DEADLINE, 0.002)
    assert len(att.causes) == n
    assert att.count(Cause.CONTROLLER) == 2500 and att.count(Cause.TRANSPORT) == MAX_EVENTS
    assert deadline_check(att, n, 0).verdict is Verdict.FAIL


def test_a_node_that_learns_its_mode_from_the_bus_leaves_no_file_when_it_had_no_event(tmp_path):
    # The controller's files are made at their first event: a lockstep run leaves none.
    lazy = event_file(tmp_path, "controller", STEPS, lazy=True)
    eager = event_file(tmp_path, "conductor", MISSES)
    for f in (lazy, eager):
        assert f is not None
        f.close()
    assert not STEPS.path(tmp_path, "controller").exists()
    there = read_events(MISSES.path(tmp_path, "conductor"), MISSES)
    assert there is not None and len(there) == 0  # there: the conductor judged, and none missed


def test_a_file_of_another_layout_is_refused_by_name_not_misread(tmp_path):
    # A run of another version (a record of other fields), judged by this one.
    path = STEPS.path(tmp_path, "controller")
    older = Layout(STEPS.kind, STEPS.fields[:-1])
    f = EventFile(path, older, values_of(older))
    f.add(_slow(1, 10.0, 0.001))
    f.close()
    with pytest.raises(EvidenceError, match=r"controller\.steps\.bin.*another version"):
        read_events(path, STEPS)
