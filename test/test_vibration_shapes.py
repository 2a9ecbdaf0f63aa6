"""
The shape of an oscillation in time (vibration.shapes), on signals whose shape is known.

Sines of a known amplitude and phase, growths and decays of a known rate, onsets at a known
sample, randomly excited modes (bench.arm_streams.Mode) and noise. Every expected value is the
signal's own construction.
"""

import warnings

from bench.arm_streams import Mode
from crb_stability.vibration import shapes
from crb_stability.vibration.shapes import (crosses_regularly, cycle_amplitudes, free_decay,
                                            grows_steadily, growth_onset, half_cycle_peaks,
                                            residual_oscillation, ringdown_onset, rose_at,
                                            stands_out, steady_amplitude)
import numpy as np
import pytest

FS = 200.0
NOVELTY = shapes.GROWTH_NOVELTY


def sine(f, cycles, amplitude=1.0, phase=0.3, offset=0.0, fs=FS, rate=0.0):
    """Return amplitude exp(rate w t) sin(w t + phase) + offset over ``cycles`` cycles."""
    t = np.arange(int(round(cycles * fs / f))) / fs
    w = 2 * np.pi * f
    return amplitude * np.exp(rate * w * t) * np.sin(w * t + phase) + offset


# ---- cycle amplitudes and steadiness -----------------------------------------------------


@pytest.mark.parametrize('f, phase, offset', [(10.0, 0.3, 0.0), (7.3, 2.0, 0.5),
                                              (23.0, -1.0, -2.0)])
def test_cycle_amplitudes_are_exact_for_a_sine_whatever_its_phase_and_period(f, phase, offset):
    # 7.3 and 23 Hz at 200 Hz: 27.4 and 8.7 samples a cycle, no whole number.
    x = sine(f, 12.4, 2.5, phase, offset)
    amplitudes = cycle_amplitudes(x, FS, f)
    assert amplitudes.size == x.size // int(round(FS / f))
    assert amplitudes == pytest.approx(2.5, rel=1e-9)


def test_cycle_amplitudes_follow_a_growth_cycle_by_cycle_from_the_newest():
    f, rate = 10.0, 0.02
    x = sine(f, 10.5, rate=rate)                  # 210 samples: 10 whole cycles of 20
    amplitudes = cycle_amplitudes(x, FS, f)
    assert amplitudes.size == 10
    # The newest cycle ends at the last sample; each cycle's amplitude is the envelope at its
    # middle within a fraction of the growth over one cycle.
    ends = x.size - 20 * np.arange(10)[::-1]
    middle = (ends - 10.5) / FS
    expected = np.exp(rate * 2 * np.pi * f * middle)
    assert amplitudes == pytest.approx(expected, rel=3e-3)
    assert np.all(np.diff(amplitudes) > 0)


def test_a_noisy_sustained_sine_over_fifty_cycles_is_steady_at_its_amplitude():
    rng = np.random.default_rng(0)
    f = 10.0
    x = sine(f, 60.0, 2e-4) + rng.normal(0, 2e-5, int(60 * FS / f))
    assert steady_amplitude(x, FS, f) == pytest.approx(2e-4, rel=0.01)
    # Its median: the few cycles of a growth that reached the past do not move it.
    x[-3 * int(FS / f):] *= 1.5
    assert steady_amplitude(x, FS, f) == pytest.approx(2e-4, rel=0.01)


def test_fewer_than_the_steady_cycles_are_no_steady_oscillation():
    f = 10.0
    assert np.isnan(steady_amplitude(sine(f, shapes.STEADY_CYCLES - 0.5), FS, f))
    assert steady_amplitude(sine(f, shapes.STEADY_CYCLES), FS, f) == pytest.approx(1.0)


def test_a_sine_whose_amplitude_wanders_beyond_the_spread_is_no_steady_oscillation():
    f = 10.0
    t = np.arange(int(60 * FS / f)) / FS
    # log amplitude w sin(...) over whole periods: its median |deviation| is w sin(pi / 4),
    # its spread 1.4826 x 0.7071 w = 1.048 w; 0.05 at w = 0.0477 (over 60 cycles, about).
    for wander, steady in ((0.04, True), (0.06, False)):
        x = np.exp(wander * np.sin(2 * np.pi * t / 3.0)) * np.sin(2 * np.pi * f * t)
        assert np.isfinite(steady_amplitude(x, FS, f)) == steady


