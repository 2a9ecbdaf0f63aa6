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


def test_fit_newest_scales_its_intervals_by_the_noises_colour():
    t = np.arange(200) / FS
    x = np.sin(2 * np.pi * 10.0 * t) + 0.01 * np.random.default_rng(1).normal(size=200)
    rows = np.stack([x, x])
    fit, _ = fit_newest(rows, 1 / FS, np.array([200, 200]), np.zeros(2),
                        np.full(2, 2 * np.pi * 10.0), np.array([1.0, 4.0]))
    np.testing.assert_allclose(fit.damping_half[1], 2 * fit.damping_half[0], rtol=1e-9)


F, ZETA = 10.0, 0.03
QUIET, RINGING = 200, 240                      # 10 cycles of noise, then 12 of a ringdown


def struck_rows(ringing=RINGING, zeta=ZETA):
    """Return the band's row, the fits' row (1, N) and their recent (5-cycle) trend fit."""
    rng = np.random.default_rng(2)
    t = np.arange(ringing) / FS
    ring = np.exp(-zeta * 2 * np.pi * F * t) * np.sin(2 * np.pi * F * t)
    x = (np.concatenate([np.zeros(QUIET), ring]) + 1e-3 * rng.normal(size=QUIET + ringing))
    x = x[None, :]
    trend, _ = fit_newest(x, 1 / FS, np.array([100]), np.zeros(1), np.array([2 * np.pi * F]),
                          np.ones(1))
    return x, x, trend


def ringdowns_of(band_x, x, trend, recent=100, skip=0.0, decaying=True, tip_low=0.0,
                 growing=False, fitted=True, gain=1.0, colour=1.0):
    """Return fit_ringdowns' (fit, spans, straddles, rose, free) of the rows, as given."""
    from crb_stability.vibration import VibrationSettings
    rows = x.shape[0]
    full = (lambda value, dtype=float: np.broadcast_to(np.asarray(value, dtype), rows).copy())
    return decays.fit_ringdowns(
        band_x, x, full(x.shape[1], int), 1 / FS, VibrationSettings(), full(recent, int), trend,
        full(fitted, bool), full(growing, bool), full(decaying, bool), full(tip_low), skip,
        full(gain), full(colour))


def test_a_ringdown_is_fitted_from_its_onset_and_its_skip():
    band_x, x, trend = struck_rows()
    fit, spans, _, rose, free = ringdowns_of(band_x, x, trend)
    # The onset within half a cycle of the ringdown's start (the block after it is taken).
    assert RINGING - 10 <= spans[0] <= RINGING
    assert rose[0] and free[0]
    np.testing.assert_allclose(fit.damping_ratio[0], ZETA, rtol=1e-3)
    # Skipping one cycle (20 samples) after the onset; skipping past the end leaves nothing.
    assert ringdowns_of(band_x, x, trend, skip=1.0)[1][0] == spans[0] - 20
    assert ringdowns_of(band_x, x, trend, skip=30.0)[1][0] == 0
    # The band's signal at twice the fits' amplitude, said so: the same onset.
    assert ringdowns_of(2 * x, x, trend, gain=2.0)[1][0] == spans[0]


def test_a_long_ringdown_is_fitted_over_thirty_cycles_at_most():
    band_x, x, trend = struck_rows(ringing=800, zeta=0.002)
    spans = ringdowns_of(band_x, x, trend)[1]
    assert spans[0] == int(30 * FS / trend.frequency[0])


def test_an_onset_inside_the_recent_record_straddles_it_for_fitted_rows_only():
    band_x, x, trend = struck_rows()
    _, spans, straddles, _, _ = ringdowns_of(band_x, x, trend, recent=300)
    assert spans[0] < 300 and straddles[0]
    assert not ringdowns_of(band_x, x, trend, recent=int(spans[0]))[2][0]
    assert not ringdowns_of(band_x, x, trend, recent=300, growing=True)[2][0]
    assert not ringdowns_of(band_x, x, trend, recent=300, fitted=False)[2][0]


def test_a_ringdown_is_refitted_where_it_decays_or_stays_below_amplitude_warn():
    band_x, x, trend = struck_rows()
    warn = 0.001                                   # VibrationSettings().amplitude_warn [m]
    cases = ((True, 1.0, True), (False, 0.5 * warn, True), (False, warn, False),
             (True, 0.0, True))
    for decaying, tip_low, refitted in cases:
        fit = ringdowns_of(band_x, x, trend, decaying=decaying, tip_low=tip_low)[0]
        assert np.isfinite(fit.frequency[0]) == refitted
    for growing, fitted in ((True, True), (False, False)):
        fit = ringdowns_of(band_x, x, trend, growing=growing, fitted=fitted)[0]
        assert np.isnan(fit.frequency).all()
    # Its intervals with the noise's colour.
    white = ringdowns_of(band_x, x, trend)[0].damping_half[0]
    coloured = ringdowns_of(band_x, x, trend, colour=4.0)[0].damping_half[0]
    assert coloured == pytest.approx(2 * white, rel=1e-6)
