"""
The spectral stage (vibration.spectrum), against scipy and chi-squared laws.

Welch's estimate and the periodogram against scipy's, the noise floor against scipy.ndimage's
median filter, the threshold against scipy.stats' chi-squared, the degrees of freedom of a
bin measured on white noise, and the candidates on lines of known frequency in noise.
"""

from crb_stability.vibration import spectrum
from crb_stability.vibration.spectrum import (dominant_peaks, local_floor, periodogram,
                                              threshold, welch)
import numpy as np
import pytest
import scipy.ndimage
import scipy.signal
import scipy.stats

pytestmark = pytest.mark.filterwarnings('error')


def line(f, seconds, fs, amplitude=1.0, noise=1.0, seed=0, rows=1):
    """Return ``rows`` of amplitude sin(2 pi f t) plus unit-variance noise times ``noise``."""
    t = np.arange(int(round(seconds * fs))) / fs
    rng = np.random.default_rng(seed)
    return amplitude * np.sin(2 * np.pi * f * t + 0.3) + noise * rng.normal(size=(rows, t.size))


def test_the_welch_estimate_is_scipys_up_to_its_scaling():
    x = np.random.default_rng(0).normal(size=(3, 1000))
    freqs, power = welch(x, 100.0, 500)
    reference_freqs, reference = scipy.signal.welch(x, 100.0, nperseg=500, axis=-1)
    np.testing.assert_allclose(freqs, reference_freqs)
    ratio = power[:, 1:-1] / reference[:, 1:-1]
    np.testing.assert_allclose(ratio, ratio[0, 0], rtol=1e-9)


def test_the_spectral_stage_finds_a_line_anywhere_in_its_band_its_edges_included():
    # A maximum in the band's first or last bins was dropped: a 3 mm sine at 0.5-0.65 Hz or at
    # 19.9-20 Hz read "no oscillation".
    rng = np.random.default_rng(1)
    fs = 100.0
    t = np.arange(4000) / fs
    for f in (0.52, 7.3, 19.9):
        sine = np.sin(2 * np.pi * f * t) * 0.5 + rng.normal(size=t.size)
        noise = rng.normal(size=t.size)
        constant = np.full(t.size, 3.0)
        peaks = dominant_peaks(np.stack([sine, noise, constant]), fs, 0.5, 20.0)
        assert peaks.frequency[0] == pytest.approx(f, rel=0.01)
        assert np.isnan(peaks.frequency[1]) and np.isnan(peaks.frequency[2])
        assert np.isnan(peaks.prominence_db[2])


def test_a_line_above_the_band_is_seen_apart_and_never_taken_for_one_in_it():
    rng = np.random.default_rng(2)
    fs = 200.0
    t = np.arange(4000) / fs
    x = np.sin(2 * np.pi * 31.0 * t) + rng.normal(size=t.size)
    peaks = dominant_peaks(x[None, :], fs, 0.5, 20.0, above_limit=40.0)
    assert np.isnan(peaks.frequency[0])
    assert peaks.above[0] == pytest.approx(31.0, rel=0.01)


def test_a_strong_line_beside_the_band_gives_no_line_in_it():
    # A taper's sidelobes are local maxima above a median of their neighbours: a 3 mm line at
    # 10 Hz, 50 dB above the noise, had given "lines" at 4.6 Hz (and 41 Hz) in the octaves
    # beside its own.
    rng = np.random.default_rng(3)
    fs = 62.5
    t = np.arange(int(5.12 * fs)) / fs
    x = 3e-3 * np.sin(2 * np.pi * 10.0 * t) + 1e-6 * rng.normal(size=(4, t.size))
    # Welch, and the recent spans (the last eighth: 40 samples, its main lobe 3 Hz wide).
    assert np.isnan(dominant_peaks(x, fs, 3.125, 6.25, recent=3).frequency).all()
    np.testing.assert_allclose(dominant_peaks(x, fs, 6.25, 12.5, recent=3).frequency, 10.0,
                               rtol=0.01)


def test_welch_reads_the_newest_samples_and_drops_the_oldest_that_do_not_fill_a_hop():
    x = np.random.default_rng(5).normal(size=(2, 1037))
    freqs, power = welch(x, 100.0, 200)
    # 1037 = 37 + 200 + 8 x 100: nine segments from sample 37 on.
    reference = scipy.signal.welch(x[:, 37:], 100.0, nperseg=200, axis=-1)[1]
    ratio = power[:, 1:-1] / reference[:, 1:-1]
    np.testing.assert_allclose(ratio, ratio[0, 0], rtol=1e-9)
    assert freqs.size == 101


def test_the_periodogram_is_scipys_hann_periodogram_zero_padded_to_twice_the_window():
    x = np.random.default_rng(6).normal(size=(2, 300)) + 4.0
    freqs, power = periodogram(x, 50.0)
    reference_freqs, reference = scipy.signal.periodogram(x, 50.0, window='hann', nfft=600,
                                                          axis=-1)
    np.testing.assert_allclose(freqs, reference_freqs)
    ratio = power[:, 1:-1] / reference[:, 1:-1]
    np.testing.assert_allclose(ratio, ratio[0, 0], rtol=1e-9)