def test_silence_is_no_steady_oscillation():
    assert np.isnan(steady_amplitude(np.zeros(2000), FS, 10.0))


def test_no_stretch_of_a_randomly_excited_slow_mode_is_steady():
    # The threshold's claim: 50-cycle stretches of a zeta 0.005 mode spread by more than 0.05.
    rng = np.random.default_rng(7)
    f, fs, stretches = 1.0, 20.0, 2000
    t = np.arange(int(stretches * shapes.STEADY_CYCLES * fs)) / fs
    y = Mode(f, 0.005).random(rng, t, 1.0) + 0.01 * rng.normal(size=t.size)
    for x in y.reshape(stretches, -1)[:200]:
        assert np.isnan(steady_amplitude(x, fs, f))
    spread = np.log(cycle_amplitudes(y, fs, f)).reshape(stretches, -1).std(axis=1)
    assert spread.min() > shapes.STEADY_SPREAD


# ---- a growth stands out -----------------------------------------------------------------


def grown(cycles_before, cycles_after, rate, noise=0.0, seed=0, f=10.0):
    """Return a sustained unit sine that grows at ``rate`` (minus zeta) after its past."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round((cycles_before + cycles_after) * FS / f))) / FS
    onset = cycles_before / f
    envelope = np.exp(rate * 2 * np.pi * f * np.maximum(t - onset, 0.0))
    return envelope * np.sin(2 * np.pi * f * t + 0.4) + noise * rng.normal(size=t.size)


def test_a_steady_oscillation_that_grows_by_the_growth_factor_stands_out():
    f = 10.0
    recent = int(5 * FS / f)
    # Growth by 1.3 needs ln 1.3 / (2 pi 0.02) = 2.09 cycles; the newest cycle's middle.
    assert stands_out(grown(60, 5, 0.02, 0.01), recent, FS, f, NOVELTY)
    # x 1.15 in 5 cycles:
    assert not stands_out(grown(60, 5, 0.005, 0.01), recent, FS, f, NOVELTY)


def test_the_newest_cycle_must_reach_the_growth_factor_times_the_steady_past():
    f = 10.0
    recent = int(5 * FS / f)
    # 0.2 mm: the factor multiplies the past's amplitude (at 1, it could divide it).
    x = 2e-4 * np.concatenate([sine(f, 60.0, phase=0.0), sine(f, 5.0, phase=0.0)])
    for factor, out in ((shapes.GROWTH_FACTOR * 1.001, True),
                        (shapes.GROWTH_FACTOR * 0.999, False)):
        y = x.copy()
        y[-int(FS / f):] *= factor
        assert stands_out(y, recent, FS, f, NOVELTY) == out


def test_a_randomly_excited_mode_that_rises_does_not_stand_out():
    # Its past is no steady oscillation, and a rise of 1.87 is far from 4 RMS envelopes.
    rng = np.random.default_rng(3)
    f = 10.0
    t = np.arange(int(65 * FS / f)) / FS
    past = Mode(f, 0.01).random(rng, t, 1.0)[:int(60 * FS / f)]
    level = np.sqrt(2) * past.std()
    rise = level * grown(0, 5, 0.02, f=f)
    assert not stands_out(np.concatenate([past, rise]), rise.size, FS, f, NOVELTY)


def test_a_growth_out_of_noise_stands_out_at_the_novelty_factor():
    rng = np.random.default_rng(4)
    f = 10.0
    period = int(FS / f)
    noise = rng.normal(0, 1.0, int(40 * FS / f))
    envelope = np.sqrt(2) * np.sqrt(np.mean(noise[:-5 * period] ** 2))
    for novelty in (shapes.GROWTH_NOVELTY, shapes.GROWTH_NOVELTY_SEEN):
        for factor, out in ((novelty * 1.001, True), (novelty * 0.999, False)):
            x = noise.copy()
            x[-period:] = 0.0
            x[-period // 2] = factor * envelope
            assert stands_out(x, 5 * period, FS, f, novelty) == out
    assert (shapes.GROWTH_NOVELTY, shapes.GROWTH_NOVELTY_SEEN) == (4.0, 6.0)


def test_without_the_past_cycles_nothing_stands_out():
    f = 10.0
    period = int(FS / f)
    for past_cycles, out in ((shapes.GROWTH_PAST_CYCLES, True),
                             (shapes.GROWTH_PAST_CYCLES - 0.5, False)):
        x = np.concatenate([0.01 * np.random.default_rng(5).normal(
            size=int(past_cycles * period)), grown(0, 5, 0.02, f=f)])
        assert stands_out(x, 5 * period, FS, f, NOVELTY) == out


def test_at_fewer_than_three_samples_a_cycle_the_newest_cycle_is_two_samples():
    rng = np.random.default_rng(8)
    f = FS / 2.2
    x = rng.normal(0, 1.0, 200)
    envelope = np.sqrt(2) * np.sqrt(np.mean(x[:-10] ** 2))
    x[-10:] = 0.0
    x[-3] = 10.0 * envelope                # before the newest two samples
    assert not stands_out(x, 10, FS, f, NOVELTY)
    x[-2] = 10.0 * envelope
    assert stands_out(x, 10, FS, f, NOVELTY)


# ---- a growth rises steadily -------------------------------------------------------------


def test_a_small_growth_rises_steadily_as_a_large_one():
    f = 10.0
    assert grows_steadily(1e-4 * sine(f, 5.0, rate=0.02), FS, f)


def test_a_growth_at_three_samples_a_cycle_rises_steadily():
    f = FS / 3.0
    x = sine(f, 4.0, rate=0.05)
    assert x.size == 12
    assert cycle_amplitudes(x, FS, f).size == 4
    assert grows_steadily(x, FS, f)


def test_a_growth_that_rises_in_every_cycle_but_mostly_in_one_is_no_steady_growth():
    f = 10.0
    for levels, steady in (([1.0, 1.05, 1.1, 1.15, 1.2, 1.9], False),
                           ([1.0, 1.1, 1.2, 1.3, 1.45, 1.6], True)):
        x = np.concatenate([a * sine(f, 1.0, phase=0.0) for a in levels])
        assert grows_steadily(x, FS, f) == steady


def test_a_growth_rises_steadily_and_a_sudden_onset_does_not():
    f = 10.0
    assert grows_steadily(sine(f, 5.0, rate=0.02), FS, f)
    assert not grows_steadily(sine(f, 5.0), FS, f)
    assert not grows_steadily(sine(f, 5.0, rate=-0.02), FS, f)
    # A stop's ringdown: quiet, then a jump and a decay.
    onset = np.concatenate([0.01 * sine(f, 2.0), sine(f, 3.0, rate=-0.005)])
    assert not grows_steadily(onset, FS, f)


def test_steady_growth_needs_four_cycles_and_the_growth_factor_in_all():
    f = 10.0
    assert not grows_steadily(sine(f, 3.9, rate=0.05), FS, f)
    assert grows_steadily(sine(f, 4.0, rate=0.05), FS, f)
    # Over 5 whole cycles the swing rises by exp(4 x 2 pi zeta) from the first to the last.
    limit = np.log(shapes.GROWTH_FACTOR) / (4 * 2 * np.pi)
    assert grows_steadily(sine(f, 5.0, rate=limit * 1.01), FS, f)
    assert not grows_steadily(sine(f, 5.0, rate=limit * 0.99), FS, f)


def test_steady_growth_rises_in_most_cycles_and_no_one_cycle_carries_half_of_it():
    f, period = 10.0, int(FS / 10.0)
    swing = {True: [1.0, 1.1, 1.2, 1.3, 1.45, 1.6], False: [1.0, 1.0, 1.0, 1.0, 1.1, 1.6]}
    for steady, levels in swing.items():
        x = np.concatenate([a * sine(f, 1.0, phase=0.0) for a in levels])
        assert grows_steadily(x, FS, f) == steady
    # Three rises of five (0.6): steady; two of five: not.
    for levels, steady in (([1.0, 1.2, 1.2, 1.45, 1.45, 1.75], True),
                           ([1.0, 1.0, 1.0, 1.0, 1.45, 1.75], False)):
        x = np.concatenate([a * sine(f, 1.0, phase=0.0) for a in levels])
        assert x.size == 6 * period
        assert grows_steadily(x, FS, f) == steady


# ---- ringdowns: their onset, their rise --------------------------------------------------


def ringdown_after(quiet_cycles, f=10.0, zeta=0.03, cycles=10.0, level=1e-3, seed=0):
    """Return noise of ``level`` then a unit ringdown, and the onset's index."""
    rng = np.random.default_rng(seed)
    quiet = level * rng.normal(size=int(round(quiet_cycles * FS / f)))
    ring = sine(f, cycles, rate=-zeta, phase=0.0) + level * rng.normal(
        size=int(round(cycles * FS / f)))
    return np.concatenate([quiet, ring]), quiet.size


