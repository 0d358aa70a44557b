"""The vcan group's wire checks can fail: grid_fit and polled_beats on made-up stamps.

They run on the host, not in the VM: stamps made here stand in for a capture, as none
can be had without SocketCAN, and what is tested is the arithmetic of the checks.
"""

from __future__ import annotations

from candump import STAMP_RESOLUTION_S, PolledBeats, grid_fit, polled_beats

DT = 0.05
ORIGIN = 1_766_300_000.0  # a capture's stamps are the wall clock's


def stream(n: int, dt: float, late: dict[int, float]) -> list[float]:
    """Step frames on a grid of *dt*, each 0.3 ms after its tick, or as late as *late* says."""
    return [ORIGIN + k * dt + late.get(k, 0.0003) for k in range(n)]


def behind(n: int, throughput: float, start: int) -> dict[int, float]:
    """From step *start* on, a loop that can only run a step every *throughput* seconds: how late each is."""
    return {k: (k - start) * (throughput - DT) + 0.0003 for k in range(start, n)}


def windows(late: dict[int, float]) -> dict[int, tuple[float, float]]:
    return {k: (v - 0.0002, v + 0.0001) for k, v in late.items()}


def test_frames_behind_their_grid_fit_it_when_the_node_reported_them_late():
    late = behind(400, 0.174, start=100)  # a guest that ran the emulator at 174 ms a step
    fit = grid_fit(stream(400, DT, late), [k & 0xFF for k in range(400)], DT, windows(late), 0.001)
    assert fit.slack_s >= -STAMP_RESOLUTION_S and fit.late == 300
    assert fit.max_late_s > 30


def test_a_frame_late_without_a_report_breaks_the_fit():
    late = behind(400, 0.174, start=100)
    reported = windows(late)
    del reported[250]
    fit = grid_fit(stream(400, DT, late), [k & 0xFF for k in range(400)], DT, reported, 0.001)
    assert fit.slack_s < -1.0


def test_a_stream_at_another_period_does_not_fit_the_grid():
    for dt in (0.0495, 0.1, 0.01):  # 1 % fast, 10 Hz, 100 Hz: all on time by their own grid
        fit = grid_fit(stream(400, dt, {}), [k & 0xFF for k in range(400)], DT, {}, 0.001)
        assert fit.slack_s < -0.1, (dt, fit)


def test_a_gap_in_the_steps_is_refused():
    steps = [k & 0xFF for k in range(400)]
    del steps[300]
    times = stream(400, DT, {})
    del times[300]
    try:
        grid_fit(times, steps, DT, {}, 0.001)
    except AssertionError as exc:
        assert "not every step" in str(exc)
    else:
        raise AssertionError("a capture missing a step was fitted")


def test_heartbeats_stretched_to_a_slow_loop_are_kept_and_a_skipped_poll_is_not():
    late = behind(200, 0.174, start=0)
    steps = stream(200, DT, late)
    # Polled after each step: every poll is past due, so each step sends one, just after its frame.
    beats = [t + 0.01 for t in steps[:-1]]
    assert polled_beats(beats, steps, 0.1) == PolledBeats(len(beats), 0, 0)
    skipped = beats[:50] + beats[52:]  # two polls that were due sent nothing
    assert polled_beats(skipped, steps, 0.1).overdue == 1


def test_heartbeats_faster_than_their_period_are_counted():
    steps = stream(200, DT, {})
    beats = [t + 0.01 for t in steps[:-1]]  # one every 50 ms step, against a 100 ms period
    result = polled_beats(beats, steps, 0.1)
    assert result.excess > 90 and result.overdue == 0
    on_time = [t + 0.01 for t in steps[:-1:2]]
    assert polled_beats(on_time, steps, 0.1).excess == 0