def test_a_bins_degrees_of_freedom_are_welchs_over_three_half_overlapping_segments():
    # White noise: a bin's power is chi2(dof) / dof times its mean, so dof = 2 mean^2 / var.
    x = np.random.default_rng(7).normal(size=(4000, 512))
    _, power = welch(x, 1.0, 256)
    bins = power[:, 10:118]
    measured = 2 * bins.mean() ** 2 / bins.var()
    assert measured == pytest.approx(spectrum.WELCH_DOF, rel=0.03)
    assert spectrum.WELCH_DOF == pytest.approx(18 / (3 + 4 * 0.167 ** 2))
    _, single = periodogram(x[:, :256], 1.0)
    bins = single[:, 20:236:2]
    assert 2 * bins.mean() ** 2 / bins.var() == pytest.approx(spectrum.PERIODOGRAM_DOF,
                                                              rel=0.05)


@pytest.mark.parametrize('dof', [2.0, spectrum.WELCH_DOF, 11.0])
def test_the_threshold_is_the_chi_squared_quantile_over_its_median(dof):
    limit = threshold(dof, 1e-6)
    median = scipy.stats.chi2.median(dof)
    assert scipy.stats.chi2.sf(limit * median, dof) == pytest.approx(1e-6, rel=1e-6)
    assert threshold(2.0, 0.01) == pytest.approx(np.log(100) / np.log(2))   # exponential


def test_the_floor_is_a_running_median_mirrored_at_the_ends():
    # Bin by bin, the median of the 2 w + 1 bins around it, those past an end mirrored about
    # the end bin (d c b | a b c d ...), also for windows longer than the spectrum.
    power = np.random.default_rng(8).exponential(size=(3, 60))
    for width in (1, 6, 70):
        mirrored = np.concatenate([power[:, ::-1][:, :-1], power, power[:, ::-1][:, 1:]], axis=1)
        while mirrored.shape[1] < power.shape[1] + 2 * width:
            mirrored = np.concatenate([mirrored[:, ::-1][:, :-1], mirrored,
                                       mirrored[:, ::-1][:, 1:]], axis=1)
        centre = (mirrored.shape[1] - power.shape[1]) // 2
        expected = np.stack([np.median(mirrored[:, centre + k - width:centre + k + width + 1],
                                       axis=1) for k in range(power.shape[1])], axis=1)
        np.testing.assert_allclose(local_floor(power, width), expected)


def test_the_strongest_of_two_lines_in_the_band_is_its_candidate():
    fs = 100.0
    t = np.arange(4000) / fs
    noise = 0.1 * np.random.default_rng(9).normal(size=t.size)
    for strong, weak in ((6.0, 14.0), (14.0, 6.0)):
        x = np.sin(2 * np.pi * strong * t) + 0.5 * np.sin(2 * np.pi * weak * t) + noise
        peaks = dominant_peaks(x[None, :], fs, 0.5, 20.0)
        assert peaks.frequency[0] == pytest.approx(strong, rel=0.005)
        # Prominence: the line over its floor, in dB (a unit sine over noise of 0.01).
        assert 25.0 < peaks.prominence_db[0] < 60.0


def test_a_line_between_bins_is_refined_to_its_frequency():
    # 7.27 Hz over 20 s halves (bins of 0.1 Hz): between bins 72 and 73.
    peaks = dominant_peaks(line(7.27, 40.0, 100.0, noise=0.01), 100.0, 0.5, 20.0)
    assert peaks.frequency[0] == pytest.approx(7.27, abs=0.01)


def test_no_line_is_searched_below_search_low_or_outside_the_band():
    x = line(3.0, 40.0, 100.0, noise=0.1)
    assert dominant_peaks(x, 100.0, 0.5, 20.0).frequency[0] == pytest.approx(3.0, rel=0.01)
    assert np.isnan(dominant_peaks(x, 100.0, 0.5, 20.0, search_low=4.0).frequency[0])
    assert np.isnan(dominant_peaks(x, 100.0, 4.0, 20.0).frequency[0])
    assert np.isnan(dominant_peaks(x, 100.0, 0.5, 2.5).frequency[0])


def test_a_window_too_short_for_a_spectrum_gives_no_line():
    assert np.isnan(dominant_peaks(line(10.0, 0.15, 100.0), 100.0, 0.5, 20.0).frequency).all()
    assert np.isnan(dominant_peaks(line(10.0, 0.16, 100.0), 100.0, 9.0, 10.0,
                                   single=True).frequency).all()


def test_a_single_periodogram_finds_a_line_in_a_short_window():
    x = line(10.0, 2.0, 100.0, noise=0.05)
    peaks = dominant_peaks(x, 100.0, 0.5, 20.0, single=True)
    assert peaks.frequency[0] == pytest.approx(10.0, rel=0.01)


def test_the_filters_gain_is_divided_out_before_the_floor_is_taken():
    # Noise through a steep low-pass at 8 Hz: its spectrum's knee is no line once whitened;
    # a line at 12 Hz, 30 dB under the passband noise but above the stopband floor, is.
    fs = 100.0
    rng = np.random.default_rng(10)
    sos = scipy.signal.butter(8, 8.0, fs=fs, output='sos')
    t = np.arange(8000) / fs
    x = scipy.signal.sosfilt(sos, rng.normal(size=t.size)) + 0.01 * np.sin(2 * np.pi * 12 * t)

    def gain(f):
        return np.abs(scipy.signal.sosfreqz(sos, worN=f, fs=fs)[1])

    whitened = dominant_peaks(x[None, :], fs, 9.0, 18.0, whitening=gain)
    assert whitened.frequency[0] == pytest.approx(12.0, rel=0.01)


