"""
The batch fits over each row's newest samples and their free-decay test (vibration.decays).

fit_ringdowns is tested on streams (test_vibration.py, test_vibration_arm.py); here, the pieces
it and the estimate rest on, against values written out by hand or a known damped sine.
"""

from crb_stability.vibration import decays, shapes
from crb_stability.vibration.decays import (fit_newest, free_decays, masked, near, pole_of,
                                            right_aligned)
from crb_stability.vibration.ringdown import DampedSine
import numpy as np
import pytest

FS = 200.0


def test_a_frequency_is_near_a_candidate_within_a_fifth_of_it():
    assert decays.CANDIDATE_TOLERANCE == 0.2
    candidates = np.full(4, 10.0)
    np.testing.assert_array_equal(near(np.array([12.0, 12.01, 8.0, 7.99]), candidates),
                                  [True, False, True, False])


def test_right_aligned_weights_are_one_on_each_records_last_samples():
    np.testing.assert_array_equal(right_aligned(5, [2, 5, 0]),
                                  [[0, 0, 0, 1, 1], [1, 1, 1, 1, 1], [0, 0, 0, 0, 0]])


def test_the_pole_of_a_fit_is_its_decay_rate_and_damped_frequency():
    f, zeta = np.array([10.0, 4.0]), np.array([0.1, 1.5])
    fit = DampedSine(f, zeta, *(np.ones(2) for _ in range(7)))
    sigma, omega = pole_of(fit)
    np.testing.assert_allclose(sigma, [0.1 * 2 * np.pi * 10.0, 1.5 * 2 * np.pi * 4.0])
    # Overdamped (zeta above 1): a small positive frequency to start from, not NaN.
    np.testing.assert_allclose(omega, [2 * np.pi * 10.0 * np.sqrt(0.99), 2 * np.pi * 4.0 * 1e-6])


def test_masked_fits_are_nan_where_not_kept():
    fit = DampedSine(*(np.array([1.0, 2.0]) for _ in range(9)))
    out = masked(fit, np.array([True, False]))
    for field in out:
        np.testing.assert_array_equal(field, [1.0, np.nan])


def test_fit_newest_fits_each_rows_last_samples_over_a_quadratic_trend():
    f, zeta = 10.0, 0.03
    t = np.arange(400) / FS
    w = 2 * np.pi * f
    decay = np.exp(-zeta * w * t) * np.sin(w * np.sqrt(1 - zeta ** 2) * t)
    trend = 0.5 + 0.2 * t - 0.3 * t ** 2
    junk = np.random.default_rng(0).normal(size=300)
    rows = np.stack([np.concatenate([junk[:200], (decay + trend)[:200]]),
                     np.concatenate([junk[:300], (decay + trend)[:100]])])
    fit, residuals = fit_newest(rows, 1 / FS, np.array([200, 100]), np.zeros(2),
                                np.full(2, w), np.ones(2))
    np.testing.assert_allclose(fit.frequency, f, rtol=1e-6)
    np.testing.assert_allclose(fit.damping_ratio, zeta, rtol=1e-5)
    np.testing.assert_allclose(fit.duration, [199 / FS, 99 / FS])
    assert residuals.shape == (2, 200)
    assert np.all(residuals[1, :100] == 0.0)          # before the shorter record: no sample
    assert np.abs(residuals).max() < 1e-6


def test_free_decays_asks_only_the_asked_fitted_rows_over_their_own_records():
    f, n = 10.0, 200
    fit = DampedSine(np.array([f, f, f, np.nan]), np.zeros(4), np.ones(4),
                     *(np.ones(4) for _ in range(6)))
    forced = np.sin(2 * np.pi * f * np.arange(n) / FS)      # 1.0: far above 8 % of 1.0
    residuals = np.zeros((4, 2 * n))
    residuals[0, n:] = forced                 # in its record: forced
    residuals[1, :n] = forced                 # before its record only: free
    residuals[2, n:] = forced                 # forced, but not asked
    residuals[3, n:] = 0.0                    # no fit (NaN frequency): not free
    lengths = np.full(4, n)
    free = free_decays(np.array([True, True, False, True]), fit, residuals, lengths, FS,
                       np.ones(4))
    np.testing.assert_array_equal(free, [False, True, False, False])
    assert shapes.residual_oscillation(forced, FS, f) == pytest.approx(1.0)
