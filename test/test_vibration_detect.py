"""
The candidate frequency of a window (vibration.detect): spectra, recent spans, and events.

One octave of a plan at 500 Hz input (5-10 Hz, read at 83.3 Hz, a 3.2 s spectral window), lines,
bursts and free decays of a known frequency in white noise of a known level.
"""

import dataclasses

from crb_stability.vibration import BandPlan, VibrationSettings
from crb_stability.vibration import detect
from crb_stability.vibration.detect import _events, BandWindows, candidates_of, candidates_of_bands
import numpy as np
import pytest

SETTINGS = VibrationSettings(rate_hz=10.0, max_frequency=20.0)
PLAN = BandPlan(SETTINGS, 500.0)
BAND = PLAN.bands[1]
FS = BAND.rate
DETECT = int(round(BAND.detect_s * FS))


def gain(frequency):
    """Return octave 1's filters' gain at ``frequency`` [Hz]."""
    return PLAN.gain(1, frequency)


def find(x, lengths=None, above=None):
    """Return (candidates, observed_low, above) [Hz] of rows ``x`` (R, N) in octave 1."""
    x = np.atleast_2d(x)
    lengths = np.full(x.shape[0], x.shape[1]) if lengths is None else np.asarray(lengths)
    return candidates_of(x, lengths, FS, BAND, gain, above)


def noise(samples, seed=0, level=1e-3):
    return level * np.random.default_rng(seed).normal(size=samples)


def sine(samples, f, amplitude=1.0, phase=0.3):
    return amplitude * np.sin(2 * np.pi * f * np.arange(samples) / FS + phase)


def test_the_octave_is_what_these_tests_assume():
    assert (BAND.low, BAND.high, DETECT) == (5.0, 10.0, 267)
    assert FS == pytest.approx(500.0 / 6)


def test_a_line_in_a_full_window_is_its_candidate_and_the_whole_band_is_observed():
    candidates, observed, above = find(sine(DETECT, 7.3) + noise(DETECT))
    assert candidates[0] == pytest.approx(7.3, rel=0.01)
    assert observed[0] == BAND.low and np.isnan(above[0])


def test_noise_alone_has_no_candidate():
    candidates, observed, _ = find(noise(DETECT))
    assert np.isnan(candidates[0]) and observed[0] == BAND.low


@pytest.mark.parametrize('seconds, low', [(1.0, 5.0), (0.5, 6.0), (0.4, 7.5)])
def test_a_filling_window_observes_from_three_of_its_cycles(seconds, low):
    # A window of T seconds holds 3 cycles of 3 / T Hz: nothing below is looked for. (One
    # periodogram of so few bins finds a line at some frequencies only: 8 Hz at all three.)
    size = int(round(seconds * FS))
    x = np.zeros((2, DETECT))
    x[0, DETECT - size:] = sine(size, 0.98 * low) + noise(size)
    x[1, DETECT - size:] = sine(size, 8.0) + noise(size, 1)
    candidates, observed, _ = find(x, [size, size])
    assert observed == pytest.approx([max(BAND.low, 3 * FS / size)] * 2, rel=1e-12)
    assert observed[0] == pytest.approx(low, rel=0.02)
    assert np.isnan(candidates[0]) and candidates[1] == pytest.approx(8.0, rel=0.01)


def test_sixteen_samples_are_the_fewest_observed_and_the_band_top_the_highest_low():
    x = np.zeros((3, DETECT))
    candidates, observed, _ = find(x, [15, 16, 25])
    # 16 samples: 3 cycles of 15.6 Hz, above the band (10 Hz): nothing observable either; 25
    # samples: 10 Hz exactly, the band's top: not observable.
    assert np.isinf(observed).all() and np.isnan(candidates).all()
    x = np.zeros((2, 400))
    _, observed, _ = find(x, [16, 26])
    assert np.isinf(observed[0]) and observed[1] == pytest.approx(3 * FS / 26, rel=1e-12)