def end_ringdown(amplitude, seed, offsets=(0.0,), onset_s=9.4):
    """10 s at 100 Hz of 0.01 noise and a 10 Hz ringdown from ``onset_s`` on, per row."""
    t = np.arange(1000) / 100.0
    tau = np.maximum(t - onset_s, 0.0)
    ring = np.where(t >= onset_s, np.exp(-0.3 * tau) * np.sin(2 * np.pi * 10.0 * tau), 0.0)
    rng = np.random.default_rng(seed)
    return np.stack([offset + 0.01 * rng.normal(size=t.size) + amplitude * ring
                     for offset in offsets])


def test_a_ringdown_at_the_windows_end_is_found_in_its_recent_spans():
    # 10 s of noise, then a 10 Hz ringdown over the last 0.6 s: too little of the window for
    # Welch's segments, a line in the last eighth's periodogram.
    x = end_ringdown(1.0, 11)
    assert np.isnan(dominant_peaks(x, 100.0, 5.0, 20.0).frequency[0])
    recent = dominant_peaks(x, 100.0, 5.0, 20.0, recent=3)
    assert recent.frequency[0] == pytest.approx(10.0, rel=0.03)


def on_bin(f, samples=2000, fs=100.0, noise=1e-6):
    """Return a near noise-free sine at ``f`` [Hz], one row."""
    return line(f, samples / fs, fs, noise=noise)


def test_a_line_on_a_bin_of_welchs_half_window_segments_is_read_exactly():
    # Segments of N / 2 = 1000 samples: bins of 0.1 Hz, 7.3 Hz on one (a symmetric main lobe:
    # the parabola's shift is 0). Any other segment puts it between bins.
    peaks = dominant_peaks(on_bin(7.3), 100.0, 0.5, 20.0)
    assert peaks.frequency[0] == pytest.approx(7.3, abs=1e-7)


def test_a_single_periodogram_is_zero_padded_to_twice_the_window():
    # Its bins are fs / 2N = 0.025 Hz: 7.325 Hz is on one (not on Welch's 0.1 Hz grid), and
    # 7.3125 Hz halfway between two (a symmetric pair: read exactly too). Unpadded, on bins of
    # 0.05 Hz, 7.3125 is a quarter bin off and read 0.0008 Hz high.
    single = dominant_peaks(on_bin(7.325), 100.0, 0.5, 20.0, single=True)
    assert single.frequency[0] == pytest.approx(7.325, abs=1e-7)
    between = dominant_peaks(on_bin(7.3125), 100.0, 0.5, 20.0, single=True)
    assert between.frequency[0] == pytest.approx(7.3125, abs=1e-7)
    welch_read = dominant_peaks(on_bin(7.325), 100.0, 0.5, 20.0)
    assert abs(welch_read.frequency[0] - 7.325) > 1e-4


def test_a_line_between_welchs_and_one_periodograms_threshold_is_welchs_candidate():
    # 12.6 dB over its floor: above the threshold of 5.6 degrees of freedom (8.7 dB), below
    # that of 2 (13.0 dB).
    x = line(7.3, 20.0, 100.0, amplitude=0.3, seed=0)
    peaks = dominant_peaks(x, 100.0, 0.5, 20.0)
    assert peaks.frequency[0] == pytest.approx(7.3, rel=0.005)
    assert 10 * np.log10(threshold(spectrum.WELCH_DOF)) < peaks.prominence_db[0] < \
        10 * np.log10(threshold(spectrum.PERIODOGRAM_DOF))


def test_a_periodogram_of_sixteen_samples_is_searched_and_of_fifteen_is_not():
    x = on_bin(25.0, samples=16)
    assert dominant_peaks(x, 100.0, 10.0, 40.0, single=True).frequency[0] == \
        pytest.approx(25.0, rel=0.02)
    peaks = dominant_peaks(x[:, :15], 100.0, 10.0, 40.0, single=True)
    for values in (peaks.frequency, peaks.prominence_db, peaks.above):
        assert values.shape == (1,) and np.isnan(values).all()


def test_too_few_bins_around_the_band_give_no_line_and_nan_everywhere():
    # 16 samples at 100 Hz, one periodogram: bins of 3.125 Hz; a band of 0.5-1 Hz reaches
    # two bins (2 x top), fewer than 5.
    peaks = dominant_peaks(on_bin(0.8, samples=16), 100.0, 0.5, 1.0, single=True)
    for values in (peaks.frequency, peaks.prominence_db, peaks.above):
        assert values.shape == (1,) and np.isnan(values).all()


def resonance(f, q, fs):
    """Return a resonant filter's (b, a) and its gain as a callable of frequency [Hz]."""
    b, a = scipy.signal.iirpeak(f, q, fs=fs)

    def gain(freqs):
        return np.abs(scipy.signal.freqz(b, a, worN=freqs, fs=fs)[1])
    return (b, a), gain


