"""Properties that hold for every controller and any finite input (hypothesis)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model import CONTROLLERS, load_controller

LIMITS = (-5.0, 12.0)
CONFIGS = {
    "enhanced_mfac": {"rate_bound": 0.3},
    "baseline_mfac": {"rate_bound": 0.3},
    "cfdl_mfac": {"rate_bound": 0.3},
    "pid": {"kp": 3.0, "ki": 2.0, "kd": 0.5},
}

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
sample = st.tuples(finite, finite, finite, finite)
anything = st.tuples(*[st.floats(allow_nan=True, allow_infinity=True)] * 4)


def make(name):
    return load_controller({"type": name, "trim": 1.0, "output_limits": list(LIMITS), **CONFIGS[name]})


def test_every_registered_controller_is_covered():
    assert set(CONFIGS) == set(CONTROLLERS)


@pytest.mark.parametrize("name", sorted(CONFIGS))
@settings(max_examples=150, deadline=None)
@given(samples=st.lists(sample, min_size=1, max_size=40))
def test_limits_rate_bound_and_finiteness(name, samples):
    c = make(name)
    prev = c.command
    for s in samples:
        u = c.step(*s)
        assert math.isfinite(u)
        assert LIMITS[0] <= u <= LIMITS[1]
        if name != "pid":
            assert abs(u - prev) <= 0.3 + 1e-12
        prev = u


@pytest.mark.parametrize("name", sorted(CONFIGS))
@settings(max_examples=100, deadline=None)
@given(samples=st.lists(anything, min_size=1, max_size=20))
def test_non_finite_samples_hold_the_last_command(name, samples):
    c = make(name)
    for s in samples:
        before = c.command
        u = c.step(*s)
        assert math.isfinite(u)
        if not all(map(math.isfinite, s)):
            assert u == before
            assert c.internals["input_fault"] is True


@pytest.mark.parametrize("name", sorted(CONFIGS))
@settings(max_examples=60, deadline=None)
@given(warmup=st.lists(sample, min_size=1, max_size=20), probe=st.lists(sample, min_size=1, max_size=10))
def test_reset_restores_the_initial_behaviour(name, warmup, probe):
    fresh = make(name)
    expected = [fresh.step(*s) for s in probe]
    used = make(name)
    for s in warmup:
        used.step(*s)
    used.reset()
    assert used.command == 1.0
    assert [used.step(*s) for s in probe] == expected