def test_a_burst_in_the_windows_last_eighth_is_a_candidate():
    # 33 samples (about 3 cycles) of a line at the window's end: the recent spans see it.
    size = DETECT // 8
    x = noise(DETECT)
    x[-size:] += sine(size, 7.3, 0.03)
    assert find(x)[0][0] == pytest.approx(7.3, rel=0.01)


def test_a_line_above_the_octave_is_said_where_it_is_looked_for():
    x = sine(DETECT, 14.0) + noise(DETECT)
    candidates, _, above = find(x, above=20.0)
    assert np.isnan(candidates[0]) and above[0] == pytest.approx(14.0, rel=0.02)
    assert np.isnan(find(x)[2][0])                           # not looked for: not said


# ---- events in time ------------------------------------------------------------------------


def ringdown_at_end(samples, f, zeta, cycles_old, seed=0, level=1e-3):
    """Return noise of ``level`` and a unit free decay that began ``cycles_old`` cycles ago."""
    t = np.arange(samples) / FS
    tau = t - (t[-1] - cycles_old / f)
    decay = np.where(tau > 0, np.exp(-zeta * 2 * np.pi * f * tau) * np.sin(2 * np.pi * f * tau),
                     0.0)
    return decay + noise(samples, seed, level)


def events(x, search_low=BAND.low):
    """Return _events of rows x (R, N) in octave 1, in Hz."""
    x = np.atleast_2d(x)
    found = _events(x, BAND.low / FS, BAND.high / FS, np.full(x.shape[0], search_low / FS))
    return found * FS


@pytest.mark.parametrize('f, zeta', [(6.0, 0.1), (8.0, 0.2)])
def test_a_well_damped_ringdown_five_cycles_old_is_an_event(f, zeta):
    # zeta 0.1 loses 96 % of its amplitude in 5 cycles: the spectra see little of it.
    x = ringdown_at_end(2500, f, zeta, 5.0)
    assert events(x)[0] == pytest.approx(f, rel=0.05)
    assert find(x)[0][0] == pytest.approx(f, rel=0.05)