def test_the_filters_own_resonance_is_divided_out_and_is_no_line():
    # Noise through a narrow resonant filter at 12 Hz (Q 400: 0.03 Hz wide, a line to the
    # floor's 13 bins of 0.05 Hz): whitened by the filter's gain, flat; unwhitened, a line.
    fs = 100.0
    (b, a), gain = resonance(12.0, 400.0, fs)
    rng = np.random.default_rng(12)
    x = 1e-3 * scipy.signal.lfilter(b, a, rng.normal(size=(40, 4000)), axis=1)
    raw = dominant_peaks(x, fs, 9.0, 18.0)
    assert np.isfinite(raw.frequency).mean() >= 0.9
    assert np.nanmedian(raw.frequency) == pytest.approx(12.0, rel=0.02)
    assert np.isnan(dominant_peaks(x, fs, 9.0, 18.0, whitening=gain).frequency).mean() >= 0.95
    # A gain per row (n, F): the same.
    per_row = dominant_peaks(x, fs, 9.0, 18.0, whitening=lambda f: np.tile(gain(f), (40, 1)))
    assert np.isnan(per_row.frequency).mean() >= 0.95


def test_noise_alone_gives_few_lines_and_the_recent_spans_few_more():
    # Measured: 10 of 4 000 windows of white noise (0.25 %) give Welch a candidate in a band
    # of 5-20 Hz, 21 (0.53 %) with the recent spans; the threshold's chi-squared law leaves
    # out the floor's own scatter (13 bins' median), so 1e-6 a bin reads about 2.5e-5. The
    # fits after it reject noise (doc/vibration.md); this bounds the stage's share.
    rng = np.random.default_rng(13)
    x = rng.normal(size=(4000, 1000))
    welch_only = np.isfinite(dominant_peaks(x, 100.0, 5.0, 20.0).frequency).mean()
    peaks = dominant_peaks(x, 100.0, 5.0, 20.0, recent=3)
    assert welch_only <= 0.005
    assert np.isfinite(peaks.frequency).mean() <= 2.5 * welch_only
    assert (np.isfinite(peaks.prominence_db) == np.isfinite(peaks.frequency)).all()


def test_a_recent_span_is_searched_only_over_three_cycles_of_the_band_top():
    # 1000 samples: segment 500, spans 500, 250, 125; at 100 Hz a span holds 3 cycles of 20 Hz
    # from 15 samples, of 1 Hz only from 300: the last 0.6 s holds 0.6 cycles of 1 Hz.
    fs = 100.0
    t = np.arange(1000) / fs
    rng = np.random.default_rng(14)
    tau = np.maximum(t - 9.4, 0.0)
    x = 0.01 * rng.normal(size=t.size) + np.where(
        t >= 9.4, np.exp(-0.5 * tau) * np.sin(2 * np.pi * 0.8 * tau), 0.0)
    assert np.isnan(dominant_peaks(x[None, :], fs, 0.5, 1.0, recent=3).frequency[0])


def test_each_rows_strongest_line_is_its_own():
    fs = 100.0
    t = np.arange(4000) / fs
    rng = np.random.default_rng(15)
    rows = np.stack([np.sin(2 * np.pi * 6 * t) + 0.5 * np.sin(2 * np.pi * 14 * t),
                     0.5 * np.sin(2 * np.pi * 6 * t) + np.sin(2 * np.pi * 14 * t),
                     np.zeros(t.size),
                     np.sin(2 * np.pi * 9 * t) + np.sin(2 * np.pi * 31 * t)]) + \
        0.01 * rng.normal(size=(4, t.size))
    peaks = dominant_peaks(rows, fs, 0.5, 20.0, above_limit=40.0)
    assert peaks.frequency[[0, 1, 3]] == pytest.approx([6.0, 14.0, 9.0], rel=0.005)
    assert np.isnan(peaks.frequency[2])
    assert np.isnan(peaks.above[:3]).all() and peaks.above[3] == pytest.approx(31.0, rel=0.005)


def test_a_line_at_the_band_top_is_in_the_band_and_just_above_it_is_above():
    # On bins of 0.1 Hz: 20.0 exactly (on a bin), and 20.2.
    at_top = dominant_peaks(on_bin(20.0), 100.0, 10.0, 20.0, above_limit=30.0)
    assert at_top.frequency[0] == pytest.approx(20.0, abs=1e-6) and np.isnan(at_top.above[0])
    over = dominant_peaks(on_bin(20.2), 100.0, 10.0, 20.0, above_limit=30.0)
    assert np.isnan(over.frequency[0]) and over.above[0] == pytest.approx(20.2, abs=1e-6)
    at_bottom = dominant_peaks(on_bin(10.0), 100.0, 10.0, 20.0)
    assert at_bottom.frequency[0] == pytest.approx(10.0, abs=1e-6)


# ---- the line search on spectra made by hand ------------------------------------------------

STEP = 0.5
FREQS = np.arange(60) * STEP
WIDTH = spectrum.FLOOR_BINS


def hand_made(peaks, floor=1.0):
    """Return a flat white spectrum (1, 60) of ones with ``{bin: power}``, and its floor."""
    white = np.ones((1, FREQS.size))
    for b, power in peaks.items():
        white[0, b] = power
    return white, np.full_like(white, floor)


def strongest(white, floor, lowest=0.0, f_high=29.5, top=29.5, limit=4.0, gain2=None,
              overlap=(0.0, 0.0)):
    power = white if gain2 is None else white * gain2
    frequency, prominence, above = spectrum._lines(
        power, np.ones_like(white) if gain2 is None else gain2, floor, FREQS, STEP, limit,
        lowest, f_high, top, WIDTH, overlap)
    return frequency[0], prominence[0], above[0]


