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
    """Return fit_ringdowns' (fit, spans, straddles, rose, free, forced) of the rows, as given."""
    from crb_stability.vibration import VibrationSettings
    rows = x.shape[0]
    full = (lambda value, dtype=float: np.broadcast_to(np.asarray(value, dtype), rows).copy())
    return decays.fit_ringdowns(
        band_x, x, full(x.shape[1], int), 1 / FS, VibrationSettings(), full(recent, int), trend,
        full(fitted, bool), full(growing, bool), full(decaying, bool), full(tip_low), skip,
        full(gain), full(colour))


def test_a_ringdown_is_fitted_from_its_onset_and_its_skip():
    band_x, x, trend = struck_rows()
    fit, spans, _, rose, free, onsets = ringdowns_of(band_x, x, trend)
    # The onset within half a cycle of the ringdown's start (the block after it is taken).
    assert RINGING - 10 <= spans[0] <= RINGING
    assert x.shape[1] - spans[0] == onsets[0]
    assert rose[0] and free[0]
    # Before it, noise of 1e-3 only: no forcing read there (forced_levels: the asked rows).
    length = np.array([x.shape[1]])
    assert decays.forced_levels(x, length, onsets, np.array([True]), fit, FS, [1.0])[0] < 2e-3
    hummed = x + 0.01 * np.sin(2 * np.pi * F * np.arange(x.shape[1]) / FS)
    assert decays.forced_levels(hummed, length, onsets, np.array([True]), fit, FS, [1.0])[0] > 0
    assert decays.forced_levels(hummed, length, onsets, np.array([False]), fit, FS, [1.0])[0] \
        == 0.0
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
    _, spans, straddles, _, _, _ = ringdowns_of(band_x, x, trend, recent=300)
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


# ---- a forcing that goes on through a ringdown ----------------------------------------------


def test_the_forcing_spread_of_a_slow_decay_is_the_slope_of_a_brownian_motion():
    # sigma T << 1: the forced part's in-phase component is a Brownian motion of diffusion
    # 2 sigma rms**2 (the OU's covariance rms**2 * 2 sigma min(t, s)) against a constant
    # envelope A, whose least-squares slope over [0, T] has the variance 6 / (5 T) per unit of
    # diffusion: sd = (rms / A) sqrt(12 sigma / (5 T)).
    f, zeta, T, A, rms = np.array([10.0, 3.0]), np.array([1e-5, 2e-6]), np.array([0.5, 2.0]), \
        np.array([1.0, 0.2]), np.array([0.1, 0.05])
    fit = DampedSine(f, zeta, A, A, *(np.zeros(4)), T)
    sigma = zeta * 2 * np.pi * f
    np.testing.assert_allclose(decays.forcing_spread(fit, rms),
                               rms / A * np.sqrt(12 * sigma / (5 * T)), rtol=2e-3)
    # No forcing before the onset, none through it; the spread scales with the forcing.
    np.testing.assert_array_equal(decays.forcing_spread(fit, np.zeros(2)), [0.0, 0.0])
    np.testing.assert_allclose(decays.forcing_spread(fit, 3 * rms),
                               3 * decays.forcing_spread(fit, rms))


def test_the_forcing_widens_a_fits_intervals_in_quadrature_through_the_pole():
    f, zeta = np.array([8.0, 8.0]), np.array([0.03, 0.03])
    fit = DampedSine(f, zeta, np.ones(2), np.ones(2) * 0.5, np.array([0.01, 0.0]),
                     np.array([0.002, 0.0]), np.ones(2), np.ones(2), np.full(2, 0.6))
    rms = np.array([0.05, 0.05])
    assert decays.FORCING_MARGIN == 1.1
    spread = 1.1 * decays.forcing_spread(fit, rms)
    wide = decays.with_forcing(fit, rms)
    w_n = 2 * np.pi * 8.0
    w_d = w_n * np.sqrt(1 - 0.03 ** 2)
    np.testing.assert_allclose(wide.frequency_half,
                               np.hypot([0.01, 0.0], 1.6448536 * spread / (2 * np.pi)))
    np.testing.assert_allclose(wide.damping_half,
                               np.hypot([0.002, 0.0], 1.6448536 * spread * w_d / w_n ** 2))
    assert wide.frequency is fit.frequency and wide.amplitude_half is fit.amplitude_half
    assert np.all(spread > 0)
    # No forcing (or a failed fit): the fit's own intervals.
    none = decays.with_forcing(fit, np.zeros(2))
    np.testing.assert_array_equal(none.frequency_half, fit.frequency_half)
    np.testing.assert_array_equal(none.damping_half, fit.damping_half)
    assert decays.with_forcing(fit, np.zeros(2)) is fit
    one = decays.with_forcing(fit, np.array([0.0, 0.05]))
    assert one.damping_half[0] == fit.damping_half[0]
    assert one.damping_half[1] == pytest.approx(wide.damping_half[1], rel=1e-12)