@pytest.mark.parametrize('quiet_cycles', [4.0, 6.3, 9.5])
def test_a_ringdown_that_the_fit_follows_starts_within_a_half_cycle_after_its_onset(
        quiet_cycles):
    f, zeta = 10.0, 0.03
    x, onset = ringdown_after(quiet_cycles)
    sigma = zeta * 2 * np.pi * f                   # the decay rate [1/s]
    end = np.exp(-sigma * (x.size - onset) / FS)
    start = ringdown_onset(x, FS, f, sigma, end, follows=True)
    half = int(FS / (2 * f))
    assert onset <= start <= onset + 2 * half


def test_a_ringdown_the_fit_does_not_follow_starts_after_its_largest_half_cycle():
    f = 10.0
    x, onset = ringdown_after(6.0, zeta=0.2, cycles=20.0)     # died into the noise
    half = int(FS / (2 * f))
    start = ringdown_onset(x, FS, f, 0.0, 1e-3, follows=False)
    # The largest half cycle is the first or second after the onset; the decay is taken
    # from the block after it.
    assert onset + half <= start <= onset + 3 * half
    assert (x.size - start) % half == 0


def record_of_peaks(peaks, half=10):
    """Return a record whose half-cycle peaks about its mean are ``peaks`` exactly."""
    blocks = np.zeros((len(peaks), half))
    blocks[:, 0], blocks[:, 1] = peaks, -np.asarray(peaks)      # each block's mean is 0
    return blocks.ravel()