@pytest.mark.parametrize('distance, found', [(WIDTH, False), (WIDTH + 1, True)])
def test_a_maximum_within_width_bins_of_a_higher_one_is_no_line(distance, found):
    # The higher one, at bin 20, is below the band: only the other could be its line.
    white, floor = hand_made({20: 10.0, 20 + distance: 5.0})
    frequency, _, _ = strongest(white, floor, lowest=FREQS[20 + 1])
    assert (frequency == FREQS[20 + distance]) if found else np.isnan(frequency)


def test_a_plateau_of_two_bins_is_one_line_between_them():
    white, floor = hand_made({30: 8.0, 31: 8.0})
    frequency, prominence, _ = strongest(white, floor)
    # The right bin is the maximum; the parabola through log 8, log 8, log 1 puts the peak
    # half a bin to its left.
    assert frequency == pytest.approx(FREQS[31] - 0.5 * STEP)
    assert prominence == pytest.approx(10 * np.log10(8.0))


def test_a_line_at_the_threshold_counts():
    white, floor = hand_made({40: 4.0})
    assert strongest(white, floor, limit=4.0)[0] == FREQS[40]
    assert np.isnan(strongest(white, floor, limit=4.0 * (1 + 1e-12))[0])


def test_a_line_beside_an_empty_bin_is_read_on_its_bin_without_a_warning():
    # log 0 on one side: no parabola (its vertex is NaN), the bin itself; a floor of 0 is
    # no ratio at all. filterwarnings('error') makes any numpy warning fail the test.
    white, floor = hand_made({9: 0.0, 10: 9.0})
    floor[0, 50] = 0.0
    white[0, 50] = 5.0
    assert strongest(white, floor)[0] == FREQS[10]


def test_the_parabola_through_the_log_power_gives_the_vertex():
    k = np.arange(FREQS.size)
    white = np.exp(-0.5 * (k - 46.2) ** 2)[None, :] * 100.0 + 1.0
    floor = np.ones_like(white)
    log = np.log(white[0, 45:48])
    shift = 0.5 * (log[0] - log[2]) / (log[0] - 2 * log[1] + log[2])
    assert 0.1 < shift < 0.3
    assert strongest(white, floor)[0] == pytest.approx(FREQS[46] + shift * STEP, abs=1e-12)


@pytest.mark.parametrize('lowest, f_high, top, inside, above', [
    (FREQS[25], 29.5, 29.5, True, False),           # on the band's bottom: in it
    (0.0, FREQS[25], 29.5, True, False),            # on its top: in it, not above it
    (0.0, FREQS[24], FREQS[25], False, True),       # on the top of the search above it
    (FREQS[26], 29.5, 29.5, False, False),
])
def test_the_bands_edges_belong_to_it_and_the_search_above_ends_at_its_top(
        lowest, f_high, top, inside, above):
    white, floor = hand_made({25: 10.0})             # symmetric: exactly on its bin
    frequency, _, line_above = strongest(white, floor, lowest, f_high, top)
    assert bool(frequency == FREQS[25]) is inside and bool(np.isnan(frequency)) is not inside
    assert bool(line_above == FREQS[25]) is above and bool(np.isnan(line_above)) is not above


def test_without_recent_the_welch_spectrum_alone_is_searched():
    # A ringdown over the last 2 s of 10: the last half's periodogram sees it, Welch's
    # segments do not; recent defaults to none.
    x = end_ringdown(1.0, 11, onset_s=8.0)
    assert np.isnan(dominant_peaks(x, 100.0, 5.0, 20.0).frequency[0])
    assert np.isnan(dominant_peaks(x, 100.0, 5.0, 20.0, recent=0).frequency[0])
    assert dominant_peaks(x, 100.0, 5.0, 20.0, recent=1).frequency[0] == \
        pytest.approx(10.0, rel=0.03)


def test_a_recent_span_is_held_against_the_floor_scaled_to_its_length():
    # 20 dB over the scaled floor in the last eighth (its threshold 13 dB): found in each
    # seed. The floor unscaled (8 x higher) or scaled the wrong way would hide it.
    for seed in range(5):
        peaks = dominant_peaks(end_ringdown(0.05, seed), 100.0, 5.0, 20.0, recent=3)
        assert peaks.frequency[0] == pytest.approx(10.0, abs=0.8)      # a 1.25 s span's bin
        assert 16.0 < peaks.prominence_db[0] < 25.0
        assert np.isnan(peaks.above[0])


def test_each_rows_own_mean_is_removed_in_the_recent_spans():
    # Two rows with offsets of +-100 (1e4 times the noise): the same lines as without.
    plain = dominant_peaks(end_ringdown(0.05, 1, (0.0, 0.0)), 100.0, 5.0, 20.0, recent=3)
    offset = dominant_peaks(end_ringdown(0.05, 1, (100.0, -100.0)), 100.0, 5.0, 20.0,
                            recent=3)
    np.testing.assert_allclose(offset.frequency, plain.frequency, rtol=1e-6)
    np.testing.assert_allclose(offset.prominence_db, plain.prominence_db, rtol=1e-6)