def test_the_forced_rms_is_a_random_responses_and_no_free_decays_before_the_onset():
    from bench.arm_streams import Mode
    rng = np.random.default_rng(0)
    f, zeta, fs = 8.0, 0.027, 500.0
    mode = Mode(f, zeta)
    t = np.arange(int(6.0 * fs)) / fs
    onset = int(5.0 * fs)
    # The mode driven by white noise, RMS 1: read over 30 cycles (up to a cycle before the
    # onset), within 15 % in the median of 20 recordings.
    assert decays.FORCING_CYCLES == 30
    read = [decays.forced_rms(mode.random(rng, t, 1.0) + rng.normal(0, 0.03, t.size), onset,
                              fs, f, zeta, 1.0) for _ in range(20)]
    assert np.median(read) == pytest.approx(1.0, rel=0.15)
    # An earlier ringdown's tail, and another starting inside the 30 cycles (a move's start):
    # free decays of the mode, no forcing; nor is noise.
    quiet = rng.normal(0, 0.03, t.size)
    tails = quiet + mode.impulse(t, 0.5, 10.0) + mode.impulse(t, 3.0, 10.0)
    assert decays.forced_rms(tails, onset, fs, f, zeta, 1.0) < 0.05
    assert decays.forced_rms(quiet, onset, fs, f, zeta, 1.0) < 0.02
    # Noise alone reads a forcing only beyond twice the innovations' median's own spread:
    # without that, in about half of the records (its scatter), and a still arm's ringdowns
    # read too wide intervals (94-98 % holding in test_vibration_arm's end-to-end test).
    assert decays.FORCING_SIGNIFICANCE == 2.0
    # Its share and that spread exact: 3.55 % of 2 000 read one (1 000 here: 1.5-6 %).
    noisy = [decays.forced_rms(rng.normal(0, 0.03, t.size), onset, fs, f, zeta, 1.0)
             for _ in range(1000)]
    assert 0.015 <= np.mean(np.array(noisy) > 0) <= 0.06
    # Read before the onset, not at it.
    struck = quiet + mode.impulse(t, 5.0 - 0.5 / f, 10.0)
    assert decays.forced_rms(struck, onset, fs, f, zeta, 1.0) < 0.02
    # A sustained sine against the damped pole needs a forcing: innovations |c| (1 - rho) each
    # (their median over ln 2, 3/2 for the cycles' means, over 2 (1 - rho**2)).
    rho = np.exp(-zeta * 2 * np.pi * f * round(fs / f) / fs)
    sine = np.sin(2 * np.pi * f * np.sqrt(1 - zeta ** 2) * t)
    assert decays.forced_rms(sine, onset, fs, f, zeta, 1.0) == pytest.approx(
        np.sqrt(1.5 * (1 - rho) / (2 * (1 + rho) * np.log(2))), rel=0.02)
    # Fewer than 3 cycles before the onset, or no decay: nothing to read.
    assert decays.forced_rms(sine, int(3.9 * fs / f), fs, f, zeta, 1.0) == 0.0
    assert decays.forced_rms(sine, onset, fs, f, 0.0, 1.0) == 0.0
    assert decays.forced_rms(sine, onset, fs, f, np.nan, 1.0) == 0.0