def on_curve(ratios, sigma, amplitude_end=1e-3, half=10):
    """Return half-cycle peaks at ``ratios`` times the fit's envelope at each block's middle."""
    blocks = len(ratios)
    age = (blocks - np.arange(blocks) - 0.5) * half / FS
    return amplitude_end * np.exp(sigma * age) * np.asarray(ratios)


def test_the_fits_envelope_is_compared_at_each_half_cycles_middle():
    half = 10
    # Over half a block (0.025 s) the curve moves by 1.3 times; each block within 1.5 of it,
    # but off it by 1.4 or 1 / 1.4 in pairs: half a block earlier or later puts pairs off.
    sigma = np.log(1.3) / (0.5 * half / FS)
    ratios = [1.4, 1.4, 0.7, 0.7] * 4
    x = record_of_peaks(on_curve(ratios, sigma))
    assert ringdown_onset(x, FS, 10.0, sigma, 1e-3, follows=True) == half


@pytest.mark.parametrize('ratios, start_block', [
    ([1.0, 2.0] + [1.0] * 10, 1),           # one block off the curve is no onset
    ([2.0, 2.0, 2.0] + [1.0] * 9, 4),       # the newest block with two off before it, + 1
    ([0.5, 0.5] + [1.0] * 10, 3),
])
def test_a_ringdown_begins_after_the_newest_two_blocks_off_its_curve(ratios, start_block):
    half, sigma = 10, 3.0
    x = record_of_peaks(on_curve(ratios, sigma))
    assert ringdown_onset(x, FS, 10.0, sigma, 1e-3, follows=True) == start_block * half


def test_a_record_shorter_than_a_half_cycle_has_its_onset_at_its_end():
    x = np.ones(7)
    assert ringdown_onset(x, FS, 10.0, 1.0, 1.0, follows=True) == x.size


# ---- where a growth began ----------------------------------------------------------------