def test_a_single_periodogram_has_no_recent_spans():
    x = end_ringdown(1.0, 0)
    alone = dominant_peaks(x, 100.0, 5.0, 20.0, single=True)
    asked = dominant_peaks(x, 100.0, 5.0, 20.0, single=True, recent=3)
    for a, b in ((alone.frequency, asked.frequency), (alone.prominence_db, asked.prominence_db),
                 (alone.above, asked.above)):
        np.testing.assert_array_equal(a, b)


def test_with_recent_spans_every_field_comes_back_found_or_not():
    found = dominant_peaks(line(10.0, 10.0, 100.0, noise=0.01), 100.0, 5.0, 20.0, recent=3)
    assert np.isfinite(found.prominence_db).all() and found.above.shape == (1,)
    none = dominant_peaks(line(10.0, 10.0, 100.0, amplitude=0.0), 100.0, 5.0, 20.0, recent=3)
    assert none.prominence_db.shape == none.above.shape == (1,)


def test_no_recent_span_short_of_three_cycles_of_the_band_top_is_searched():
    # 1 s at 100 Hz: Welch's segments of 50 samples hold 2.5 cycles of 5 Hz, its halves less:
    # no span, and noise gives no line.
    x = line(4.0, 1.0, 100.0, amplitude=0.0, seed=3)
    peaks = dominant_peaks(x, 100.0, 2.5, 5.0, recent=3)
    assert np.isnan(peaks.frequency).all() and peaks.prominence_db.shape == (1,)


def test_a_line_highest_as_computed_is_a_line_though_whitening_lifts_a_stop_band_bin():
    # A clean line's leakage at bin 3, where the filters pass 1 % of the power: whitened it
    # stands above the line at bin 8 (and hid it), as computed it is 50 times below it.
    white, floor = hand_made({3: 20.0, 8: 10.0})
    gain2 = np.ones_like(white)
    gain2[0, 3] = 0.01
    assert strongest(white, floor, lowest=FREQS[5], gain2=gain2)[0] == FREQS[8]
    # Where the filters are flat, the higher bin is higher either way: no line at bin 8.
    assert np.isnan(strongest(white, floor, lowest=FREQS[5])[0])


def test_a_line_highest_only_as_computed_is_placed_within_half_a_bin_of_it():
    # As computed, bin 10 is the maximum (the filters fall across it); whitened, the power
    # still rises to bin 13 (no line there: under its floor). The whitened parabola's vertex
    # through bins 9-11 would lie 0.83 bins away: kept at half a bin.
    white, floor = hand_made({10: 5.0, 11: 6.0, 12: 7.0, 13: 8.0})
    gain2 = np.ones_like(white)
    gain2[0, 11:14] = [0.1, 0.05, 0.02]
    floor[0, 13] = 100.0
    assert strongest(white, floor, gain2=gain2)[0] == FREQS[10] + 0.5 * STEP


def test_a_line_highest_only_as_computed_is_placed_within_half_a_bin_below_it():
    # The mirror of the above: whitened, the power rises to bin 7 below the maximum at 10.
    white, floor = hand_made({10: 5.0, 9: 6.0, 8: 7.0, 7: 8.0})
    gain2 = np.ones_like(white)
    gain2[0, 7:10] = [0.02, 0.05, 0.1]
    floor[0, 7] = 100.0
    assert strongest(white, floor, gain2=gain2)[0] == FREQS[10] - 0.5 * STEP


def test_an_octaves_shared_edges_reach_their_overlap_beyond_it():
    # Bin 25 (12.5 Hz) on the top, the vertex 0.2 bins (0.8 %) above it: in the band where
    # the edge is shared (2 %), not above it. Refined by the noise just outside each octave
    # that shares it, the line was in neither.
    shared = (0.02, 0.02)
    white, floor = hand_made({24: 6.0, 25: 10.0, 26: 8.0})
    frequency, _, above = strongest(white, floor, f_high=FREQS[25], overlap=shared)
    assert FREQS[25] < frequency < FREQS[25] + 0.5 * STEP and np.isnan(above)
    assert np.isnan(strongest(white, floor, f_high=frequency / 1.02 * (1 - 1e-9),
                              overlap=shared)[0])
    assert strongest(white, floor, f_high=frequency / 1.02 * (1 + 1e-9),
                     overlap=shared)[0] == frequency
    # The band's own top reaches nothing beyond: the line is above it.
    line_above = strongest(white, floor, f_high=FREQS[25], top=FREQS[30], overlap=(0.02, 0))
    assert np.isnan(line_above[0]) and line_above[2] == frequency
    # On the bottom, the vertex below it: in it too, within the overlap below.
    white, floor = hand_made({24: 8.0, 25: 10.0, 26: 6.0})
    frequency, _, _ = strongest(white, floor, lowest=(FREQS[25], 0.0), overlap=(0.02, 0.0))
    assert FREQS[25] - 0.5 * STEP < frequency < FREQS[25]
    assert np.isnan(strongest(white, floor, lowest=(frequency / 0.98 * (1 + 1e-9), 0.0),
                              overlap=(0.02, 0.0))[0])
    assert strongest(white, floor, lowest=(frequency / 0.98 * (1 - 1e-9), 0.0),
                     overlap=(0.02, 0.0))[0] == frequency
    assert np.isnan(strongest(white, floor, lowest=(FREQS[25], 0.0), overlap=(0.0, 0.02))[0])
    # Below what a filling window observes (3 of its cycles), no overlap: the vertex decides.
    assert np.isnan(strongest(white, floor, lowest=(0.0, FREQS[25]), overlap=shared)[0])
    assert strongest(white, floor, lowest=(0.0, frequency))[0] == frequency
    assert np.isnan(strongest(white, floor, lowest=FREQS[25], overlap=shared)[0])   # both


