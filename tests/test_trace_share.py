"""A node's share of the trace: streamed to CSV as it goes, read back exactly."""

import math

import numpy as np

from hilrig.observe.trace import SHARE_FILES, PlantRow, ShareWriter, read_share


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