def steady_then_growing(steady_blocks, growth_blocks, sigma, half=10, level=1e-4):
    """
    Return half-cycle peaks (steady, then growing) and the envelope at the record's end.

    ``level`` for ``steady_blocks``, then growing at ``sigma`` [1/s] (< 0); the end is half a
    block after the newest block's middle.
    """
    age = (growth_blocks - np.arange(growth_blocks) - 0.5) * half / FS
    growth = level * np.exp(sigma * (age - age[0]))
    return np.concatenate([np.full(steady_blocks, level), growth]), level * np.exp(-sigma * age[0])


def test_a_long_growth_begins_where_it_left_the_steady_past_though_the_fits_rate_is_off():
    # 120 half cycles (60 cycles at 10 Hz) of growth at zeta -0.02 after 40 steady ones; the
    # recent fit's rate 10 % low: its curve leaves the envelope by 1.5 after ln 1.5 / (0.1
    # |sigma| half / FS) = 64.5 half cycles, 55 into the growth.
    half, sigma, steady = 10, -0.02 * 2 * np.pi * 10.0, 40
    peaks, end = steady_then_growing(steady, 120, sigma)
    x = record_of_peaks(peaks)
    early = ringdown_onset(x, FS, 10.0, 0.9 * sigma, end, follows=True)
    assert (steady + 120 - 66) * half <= early <= (steady + 120 - 64) * half
    start = growth_onset(x, FS, 10.0, 0.9 * sigma, end)
    # Going back past the growth's start, the curve falls below the steady level by 1.5 in
    # ln 1.5 / (|sigma| half / FS) = 5.1 half cycles: the onset within 7 blocks before it.
    blocks_off = np.log(1.5) / (abs(sigma) * half / FS)
    assert (steady - np.ceil(blocks_off) - 1) * half <= start <= steady * half
    assert start == growth_onset(x, FS, 10.0, sigma, end)      # the exact rate: the same


def test_a_young_growth_on_a_steady_past_goes_back_a_few_half_cycles_at_most():
    # 10 half cycles of growth after 100 steady: the first onset 4 blocks before it (the
    # curve 1.5 below the steady level after 5.1 half cycles). A line over steady blocks and
    # the growth reads a lower rate the more steady blocks it holds: within a quarter of the
    # growth's over 4, not over 10 (least squares over 14 and 20 points: 0.84 and 0.54 of it),
    # so the onset goes back a few blocks at most, never 10.
    sigma = -0.02 * 2 * np.pi * 10.0
    peaks, end = steady_then_growing(100, 10, sigma)
    x = record_of_peaks(peaks)
    # Steady blocks more than ln(1.5 end / level) / |sigma| = 0.797 s old are off: 93 and
    # older; the decay is taken from the block two after the newest of them.
    assert ringdown_onset(x, FS, 10.0, sigma, end, follows=True) == 95 * 10
    start = growth_onset(x, FS, 10.0, sigma, end)
    assert 90 * 10 < start <= 95 * 10
    for steady, share in ((4, 0.84), (10, 0.54)):
        level = np.log(np.concatenate([np.full(steady, 1.0), np.exp(0.0628 * np.arange(1, 11))]))
        assert np.polyfit(np.arange(level.size), level, 1)[0] / 0.0628 == pytest.approx(
            share, abs=0.01)


@pytest.mark.parametrize('share, moves', [(0.24, True), (0.26, False)])
def test_a_refit_is_taken_only_within_a_quarter_of_the_recent_fits_rate(share, moves):
    # A pure growth from the record's start at the recent fit's rate times 1 + share: the
    # refit reads that rate, and goes back further only when it is close enough.
    assert shapes.GROWTH_RATE_TOLERANCE == 0.25
    sigma = -0.02 * 2 * np.pi * 10.0
    peaks, end = steady_then_growing(0, 200, sigma * (1 + share))
    x = record_of_peaks(peaks)
    first = ringdown_onset(x, FS, 10.0, sigma, end, follows=True)
    assert first > 0
    assert (growth_onset(x, FS, 10.0, sigma, end) < first) == moves