def test_ringdown_intervals_under_a_forcing_that_goes_on_hold_the_damping():
    # A randomly excited 8 Hz mode (zeta 0.027) struck to 5 RMS envelopes, fitted from the
    # onset over 5 cycles: the fit's own interval (white noise) held the damping in 5-13 % of
    # the trials; with the forcing read before the onset, 85-95 %.
    from bench.arm_streams import Mode
    rng = np.random.default_rng(1)
    mode, fs, f, zeta = Mode(8.0, 0.027), 500.0, 8.0, 0.027
    onset_s, span = 12.0, int(5 * fs / f)
    t = np.arange(int(onset_s * fs) + span) / fs
    rows = []
    for _ in range(150):
        x = (mode.random(rng, t, 1.0) + mode.impulse(t, onset_s, 5 * np.sqrt(2))
             + rng.normal(0, 0.03, t.size))
        rows.append(x[:int(onset_s * fs) + span])
    x = np.array(rows)
    sigma, omega = pole_of(DampedSine(np.full(150, f), np.full(150, zeta),
                                      *(np.ones(150) for _ in range(7))))
    fit, _ = fit_newest(x, 1 / fs, np.full(150, span), sigma, omega, np.ones(150))
    forced = np.array([decays.forced_rms(row, int(onset_s * fs), fs, f, zeta, 1.0)
                       for row in x])
    assert np.median(forced) == pytest.approx(1.0, rel=0.15)

    def holds(fits):
        return np.mean(np.abs(fits.damping_ratio - zeta) <= fits.damping_half)
    assert holds(fit) < 0.3
    assert 0.85 <= holds(decays.with_forcing(fit, forced)) <= 0.95


def test_the_forcing_spread_is_its_double_integral_at_any_decay():
    # sigma T = 0.85 and 3 (5 and 18 cycles at zeta 0.027): the variance of the weighted
    # log-envelope slope summed on a fine grid by hand (2 000 points, trapezoids), against
    # forcing_spread's 48 midpoints.
    f, zeta = np.array([8.0, 8.0]), np.array([0.027, 0.027])
    T = np.array([5.0, 18.0]) / 8.0
    fit = DampedSine(f, zeta, np.ones(2), np.ones(2), *(np.zeros(4)), T)
    sigma = 0.027 * 2 * np.pi * 8.0
    expected = []
    for duration in T:
        t = np.linspace(0.0, duration, 2000)
        w = np.full(t.size, t[1] - t[0])
        w[[0, -1]] /= 2
        envelope = np.exp(-sigma * t)
        mean_t = np.sum(w * envelope ** 2 * t) / np.sum(w * envelope ** 2)
        lever = envelope * (t - mean_t)
        cov = (np.exp(-sigma * np.abs(t[:, None] - t[None, :]))
               - np.exp(-sigma * (t[:, None] + t[None, :])))
        numerator = (w * lever) @ cov @ (w * lever)
        expected.append(np.sqrt(numerator) / np.sum(w * envelope ** 2 * (t - mean_t) ** 2))
    np.testing.assert_allclose(decays.forcing_spread(fit, np.ones(2)), expected, rtol=2e-3)


def test_the_forced_rms_reads_at_its_limits():
    f, fs, zeta = 3.0, 300.0, 0.01                     # sigma = 0.19 / s, 100 samples a cycle
    t = np.arange(int(20.0 * fs)) / fs
    sine = np.sin(2 * np.pi * f * np.sqrt(1 - zeta ** 2) * t)
    rho = np.exp(-zeta * 2 * np.pi * f * 100 / fs)
    expected = np.sqrt(1.5 * (1 - rho) / (2 * (1 + rho) * np.log(2)))
    assert decays.forced_rms(sine, 6000, fs, f, zeta, 1.0) == pytest.approx(expected, rel=0.02)
    # Three whole cycles before the cycle before the onset at least.
    assert decays.forced_rms(sine, 400, fs, f, zeta, 1.0) == pytest.approx(expected, rel=0.02)
    assert decays.forced_rms(sine, 399, fs, f, zeta, 1.0) == 0.0
    # Over 30 cycles: what came before them is not read (59 quiet cycles there, 30 of the sine).
    long_t = np.arange(int(31.0 * fs)) / fs
    quiet_then_sine = np.where(long_t < (9000 - 100 - 3000) / fs, 0.0, 1.0) * np.sin(
        2 * np.pi * f * np.sqrt(1 - zeta ** 2) * long_t)
    assert decays.forced_rms(quiet_then_sine, 9000, fs, f, zeta, 1.0) == pytest.approx(
        expected, rel=0.02)
    loud = sine * (t < 3.0)
    assert decays.forced_rms(loud, 6000, fs, f, zeta, 1.0) == 0.0
    # A well-damped mode (zeta 0.2): the sine at its damped frequency (2 % below).
    zeta = 0.2
    sine = np.sin(2 * np.pi * f * np.sqrt(1 - zeta ** 2) * t)
    rho = np.exp(-zeta * 2 * np.pi * f * 100 / fs)
    assert decays.forced_rms(sine, 6000, fs, f, zeta, 1.0) == pytest.approx(
        np.sqrt(1.5 * (1 - rho) / (2 * (1 + rho) * np.log(2))), rel=0.01)