def test_an_event_is_two_half_cycles_in_a_row_above_four_times_the_median_peak():
    assert (detect.EVENT_FACTOR, detect.EVENT_CYCLES) == (4.0, 12)
    half = int(round(FS / (2 * BAND.high)))                  # 4 samples
    x = noise(2500, level=1.0)
    x -= x.mean()
    blocks = np.abs(x[x.size - (x.size // half) * half:]).reshape(-1, half).max(axis=1)
    floor = np.median(blocks)
    spike = x.copy()
    spike[-3 * half] = 40 * floor                            # one half cycle high: no event
    assert np.isnan(events(spike)[0])


def test_an_onset_older_than_twelve_cycles_of_the_octaves_bottom_is_no_event():
    # 12 cycles of 5 Hz: 2.4 s. A unit ringdown of zeta 0.1 at 8 Hz stays above 4 times the
    # noise's median peak (about 3e-3) for ln(1 / 0.012) / 5.03 = 0.88 s: begun 4 s ago,
    # none of it is in the last 2.4 s (3.2 s ago, its last 0.1 s is, and it is an event).
    old = ringdown_at_end(2500, 8.0, 0.1, 8.0 * 4.0)
    young = ringdown_at_end(2500, 8.0, 0.1, 8.0 * 2.0)
    assert np.isnan(events(old)[0])
    assert events(young)[0] == pytest.approx(8.0, rel=0.05)


def test_an_event_below_the_search_a_constant_window_or_a_short_one_is_none():
    import warnings
    x = ringdown_at_end(2500, 6.0, 0.1, 5.0)
    assert np.isnan(events(x, search_low=7.0)[0])
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert np.isnan(events(np.full(2500, 3.0))[0])      # no peak: the median is 0
    assert np.isnan(events(x[-31:])[0])                    # fewer than 8 half cycles
    assert np.isfinite(events(x[-400:])[0])


def test_the_octaves_searched_as_one_batch_find_what_each_finds_alone():
    # Three octaves at three rates, each with its own filters' gain, rows full and filling,
    # a line, noise, a free decay 5 cycles old (an event): the batch is the octaves' own.
    rng = np.random.default_rng(4)
    plan = BandPlan(dataclasses.replace(SETTINGS, window=10.0, max_frequency=100.0), 1000.0)
    items, truth = [], []
    for k, f in ((0, 71.0), (2, 17.3), (3, 9.1)):
        band = plan.bands[k]
        size = int(round(band.run_s * band.rate))
        t = np.arange(size) / band.rate
        line = np.sin(2 * np.pi * f * t)
        decay = np.where(t > t[-1] - 5 / f, np.exp(-0.05 * 2 * np.pi * f * (t - t[-1] + 5 / f))
                         * np.sin(2 * np.pi * f * (t - t[-1] + 5 / f)), 0.0)
        x = np.stack([line, np.zeros(size), decay, line]) + 1e-3 * rng.normal(size=(4, size))
        lengths = np.array([size, size, size, int(round(0.6 * band.detect_s * band.rate))])
        items.append(BandWindows(x, lengths, band.rate, band, lambda v, k=k: plan.gain(k, v),
                                 120.0 if k == 0 else None))
        truth.append(f)
    batch = candidates_of_bands(items)
    for item, found, f in zip(items, batch, truth):
        alone = candidates_of(*item)
        for a, b in zip(alone, found):
            np.testing.assert_allclose(a, b, rtol=1e-12)
        np.testing.assert_allclose(found[0][[0, 3]], f, rtol=0.01)
        assert found[0][2] == pytest.approx(f, rel=0.03)      # a candidate, refined by the fits
        assert np.isnan(found[0][1])


# ---- rows, batches and boundaries ----------------------------------------------------------


def test_each_row_is_searched_as_alone():
    # Full, exactly full, filling and unobservable rows together: each as on its own.
    x = np.stack([sine(600, 7.3) + noise(600), sine(600, 8.0) + noise(600, 1),
                  sine(600, 6.1) + noise(600, 2), sine(600, 9.0) + noise(600, 3)])
    lengths = np.array([600, DETECT, 160, 10])
    together = find(x, lengths)
    for k in range(4):
        alone = find(x[k:k + 1], lengths[k:k + 1])
        for a, b in zip(together, alone):
            assert a[k] == pytest.approx(b[0], rel=1e-12, nan_ok=True)
    assert np.isinf(together[1][3])


def test_a_window_of_exactly_the_spectral_length_is_a_full_one():
    x = sine(600, 7.3) + noise(600)
    full = find(x)
    exact = find(x[-DETECT:])
    assert exact[0][0] == pytest.approx(full[0][0], rel=1e-12)


def test_a_row_with_no_sample_warns_of_nothing():
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        candidates, observed, _ = find(np.zeros((1, 100)), [0])
    assert np.isnan(candidates[0]) and np.isinf(observed[0])


def test_sixteen_samples_are_the_fewest_searched_where_three_cycles_fit():
    # A band whose rate is 2.5 times its top (not a plan's: 8 at least): 3 cycles of 3.75 Hz
    # fit in 16 samples at 20 Hz, and 15 samples are still too few.
    from crb_stability.vibration.bands import Band
    band = Band(low=1.0, high=8.0, level=0, rate=20.0, detect_s=10.0, run_s=10.0,
                highpass=None)
    x = np.zeros((2, 200))
    _, observed, _ = candidates_of(x, np.array([15, 16]), 20.0, band, lambda f: np.ones_like(f),
                                   None)
    assert np.isinf(observed[0]) and observed[1] == pytest.approx(3.75)


def test_a_line_above_the_limit_looked_up_to_is_not_said():
    x = sine(DETECT, 14.0) + noise(DETECT)
    assert np.isnan(find(x, above=12.0)[2][0])
    assert find(x, above=15.0)[2][0] == pytest.approx(14.0, rel=0.02)


def test_the_spectral_stage_sees_a_faint_burst_in_the_last_quarter_by_its_recent_spans(
        monkeypatch):
    # The event search left out, so that only the spectra can see it: 3 times the noise over
    # the window's last quarter, which the full window's Welch misses (RECENT_SPANS 0: NaN).
    monkeypatch.setattr(detect, '_events', lambda x, low, high, search_low:
                        np.full(x.shape[0], np.nan))
    size = DETECT // 4
    x = noise(DETECT)
    x[-size:] += sine(size, 7.3, 0.003)
    assert find(x)[0][0] == pytest.approx(7.3, rel=0.03)
    monkeypatch.setattr(detect, 'RECENT_SPANS', 0)
    assert np.isnan(find(x)[0][0])


def test_three_bands_of_one_shape_are_scattered_back_to_their_own_rows():
    items = [BandWindows(np.stack([sine(600, f) + noise(600, k), noise(600, 9 + k)]),
                         np.array([600, 600]), FS, BAND, gain, None)
             for k, f in enumerate((6.2, 7.3, 8.4))]
    for item, found, f in zip(items, candidates_of_bands(items), (6.2, 7.3, 8.4)):
        assert found[0][0] == pytest.approx(f, rel=0.01) and np.isnan(found[0][1])


def test_an_event_does_not_depend_on_an_offset_nor_on_the_other_rows():
    x = ringdown_at_end(2500, 6.0, 0.1, 5.0)
    calm = noise(2500, 5)
    both = events(np.stack([x + 5.0, calm - 2.0, x]))
    assert both[0] == pytest.approx(events(x)[0], rel=1e-9)
    assert np.isnan(both[1]) and both[2] == pytest.approx(events(x)[0], rel=1e-12)


def test_a_ringdown_younger_than_three_of_its_cycles_is_no_event_yet():
    assert np.isnan(events(ringdown_at_end(2500, 6.0, 0.05, 1.5))[0])
    assert events(ringdown_at_end(2500, 6.0, 0.05, 4.0))[0] == pytest.approx(6.0, rel=0.05)


def burst_blocks(samples, blocks, f, seed=0):
    """Return noise with a unit sine at ``f`` [Hz] in the half-cycle blocks ``blocks``."""
    x = noise(samples, seed)
    for block in blocks:
        k = np.arange(4 * block, 4 * block + 4)                # 4 samples a half cycle of 10 Hz
        x[k] += np.sin(2 * np.pi * f * k / FS + 0.7)
    return x


def test_an_events_newest_pair_is_looked_for_fifty_pairs_back_and_no_further():
    # 12 cycles of the octave's bottom (5 Hz at 83.3 Hz: 200 samples) in blocks of 4: the
    # newest 50 pairs. 2 500 samples: 625 blocks, pairs 0-623; the newest 50 from pair 574.
    assert int(np.ceil(detect.EVENT_CYCLES / (BAND.low / FS) / 4 - 1e-9)) == 50
    assert np.isfinite(events(burst_blocks(2500, [574, 575], 8.0))[0])
    assert np.isnan(events(burst_blocks(2500, [573, 574], 8.0))[0])
    assert np.isfinite(events(burst_blocks(2500, [573, 574, 575], 8.0))[0])


def test_an_events_record_starts_at_its_first_high_block_and_never_wraps_around():
    # Three high blocks from the window's first: the record starts at block 0, 32 samples,
    # 3 cycles of 7.9 Hz; from block 1 it would hold 2.6.
    assert events(burst_blocks(32, [0, 1, 2], 8.6))[0] == pytest.approx(7.86, abs=0.05)
    # A pair at the window's start and a lone high half cycle at its end: the walk back
    # stops at block 0 (it does not read the last block as the one before it).
    x = burst_blocks(204, [0, 1], 8.0)
    x[-2] += 1.0
    assert events(x)[0] == pytest.approx(6.37, abs=0.05)


def test_an_events_walk_back_steps_over_one_low_half_cycle():
    # High, low, high, high, then quiet, in 8 blocks: the record starts at block 0, 32
    # samples, 3 cycles of 9.3 Hz; from block 2 it would hold 2.7, and be no event.
    found = events(burst_blocks(32, [0, 2, 3], 8.6))[0]
    assert BAND.low <= found <= BAND.high and 32 * found / FS >= 3.0


def notch(frequency):
    """Return a filter's gain: 0.05 from 7 to 8 Hz, 1 elsewhere."""
    frequency = np.asarray(frequency, dtype=float)
    return np.where((frequency >= 7.0) & (frequency <= 8.0), 0.05, 1.0)


def test_a_line_in_a_notch_of_the_filters_is_seen_at_its_strength_before_them():
    # Noise and a 7.5 Hz line through a notch (zero-phase, by the FFT): the line and the
    # noise about it are 26 dB down, the floor beside it is not. Divided by the filters' gain
    # (whitened), the line stands out of a flat floor; as read, under the floor beside it.
    rng = np.random.default_rng(3)
    raw = rng.normal(size=DETECT) + 0.3 * np.sin(2 * np.pi * 7.5 * np.arange(DETECT) / FS)
    spectrum = np.fft.rfft(raw) * notch(np.fft.rfftfreq(DETECT, 1.0 / FS))
    x = np.fft.irfft(spectrum, DETECT)[None, :]
    lengths = np.array([DETECT])
    assert candidates_of(x, lengths, FS, BAND, notch, None)[0][0] == pytest.approx(7.5, abs=0.1)
    flat = (lambda f: np.ones_like(np.asarray(f, dtype=float)))
    assert np.isnan(candidates_of(x, lengths, FS, BAND, flat, None)[0][0])


def test_a_lone_high_half_cycle_at_the_windows_end_is_not_before_its_first_block():
    # A pair at blocks 1 and 2, block 0 low: the record starts at block 1. A lone high block
    # at the window's end changes nothing (it is no pair, and not the one before block 1).
    x = burst_blocks(204, [1, 2], 8.0)
    alone = events(x)[0]
    x[-2] += 1.0
    assert np.isfinite(alone) and events(x)[0] == alone


@pytest.mark.parametrize('f, kink', [(0.0314, 0.0), (0.05, 0.0), (0.0314, 3.0)])
def test_an_events_record_is_twelve_cycles_of_the_top_from_its_first_high_block(f, kink):
    # In cycles per sample: a band's top of 0.125 (half cycles of 4 samples), 12 of its cycles
    # 96 samples. A clean ringdown from block 400 on, a 100 times stronger line from 96 samples
    # later: the record is the ringdown's alone, its pole exact (|pole| = 2 pi f hypot(1,
    # zeta)). At 0.0314 the 96 samples hold 3.01 cycles: in, where 95 would hold 2.98; 97
    # would take in the line (20 whole cycles: the window's mean stays 0), and its pole moves.
    # With a kink's decay at the onset (3 exp(-0.5 k)), the pencil lists its real pole first,
    # at 0.0796 "cycles" a sample: no oscillation.
    onset, samples, zeta = 1600, 1896, 0.002
    k = np.arange(samples - onset)
    x = 1e-9 * np.random.default_rng(0).normal(size=samples)
    x[onset:] += np.exp(-zeta * 2 * np.pi * f * k) * np.sin(2 * np.pi * f * k) + kink * np.exp(
        -0.5 * k)
    x[onset + 96:] += 100.0 * np.cos(2 * np.pi * 0.1 * np.arange(samples - onset - 96))
    found = _events(x[None, :], 0.03, 0.125, np.array([0.03]))
    assert found[0] == pytest.approx(f * np.hypot(1.0, zeta), rel=1e-7)