def test_a_growth_onset_refits_from_four_half_cycles_on_and_at_the_right_age():
    # A pure growth at sigma -11 /s over 30 half cycles, the recent fit's rate 15 % low: its
    # curve is off by ln 1.5 from 5.5 half cycles back (0.15 x 11 x 5.5 x 0.05 = 0.45; at
    # 4.5: 0.37), so the first onset leaves 4 blocks; a line over them reads the growth
    # exactly (its level half a block past the newest block's middle; a block further, 1.73
    # times off, it would follow nothing) and the whole record follows it. Fewer blocks:
    sigma = -11.0
    peaks, end = steady_then_growing(0, 30, sigma)
    x = record_of_peaks(peaks)
    assert ringdown_onset(x, FS, 10.0, 0.85 * sigma, end, follows=True) == (30 - 4) * 10
    assert growth_onset(x, FS, 10.0, 0.85 * sigma, end) == 10
    # At -13 /s the curve is off from 4.5 half cycles back (0.44; at 3.5: 0.34): 3 blocks,
    # too few for a line; the first onset stays.
    peaks, end = steady_then_growing(0, 30, -13.0)
    x = record_of_peaks(peaks)
    assert ringdown_onset(x, FS, 10.0, 0.85 * -13.0, end, follows=True) == (30 - 3) * 10
    assert growth_onset(x, FS, 10.0, 0.85 * -13.0, end) == (30 - 3) * 10


def test_a_zero_half_cycle_in_a_growth_is_fitted_by_no_line():
    # A half cycle at its mean (a dropout bridged flat) has no log: the first onset stays.
    sigma = -0.02 * 2 * np.pi * 10.0
    peaks, end = steady_then_growing(20, 60, 0.8 * sigma)
    peaks[50] = 0.0
    x = record_of_peaks(peaks)
    first = ringdown_onset(x, FS, 10.0, sigma, end, follows=True)
    assert 10 < first < 50 * 10
    with warnings.catch_warnings():
        warnings.simplefilter('error')            # and no log of 0 is taken
        assert growth_onset(x, FS, 10.0, sigma, end) == first


@pytest.mark.parametrize('peaks, start_block', [
    ([5.0, 1.0, 2.0, 1.0], 1),                             # the largest, the oldest block
    ([1.0] * 30 + [9.0] + [1.0] * 19 + [3.0] + [1.0] * 49, 51),   # the largest is 69 old
])
def test_a_ringdown_that_died_begins_after_its_largest_half_cycle_in_reach(
        peaks, start_block):
    # Within reach: the newest 2 x RINGDOWN_MAX_CYCLES half cycles.
    half = 10
    x = record_of_peaks(peaks)
    assert ringdown_onset(x, FS, 10.0, 0.0, 1.0, follows=False) == start_block * half


def test_an_envelope_that_follows_the_fit_throughout_starts_at_the_first_block():
    f, zeta = 10.0, 0.03
    x = sine(f, 10.0, rate=-zeta, phase=0.0)
    sigma = zeta * 2 * np.pi * f
    start = ringdown_onset(x, FS, f, sigma, np.exp(-sigma * x.size / FS), follows=True)
    assert start == int(FS / (2 * f))


def test_a_ringdown_rose_at_its_onset_and_a_wander_did_not():
    f = 10.0
    x, onset = ringdown_after(6.0, level=1e-3)
    assert rose_at(x, onset, FS, f)
    # The same decay after a swing of a third of its first cycle, and of more.
    period = int(FS / f)
    for before, rose in ((0.99 / 3, True), (1.01 / 3, False)):
        y = x.copy()
        y[onset - 2 * period] = before * np.abs(x[onset:onset + period]).max()
        assert rose_at(y, onset, FS, f) == rose


def test_an_onset_without_the_cycles_before_it_cannot_be_told():
    f, period = 10.0, int(FS / 10.0)
    x, onset = ringdown_after(shapes.RISE_CYCLES + 1)
    assert rose_at(x, (shapes.RISE_CYCLES + 1) * period, FS, f)
    assert not rose_at(x, (shapes.RISE_CYCLES + 1) * period - 1, FS, f)
    # The first cycle after the onset must be in the record: up to its last sample.
    y = x.copy()
    y[-period:] *= 100.0
    assert rose_at(y, x.size - period, FS, f)
    assert not rose_at(y, x.size - period + 1, FS, f)


def test_the_cycles_before_an_onset_reach_back_from_a_cycle_before_it():
    f, period = 10.0, int(FS / 10.0)
    x, onset = ringdown_after(6.0, level=1e-3)
    before = shapes.RISE_CYCLES * period
    y = x.copy()
    y[onset - period - before] = np.abs(x[onset:onset + period]).max()   # its oldest sample
    assert not rose_at(y, onset, FS, f)
    y = x.copy()
    y[onset - period - before - 1] = np.abs(x[onset:onset + period]).max()   # one older
    assert rose_at(y, onset, FS, f)