def reference_prominence(x, fs, f_low, f_high, single, width, search_low=None,
                         whitening=None):
    """
    Return each row's strongest in-band bin's prominence [dB], from scipy and numpy's median.

    The floor as documented: a running median of 2 width + 1 bins over the spectrum from a
    quarter of the band's lowest searched frequency to twice its top (and one bin), never DC
    nor past Nyquist, mirrored at its ends; at least 2 width + 3 bins, widened downwards.
    """
    samples = x.shape[1]
    if single:
        freqs, power = scipy.signal.periodogram(x, fs, window='hann', nfft=2 * samples,
                                                return_onesided=False, scaling='spectrum')
        bins = samples + 1
    else:
        segment = samples // 2
        freqs, power = scipy.signal.welch(x, fs, window='hann', nperseg=segment,
                                          noverlap=segment // 2, return_onesided=False,
                                          scaling='spectrum')
        bins = segment // 2 + 1
    freqs, power = np.abs(freqs[:bins]), power[:, :bins]
    if whitening is not None:
        power = power / np.maximum(whitening(freqs), 1e-2) ** 2
    step = freqs[1]
    lowest = f_low if search_low is None else max(f_low, search_low)
    first = max(1, int(np.floor(0.25 * lowest / step)))
    last = min(bins - 1, int(np.ceil(2.0 * f_high / step)) + 1)
    if last - first < 2 * width + 3:
        first = max(1, last - 2 * width - 3)
    context = power[:, first:last + 1]
    padded = np.pad(context, ((0, 0), (width, width)), mode='reflect')
    floor = np.median(np.lib.stride_tricks.sliding_window_view(padded, 2 * width + 1, axis=1),
                      axis=2)
    inside = np.flatnonzero((freqs[first:last + 1] >= lowest)
                            & (freqs[first:last + 1] <= f_high))
    k = inside[np.argmax(context[:, inside], axis=1)]
    rows = np.arange(x.shape[0])
    return 10.0 * np.log10(context[rows, k] / floor[rows, k])


@pytest.mark.parametrize('single, samples, fs, f_low, f_high, f, search_low', [
    (False, 1000, 100.0, 0.5, 5.0, 0.8, None),   # the floor mirrored at bin 1, the first
    (False, 256, 100.0, 10.0, 49.0, 47.0, None),  # the context cut at Nyquist, mirrored there
    (True, 50, 100.0, 8.0, 9.0, 8.5, None),      # a narrow band low down: the context widened
    (True, 48, 100.0, 30.0, 48.0, 45.0, None),   # a short window's band to near Nyquist
    (True, 100, 100.0, 4.0, 7.0, 4.5, None),     # 27 bins from first to last: not widened
    (True, 28, 56.0, 8.0, 20.0, 8.5, None),      # cut at Nyquist, 26 bins: widened
    (True, 100, 100.0, 1.0, 20.0, 6.0, 5.0),     # the context from a quarter of search_low
    (True, 100, 100.0, 6.0, 7.0, 6.3, None),     # 26 bins from bin 3: widened to bin 2 only
])
@pytest.mark.parametrize('whitened', [False, True])
def test_a_lines_prominence_is_over_the_median_of_the_documented_context(
        single, samples, fs, f_low, f_high, f, search_low, whitened):
    # Whitened: the spectrum over the square of a smooth gain (0.5 at a third of Nyquist).
    def gain(freqs):
        return 1.0 / (1.0 + (6.0 * freqs / fs) ** 2)
    whitening = gain if whitened else None
    x = line(f, samples / fs, fs, amplitude=6.0, seed=4, rows=8)
    peaks = dominant_peaks(x, fs, f_low, f_high, single=single, search_low=search_low,
                           whitening=whitening)
    width = spectrum.FLOOR_BINS * (2 if single else 1)
    np.testing.assert_allclose(peaks.prominence_db, reference_prominence(
        x, fs, f_low, f_high, single, width, search_low, whitening), rtol=0, atol=1e-9)


def test_a_single_periodogram_holds_a_line_to_the_threshold_of_two_degrees_of_freedom():
    # One periodogram of 2 s: 10.3 dB over the floor (the reference's), between the chi-
    # squared thresholds of Welch's 5.6 degrees of freedom (8.7 dB) and of 2 (13.0 dB): no
    # line. 13.8 dB: a line.
    def ratio_db(dof):
        return 10 * np.log10(scipy.stats.chi2.isf(spectrum.PEAK_FALSE_ALARM, dof)
                             / scipy.stats.chi2.median(dof))
    weak, strong = (line(8.0, 2.0, 100.0, amplitude=a, seed=s) for a, s in ((0.5, 0), (0.6, 1)))
    assert ratio_db(spectrum.WELCH_DOF) < reference_prominence(weak, 100.0, 2.0, 20.0, True,
                                                               12) < ratio_db(2)
    assert np.isnan(dominant_peaks(weak, 100.0, 2.0, 20.0, single=True).frequency[0])
    assert ratio_db(2) < reference_prominence(strong, 100.0, 2.0, 20.0, True, 12)
    assert dominant_peaks(strong, 100.0, 2.0, 20.0, single=True).frequency[0] == \
        pytest.approx(8.0, rel=0.01)


