"""The section-4 reference and the disturbance waveforms."""

import math

import numpy as np
import pytest

from hilrig.model.disturbance import Chirp, Noise, Paper25, SineSum, SineTerm, Step, build_disturbance
from hilrig.model.reference import ReferenceConfig, sample_reference


def test_reference_is_the_exact_first_order_response():
    cfg = ReferenceConfig(initial=10.0, steps=[(20.0, 15.0), (40.0, 25.0)], start=5.0)
    ref = sample_reference(cfg, 0.01, 6001)
    t = ref.t
    # Continuous solution of 0.8/(s+0.8) from phi_d(0)=5 towards 10, then the steps.
    exact = np.where(t <= 20.0, 10.0 - 5.0 * np.exp(-0.8 * t), np.nan)
    m = t <= 20.0
    assert np.max(np.abs(ref.angle[m] - exact[m])) < 1e-9
    assert ref.angle[-1] == pytest.approx(25.0 - (25.0 - ref.angle[4001]) * math.exp(-0.8 * 20.0), abs=1e-3)
    # The rate is the filter's derivative a (phi_c - phi_d), not a difference.
    assert ref.rate[0] == pytest.approx(0.8 * (10.0 - 5.0))
    assert ref.command[2000] == 10.0 and ref.command[2001] == 15.0  # switches just after t = 20


def test_reference_filter_is_scipys_zero_order_hold():
    from scipy import signal

    cfg = ReferenceConfig(initial=10.0, steps=[(0.05, 15.0)], start=5.0)
    for ts in (0.001, 0.01, 0.05):
        a = cfg.filter_pole
        ad, bd, _, _, _ = signal.cont2discrete(
            (np.array([[-a]]), np.array([[a]]), np.array([[1.0]]), np.array([[0.0]])), ts, method="zoh"
        )
        ref = sample_reference(cfg, ts, 200)
        x = [ref.angle[0]]
        for c in ref.command[:-1]:
            x.append(float(ad[0, 0]) * x[-1] + float(bd[0, 0]) * c)
        assert np.max(np.abs(ref.angle - np.array(x))) < 1e-12, ts


def test_reference_rejects_unsorted_steps():
    with pytest.raises(ValueError, match="increasing time order"):
        ReferenceConfig(steps=[(40.0, 25.0), (20.0, 15.0)])


def test_paper_disturbance_25():
    d = build_disturbance([Paper25(type="paper_eq25")])
    assert d(10.0) == 0.0
    t = 10.25
    assert d(t) == pytest.approx(
        5 * math.sin(math.pi * t)
        + 4 * math.cos(2 * math.pi * t)
        + 3 * math.cos(3 * math.pi * t) * math.sin(2 * math.pi * t)
    )


def test_other_waveforms_and_their_sum():
    step = Step(type="step", at=1.0, amplitude=2.0)
    sines = SineSum(type="sine_sum", terms=[SineTerm(amplitude=1.0, freq_hz=1.0)])
    chirp = Chirp(type="chirp", amplitude=1.0, f0_hz=0.0, f1_hz=2.0, duration=4.0)
    noise = Noise(type="noise", std=0.5, seed=7)
    assert build_disturbance([step])(0.99) == 0.0 and build_disturbance([step])(1.0) == 2.0
    assert build_disturbance([sines])(0.25) == pytest.approx(1.0)
    assert build_disturbance([chirp])(1.0) == pytest.approx(math.sin(2 * math.pi * 0.25))
    assert build_disturbance([chirp])(5.0) == 0.0
    n1, n2 = build_disturbance([noise]), build_disturbance([noise])
    samples = [n1(k * 0.01) for k in range(2000)]
    assert samples == [n2(k * 0.01) for k in range(2000)], "seeded noise is reproducible"
    assert np.std(samples) == pytest.approx(0.5, rel=0.1)
    both = build_disturbance([step, sines])
    assert both(1.25) == pytest.approx(2.0 + math.sin(2 * math.pi * 1.25))