def test_a_rise_of_exactly_the_rise_factor_is_a_rise():
    f, period = 10.0, int(FS / 10.0)
    x = np.zeros(10 * period)
    onset = 6 * period
    x[onset + 3] = 3.0
    x[onset - 2 * period] = 1.0            # 1/3 of 3.0 (exactly, in floating point)
    assert rose_at(x, onset, FS, f)
    x[onset - 2 * period] = np.nextafter(1.0, 2.0)
    assert not rose_at(x, onset, FS, f)


def test_at_fewer_than_three_samples_a_cycle_the_cycle_after_an_onset_is_two_samples():
    f = FS / 2.2
    x = np.zeros(40)
    onset = 20
    x[onset - 5] = 1.0                     # within the 3 cycles (7 samples) before
    x[onset + 2] = 30.0                    # the third sample after the onset: not in it
    assert not rose_at(x, onset, FS, f)
    x[onset + 1] = 30.0
    assert rose_at(x, onset, FS, f)


# ---- a free decay leaves no oscillation in its residual ----------------------------------

@pytest.mark.parametrize('phase', [0.0, 1.0, np.pi / 2])
def test_the_oscillation_left_in_a_residual_is_its_amplitude_at_any_phase(phase):
    f = 10.0
    rng = np.random.default_rng(4)
    left = sine(f, 50.0, amplitude=0.5, phase=phase) + 0.1 * rng.normal(size=1000)
    assert residual_oscillation(left, FS, f) == pytest.approx(0.5, rel=0.02)
    # Exactly, without noise: an offset and a slope in each cycle do not count.
    t = np.arange(1000) / FS
    clean = sine(f, 50.0, amplitude=0.5, phase=phase) + 3.0 + 2.0 * t
    assert residual_oscillation(clean, FS, f) == pytest.approx(0.5, rel=1e-9)
    assert residual_oscillation(3.0 + 2.0 * t, FS, f) < 1e-6


def test_noise_alone_leaves_next_to_no_oscillation_and_its_colour_is_taken_out():
    f = 10.0
    noise = np.random.default_rng(5).normal(size=1000)
    # Per cycle of 20 samples, noise alone gives sines of about 0.5 (their square's mean, 4.4
    # / 20 with the slope); less that expectation, what a mean of 50 cycles spreads by.
    assert residual_oscillation(noise, FS, f) < 0.3
    left = sine(f, 50.0, amplitude=0.5) + 0.3 * noise
    white, coloured = residual_oscillation(left, FS, f), residual_oscillation(left, FS, f, 2.0)
    # Colour 2 takes the noise's share of the squared amplitudes out twice: that share, by
    # least squares on cycles of the noise alone (offset, slope, cosine, sine).
    t = np.arange(20) / FS
    design = np.stack([np.ones(20), t, np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)], 1)
    cycles = 0.3 * np.random.default_rng(6).normal(size=(20, 4000))
    coefficients = np.linalg.lstsq(design, cycles, rcond=None)[0]
    share = np.mean(coefficients[2] ** 2 + coefficients[3] ** 2)
    assert white ** 2 - coloured ** 2 == pytest.approx(share, rel=0.1)


def test_fewer_than_two_cycles_leave_nothing_to_measure():
    f = 10.0
    assert residual_oscillation(sine(f, 1.95), FS, f) == 0.0
    assert residual_oscillation(sine(f, 2.0), FS, f) == pytest.approx(1.0, rel=1e-9)
    # At fewer than 5 samples a cycle, a cycle is taken as 5 samples.
    f = FS / 3.0
    x = np.sin(2 * np.pi * f * np.arange(10) / FS)
    assert residual_oscillation(x[:9], FS, f) == 0.0
    assert residual_oscillation(x, FS, f) > 0.5


