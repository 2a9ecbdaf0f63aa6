"""
The band plan (vibration.bands): octaves, levels, filters and their gains, against scipy.

Every gain is checked against scipy.signal's own frequency response of the plan's filters
(sosfreqz of the anti-alias low-pass, each halving's and the band's high-pass), not against
the closed form the plan uses.
"""

import dataclasses

from crb_stability.vibration import band_top, BandPlan, VibrationSettings
from crb_stability.vibration import bands
from crb_stability.vibration.bands import butterworth_gain
import numpy as np
import pytest
import scipy.signal

SETTINGS = VibrationSettings(rate_hz=2.0, window=10.0, min_frequency=0.5, max_frequency=20.0,
                             amplitude_warn=0.001, min_cycles=5.0)
pytestmark = pytest.mark.filterwarnings('error')


def test_the_butterworth_gain_is_scipys():
    f = np.linspace(0.1, 240.0, 400)
    for cutoff, order, highpass in ((20.0, 6, False), (3.0, 4, True), (100.0, 4, False)):
        sos = scipy.signal.butter(order, cutoff, 'highpass' if highpass else 'lowpass',
                                  fs=500.0, output='sos')
        _, response = scipy.signal.sosfreqz(sos, f, fs=500.0)
        np.testing.assert_allclose(butterworth_gain(f, cutoff, 500.0, order, highpass),
                                   np.abs(response), rtol=1e-9, atol=1e-12)


def test_the_band_plan_is_octaves_from_the_top_each_read_at_eight_samples_per_cycle():
    auto = VibrationSettings(max_frequency=0.0, min_frequency=0.5)
    assert band_top(auto, 1000.0) == 100.0            # a quarter of the rate, capped
    assert band_top(auto, 250.0) == 62.5
    assert band_top(SETTINGS, 1000.0) == 20.0          # a band set keeps its meaning
    plan = BandPlan(auto, 1000.0)
    highs = [b.high for b in plan.bands]
    lows = [b.low for b in plan.bands]
    assert highs[0] == 100.0 and lows[-1] == 0.5
    assert highs[1:] == lows[:-1]                       # contiguous, no gap, no overlap
    assert all(h / lo <= 2.0 + 1e-12 for h, lo in zip(highs, lows))
    for band in plan.bands:
        assert 8 * band.high <= band.rate < 16 * band.high or band.level == 0
        assert band.detect_s == pytest.approx(min(auto.window, 16 / band.low))
    # A band set above what the rate shows is read up to a quarter of the rate.
    slow = BandPlan(SETTINGS, 40.0)
    assert slow.top == 10.0 and slow.bands[0].high == 10.0


def test_the_anti_alias_filters_hold_what_would_fold_into_the_band_out_of_it():
    # 1 kHz into a 20 Hz band: level 0 at 166.7 Hz, the top band read there. What folds into
    # [0.5, 20] Hz comes from 146.7-186 Hz (and higher images): below -50 dB through the
    # anti-alias low-pass (6th order at 50 Hz). Between the band and 83 Hz nothing folds, and
    # the band's spectral search and fits stop at its top (test_vibration_arm's aliases).
    plan = BandPlan(SETTINGS, 1000.0)
    assert plan.grid_rate == pytest.approx(1000.0 / 6)
    folding = plan.grid_rate - np.array([20.0, 10.0, 0.5])
    db = 20 * np.log10(plan.gain(0, np.concatenate([[20.0], folding, folding + 40.0]),
                                 highpass=False))
    assert db[0] > -0.5                                 # flat in the band
    assert np.all(db[1:] < -50)


def test_a_plans_gain_kept_for_the_next_estimate_is_the_gain_asked_for():
    plan = BandPlan(dataclasses.replace(SETTINGS, max_frequency=100.0), 1000.0)
    f = np.linspace(1.0, 90.0, 50)
    fresh = [BandPlan(dataclasses.replace(SETTINGS, max_frequency=100.0), 1000.0).gain(
        k, f, highpass=h) for k in (0, 3) for h in (True, False)]
    for _ in range(2):                      # asked again: the kept one, the same values
        kept = [plan.gain(k, f, highpass=h) for k in (0, 3) for h in (True, False)]
        for a, b in zip(kept, fresh):
            np.testing.assert_array_equal(a, b)
    assert not np.array_equal(kept[0], kept[1]) and not np.array_equal(kept[0], kept[2])
    other = plan.gain(0, f[::-1])
    np.testing.assert_array_equal(other, kept[0][::-1])
    np.testing.assert_array_equal(plan.gain(0, f[:10]), kept[0][:10])


def response(sos, f, fs):
    """Return |H(f)| of second-order sections at rate ``fs`` (scipy)."""
    return np.abs(scipy.signal.sosfreqz(sos, worN=f, fs=fs)[1])


