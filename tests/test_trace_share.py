"""A run's trace: each node's share streamed to CSV as it goes and read back exactly, the whole written and drawn."""

import math

import numpy as np

from hilrig.observe.figure import envelope
from hilrig.observe.trace import COLUMNS, SHARE_FILES, PlantRow, ShareWriter, Trace, read_share


def test_a_share_reads_back_every_value_exactly_numpy_scalars_and_nan_included(tmp_path):
    # The plant's values come from numpy (its state, its noise) as often as from Python.
    rows = [
        PlantRow(0, 0.0, 1 / 3, np.float64(-2.5e-7), math.nan, 1e300, np.float64(0.1), 0.0, -0.0, 0.0),
        PlantRow(1, 0.01, np.float64(12.345678901234567), 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 1.0),
    ]
    w = ShareWriter(tmp_path / SHARE_FILES[PlantRow], PlantRow, flush_every=1)
    for r in rows:
        w(r)
    w.close()
    w.close()  # twice is safe
    got = read_share(tmp_path / SHARE_FILES[PlantRow])
    assert list(got) == [f for f in PlantRow.__slots__]
    for i, r in enumerate(rows):
        for name in PlantRow.__slots__:
            want, read = float(getattr(r, name)), got[name][i]
            assert (math.isnan(want) and math.isnan(read)) or read == want, (name, want, read)


def test_a_share_cut_mid_row_by_a_kill_reads_its_complete_rows(tmp_path):
    path = tmp_path / SHARE_FILES[PlantRow]
    w = ShareWriter(path, PlantRow)
    for k in range(3):
        w(PlantRow(k, k * 0.01, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 0.0))
    w.close()
    whole = path.read_bytes()
    path.write_bytes(whole[: whole.rindex(b"\n", 0, len(whole) - 1) + 9])  # the third row's first 8 bytes
    got = read_share(path)
    assert list(got["step"]) == [0.0, 1.0] and list(got["t"]) == [0.0, 0.01]
    # Its header alone: no rows, every column; not even that: nothing.
    path.write_bytes(whole[: whole.index(b"\n") + 1])
    got = read_share(path)
    assert list(got) == list(PlantRow.__slots__) and all(len(v) == 0 for v in got.values())
    path.write_bytes(whole[:5])
    assert read_share(path) == {}


def test_a_trace_written_in_chunks_reads_back_whole(tmp_path):
    n = 23  # 3 chunks of 10, the last one short
    cols = {c: np.arange(n) * (i + 1) * 0.5 for i, c in enumerate(COLUMNS)}
    cols["ppd"][4] = math.nan
    Trace(cols).write_csv(tmp_path / "trace.csv", chunk=10)
    back = Trace.read_csv(tmp_path / "trace.csv")
    assert len(back) == n
    for c in COLUMNS:
        np.testing.assert_array_equal(back[c], cols[c], err_msg=c)


def test_a_long_line_is_drawn_as_its_envelope_keeping_every_peak():
    n = 1_000_003
    t = np.arange(n) * 0.001
    y = np.sin(t)
    y[123_457], y[987_001] = 40.0, -40.0  # one sample each: a sample of every n-th point would lose them
    y[500_000:505_000] = math.nan  # a gap, wider than a bucket (of 2001 samples)
    line = envelope(t, y, max_points=1000)
    assert len(line.t) == len(line.y) <= 1000
    assert np.nanmax(line.y) == 40.0 and np.nanmin(line.y) == -40.0
    assert np.isnan(line.y).any(), "the gap stays a gap"
    assert np.all(np.diff(line.t) >= 0) and line.t[0] == 0.0 and line.t[-1] <= t[-1]
    # A line short enough is drawn as it is.
    ts, ys = t[:1000], y[:1000]
    short = envelope(ts, ys, max_points=1000)
    assert short.t is ts and short.y is ys