@pytest.mark.parametrize('below, found', [(8, False), (12, False), (16, True), (18, True)])
def test_a_periodograms_line_is_the_highest_of_twelve_padded_bins_either_side(below, found):
    # 1 s at 100 Hz, zero-padded to bins of 0.5 Hz (half Welch's): a line's neighbourhood is
    # 12 of them, as its floor's. A line 20 dB under a strong one just above a 2-20 Hz band,
    # ``below`` bins under it, is none while the strong one's main lobe (3 bins down to the
    # weak line's height) reaches into its 12; 16 bins down it is a line. (Within 6 bins, 12
    # bins down read a line.)
    x = line(21.0, 1.0, 100.0, noise=1e-4) + line(21.0 - 0.5 * below, 1.0, 100.0, 0.1, 0.0)
    frequency = dominant_peaks(x, 100.0, 2.0, 20.0, single=True).frequency[0]
    if found:
        assert frequency == pytest.approx(21.0 - 0.5 * below, abs=0.1)
    else:
        assert np.isnan(frequency)


def test_a_recent_span_of_exactly_three_cycles_of_the_band_top_is_searched():
    # 1.2 s at 100 Hz: segments of 60 samples, spans 60, 30 and 15, the last exactly 3 cycles
    # of 20 Hz. An 18 Hz ringdown in the last 12 samples (5 times the noise) is seen in each
    # of 10 seeds with the three spans, in 2 without the last.
    t = np.arange(120) / 100.0
    tau = np.maximum(t - 1.08, 0.0)
    found = []
    for recent in (3, 2):
        noise = np.stack([0.01 * np.random.default_rng(seed).normal(size=t.size)
                          for seed in range(10)])
        ringdown = 0.05 * np.exp(-0.05 * 2 * np.pi * 18.0 * tau) * np.sin(2 * np.pi * 18.0 * tau)
        x = noise + np.where(t >= 1.08, ringdown, 0.0)
        frequency = dominant_peaks(x, 100.0, 5.0, 20.0, recent=recent).frequency
        found.append(np.isfinite(frequency).sum())
        assert np.all(np.abs(frequency[np.isfinite(frequency)] - 18.0) < 3.0)
    assert found == [10, 2]


@pytest.mark.parametrize('recent, f', [(0, 10.1), (3, 10.2)])
def test_the_overlap_reaches_the_welch_search_and_the_recent_spans(recent, f):
    # A 10 s window's 10.1 Hz line (Welch's), or a ringdown at 10.2 Hz over its last 0.6 s
    # (a recent span's, refined to 10.15): above a 5-10 Hz band, in it with an overlap of 2 %.
    t = np.arange(1000) / 100.0
    if recent:
        tau = np.maximum(t - 9.4, 0.0)
        x = np.where(t >= 9.4, np.exp(-0.3 * tau) * np.sin(2 * np.pi * f * tau), 0.0)
    else:
        x = np.sin(2 * np.pi * f * t)
    x = (x + 0.01 * np.random.default_rng(5).normal(size=t.size))[None, :]
    assert np.isnan(dominant_peaks(x, 100.0, 5.0, 10.0, recent=recent).frequency[0])
    reached = dominant_peaks(x, 100.0, 5.0, 10.0, recent=recent, overlap=(0.0, 0.02))
    assert reached.frequency[0] == pytest.approx(f, abs=0.06)
    assert np.isnan(dominant_peaks(x, 100.0, 5.0, 10.0, overlap=(0.0, 0.02)).frequency[0]) \
        == bool(recent)


def test_a_search_from_the_bands_bottom_keeps_the_overlap_below_it():
    # search_low at the bottom itself limits nothing: a line 1 % below a 10-20 Hz band is in
    # it with an overlap of 2 %; from 10.05 Hz on, it is not observable.
    x = line(9.9, 10.0, 100.0, noise=0.01)
    for search_low, found in ((None, True), (10.0, True), (10.05, False)):
        frequency = dominant_peaks(x, 100.0, 10.0, 20.0, search_low=search_low,
                                   overlap=(0.02, 0.0)).frequency[0]
        assert (frequency == pytest.approx(9.9, abs=0.02)) if found else np.isnan(frequency)


@pytest.mark.parametrize('samples, fs, found', [(24, 120.0, True), (20, 100.0, False)])
def test_a_context_of_six_bins_past_dc_is_searched_and_of_five_is_not(samples, fs, found):
    # Welch's segments of 12 (10) samples: bins of 10 Hz, 1-6 (1-5) past DC for a 10-40 Hz
    # band. A clean 20 Hz line on bin 2 has Hann's zeros two bins either side: 64 dB over
    # the median of six bins, a line; five bins are too few to search.
    t = np.arange(samples) / fs
    x = np.sin(2 * np.pi * 20.0 * t)[None, :] + 1e-3 * np.random.default_rng(0).normal(
        size=(1, samples))
    frequency = dominant_peaks(x, fs, 10.0, 40.0).frequency[0]
    assert (frequency == pytest.approx(20.0, abs=0.01)) if found else np.isnan(frequency)