@pytest.mark.parametrize('settings, rate', [
    (SETTINGS, 1000.0),                                      # decimated: the anti-alias too
    (dataclasses.replace(SETTINGS, max_frequency=0.0), 1000.0),
    (SETTINGS, 100.0),                                       # not decimated
])
def test_each_bands_gain_is_its_filters_response_as_scipy_computes_it(settings, rate):
    plan = BandPlan(settings, rate)
    for k, band in enumerate(plan.bands):
        # Up to the band's own Nyquist frequency (beyond it a digital response folds back).
        f = np.linspace(0.05, 0.49 * band.rate, 300)
        expected = np.ones_like(f)
        if plan.antialias is not None:
            expected *= response(plan.antialias, f, rate)
        for level in range(1, band.level + 1):
            expected *= response(plan.lowpass, f, plan.grid_rate / 2 ** (level - 1))
        # (Deep in the stopband, scipy's sections and the closed form part at 1e-11.)
        np.testing.assert_allclose(plan.gain(k, f, highpass=False), expected, rtol=1e-7,
                                   atol=1e-9)
        np.testing.assert_allclose(plan.gain(k, f), expected * response(band.highpass, f,
                                                                        band.rate),
                                   rtol=1e-7, atol=1e-9)


def test_the_plan_decimates_by_the_largest_whole_factor_that_keeps_eight_samples_a_cycle():
    plan = BandPlan(SETTINGS, 1000.0)                 # 1000 // (8 x 20) = 6
    assert (plan.decimation, plan.grid_rate) == (6, pytest.approx(1000.0 / 6))
    assert plan.antialias is not None
    assert response(plan.antialias, [50.0], 1000.0)[0] == pytest.approx(2 ** -0.5, rel=1e-6)
    exact = BandPlan(SETTINGS, 160.0)                 # 8 samples a cycle of 20 Hz already
    assert (exact.decimation, exact.antialias) == (1, None)
    fast = BandPlan(SETTINGS, 319.0)                  # 319 // 160 = 1
    assert fast.decimation == 1 and fast.grid_rate == 319.0


def test_the_anti_alias_cutoff_is_two_and_a_half_times_the_top_below_the_grids_nyquist():
    for top in (60.0, 31.0, 45.0):
        plan = BandPlan(dataclasses.replace(SETTINGS, max_frequency=top), 1000.0)
        assert plan.decimation > 1
        cutoff = response(plan.antialias, [2.5 * top], 1000.0)[0]
        assert cutoff == pytest.approx(2 ** -0.5, rel=1e-6)
        assert 2.5 * top <= 0.3125 * plan.grid_rate


def test_each_band_reads_its_windows_in_cycles_of_its_lowest_frequency():
    plan = BandPlan(dataclasses.replace(SETTINGS, window=30.0), 1000.0)
    for band in plan.bands:
        assert band.detect_s == min(30.0, 16 / band.low)
        assert band.run_s == min(30.0, 200 / band.low)
        assert band.highpass.shape == (2, 6)          # 4th order: two sections
        assert response(band.highpass, [band.low / 2], band.rate)[0] == pytest.approx(
            2 ** -0.5, rel=1e-6)
    assert plan.levels == 1 + max(b.level for b in plan.bands)


def test_the_lowest_band_ends_at_min_frequency_even_off_an_octave():
    plan = BandPlan(dataclasses.replace(SETTINGS, min_frequency=0.7), 1000.0)
    assert [(b.low, b.high) for b in plan.bands][-2:] == [(1.25, 2.5), (0.7, 1.25)]
    # An octave that ends a hair above min_frequency (rounding) makes no sliver of a band.
    sliver = BandPlan(dataclasses.replace(SETTINGS, min_frequency=0.625 * (1 - 1e-10)),
                      1000.0)
    assert sliver.bands[-1].low == pytest.approx(0.625) and len(sliver.bands) == 5


def test_a_rate_that_shows_nothing_above_min_frequency_has_no_band():
    plan = BandPlan(dataclasses.replace(SETTINGS, min_frequency=15.0), 40.0)
    assert plan.top == 10.0 and plan.bands == () and plan.levels == 1


def test_the_automatic_top_is_a_quarter_of_the_rate_and_at_most_its_cap():
    auto = dataclasses.replace(SETTINGS, max_frequency=0.0)
    assert band_top(auto, 10_000.0) == bands.AUTO_MAX_FREQUENCY == 100.0
    assert band_top(auto, 100.0) == 25.0
    assert isinstance(band_top(SETTINGS, 1000.0), float)
    # A band set below 1 Hz is set, not automatic.
    assert band_top(dataclasses.replace(SETTINGS, min_frequency=0.4, max_frequency=0.9),
                    1000.0) == 0.9


def test_the_butterworth_gain_at_and_beyond_the_nyquist_frequency_and_at_zero():
    # At fs / 2 the tangent is infinite: read at 0.4999 fs, a finite gain; a high-pass at 0 Hz
    # passes nothing (no warning from its division by zero).
    assert butterworth_gain(250.0, 20.0, 500.0, 6) == pytest.approx(
        butterworth_gain(0.4999 * 500.0, 20.0, 500.0, 6))
    assert 0 < butterworth_gain(400.0, 20.0, 500.0, 6) < 1e-12
    assert butterworth_gain(0.0, 3.0, 500.0, 4, highpass=True) == 0.0
    assert butterworth_gain(0.0, 3.0, 500.0, 4) == 1.0


def test_the_gains_kept_are_read_only_and_bounded():
    plan = BandPlan(SETTINGS, 1000.0)
    first = plan.gain(0, np.array([5.0]))
    assert not first.flags.writeable
    assert plan.gain(0, np.array([5.0])) is first
    for j in range(bands.GAIN_CACHE + 3):
        plan.gain(0, np.array([1.0 + j]))
        assert len(plan._gains) <= bands.GAIN_CACHE
    assert plan.gain(0, np.array([5.0])) == pytest.approx(first)
    assert plan.gain(0, 5.0).shape == ()