@pytest.mark.parametrize('zeta', [0.0, 0.003, 0.03])
def test_a_decay_is_free_unless_its_residual_oscillates_by_the_forced_share(zeta):
    f, n = 10.0, 400
    # The decay's RMS envelope over the record, from 2.0 at the start: 2 sqrt((1 - e^-2st) /
    # 2st) (0.75 of 2.0 at zeta 0.003, over 20 cycles).
    sigma_t = zeta * 2 * np.pi * f * n / FS
    rms = np.sqrt((1 - np.exp(-2 * sigma_t)) / (2 * sigma_t)) if zeta else 1.0
    for share, free in ((0.99, True), (1.01, False)):
        left = sine(f, 20.0, amplitude=share * shapes.FORCED_SHARE * 2.0 * rms)
        assert free_decay(left, FS, f, zeta, 2.0, 1.0) == free
    assert free_decay(np.zeros(n), FS, f, zeta, 2.0, 1.0)


def test_a_free_decays_residual_noise_counts_through_its_colour():
    f = 10.0
    noise = sine(f, 20.0, amplitude=0.3) + np.random.default_rng(7).normal(size=400)
    left = residual_oscillation(noise, FS, f, 1.0)
    assert left > 0.1
    # Against a decay whose 8 % is half what the white noise leaves: forced; not where the
    # noise's colour at f (its density there over its mean) explains it.
    start = 0.5 * left / shapes.FORCED_SHARE
    assert not free_decay(noise, FS, f, 0.0, start, 1.0)
    assert free_decay(noise, FS, f, 0.0, start, 100.0)


# ---- a sine crosses zero regularly -------------------------------------------------------


def test_a_sine_crosses_zero_regularly_and_noise_and_pulses_do_not():
    rng = np.random.default_rng(6)
    f = 10.0
    assert crosses_regularly(sine(f, 4.0, offset=3.0), FS, f)
    assert not crosses_regularly(rng.normal(size=400), FS, f)
    pulses = np.zeros(400)
    pulses[::60] = 1.0
    assert not crosses_regularly(pulses, FS, f)
    assert not crosses_regularly(sine(f, 2.5), FS, f)           # fewer than 3 cycles


def lobes(lengths):
    """Return half-sine lobes of alternating sign, of these lengths [samples]: zero mean."""
    return np.concatenate([(-1) ** i * np.sin(np.pi * (np.arange(n) + 0.5) / n)
                           for i, n in enumerate(lengths)])


def test_a_record_shorter_than_the_cycles_does_not_cross_regularly():
    # 30 samples of an 18 Hz sine cross 5 times, 5.6 samples apart: within the tolerance of
    # a 10 Hz half cycle, but 1.5 cycles of 10 Hz are fewer than the 3 needed.
    x = sine(18.0, 2.7)
    assert x.size == 30
    crossings = np.flatnonzero(np.diff(np.signbit(x - x.mean())))
    assert crossings.size == 5 and np.all(np.abs(np.diff(crossings) - 10) <= 5)
    assert not crosses_regularly(x, FS, 10.0)


def test_regular_crossings_are_twice_a_cycle_within_the_tolerance():
    f = 10.0                 # 20 samples a cycle: half cycles of 10, within 5 of it
    assert crosses_regularly(lobes([15, 15, 5, 5, 10, 10]), FS, f)
    assert not crosses_regularly(lobes([16, 16, 4, 4, 10, 10]), FS, f)
    # 6 half cycles in the newest 3 cycles, within one: 8 lobes (7 crossings) are, 9 are not.
    assert crosses_regularly(lobes([8, 7] * 4), FS, f)
    assert not crosses_regularly(lobes([7, 6] * 4 + [8]), FS, f)


def test_half_cycle_peaks_are_the_amplitude_about_the_mean_from_the_newest():
    f = 10.0
    x = sine(f, 6.25, 2.0, phase=np.pi / 2, offset=1.0)     # peaks on samples
    peaks, half = half_cycle_peaks(x, FS, f)
    assert half == 10
    assert peaks.size == x.size // 10
    assert peaks == pytest.approx(2.0, rel=0.02)
    assert half_cycle_peaks(x, FS, 1000.0)[1] == 1
    assert half_cycle_peaks(record_of_peaks([2.0]), FS, f)[0] == pytest.approx([2.0])


def test_a_record_shorter_than_a_half_cycle_has_no_half_cycle_peak():
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        peaks, half = half_cycle_peaks(np.ones(9), FS, 10.0)
    assert peaks.shape == (0,) and half == 10
