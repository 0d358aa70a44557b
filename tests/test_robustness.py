"""The working default stays bounded under the issue's perturbations (tools/robustness_sweep.py)."""

import sys

from hilrig.paths import PROJECT_DIR

sys.path.insert(0, str(PROJECT_DIR / "tools"))
import robustness_sweep


def test_enhanced_default_within_three_times_nominal_in_every_case():
    results = robustness_sweep.sweep("enhanced_mfac")
    assert len(results) == 13  # nominal, k1..k5 at +-20 %, gyro noise, one extra sample of delay
    nominal = results["nominal"]
    over = {case: round(v / nominal, 2) for case, v in results.items() if v > 3 * nominal}
    assert over == {}


def test_the_baseline_does_not_survive_the_extra_delay():
    # The contrast the sweep is there to show; if this starts passing, the docs must change.
    results = robustness_sweep.sweep("baseline_mfac")
    assert results["+1 sample delay"] > 3 * results["nominal"]
