"""
The pieces of one band's estimate (vibration.estimate), each against what it must give.

The empty estimate, the rows' write-back, what a row's values may say (:func:`_consistent`),
SSI-COV on rows of several lengths
and estimate_band's bookkeeping (durations, the detection it is given, the derivatives' gain),
on sines and modes of known frequency (bench.arm_streams.Mode).
"""

from types import SimpleNamespace

from bench.arm_streams import Mode
from crb_stability.serde import ERROR, OK, STALE, WARN
from crb_stability.vibration import ESTIMATES, NOTES, VibrationSettings
from crb_stability.vibration.estimate import (_consistent, _rows, _ssi, empty_estimates,
                                              estimate_band, Estimates, put)
import numpy as np
import pytest

FS = 200.0
RINGDOWN, RUNNING, TRANSIENT = (
    ESTIMATES.index(e) for e in ('ringdown', 'running', 'transient'))


@pytest.mark.parametrize('note, level', [('collecting', STALE), ('stale', STALE),
                                         ('no oscillation', OK), ('no fit', OK)])
def test_an_empty_estimate_is_ok_or_stale_with_nothing_in_it(note, level):
    out = empty_estimates(3, note, 2.5)
    assert isinstance(out, Estimates) and len(out) == 19
    np.testing.assert_array_equal(out.level, [level] * 3)
    assert out.level.dtype == out.cause.dtype == out.estimate.dtype == out.note.dtype == np.int8
    for field in out[1:11] + (out.above_band,):
        assert field.shape == (3,) and np.isnan(field).all()
    np.testing.assert_array_equal(out.note, [NOTES.index(note)] * 3)
    np.testing.assert_array_equal(out.cause, [0, 0, 0])
    np.testing.assert_array_equal(out.estimate, [0, 0, 0])
    np.testing.assert_array_equal(out.duration, [2.5] * 3)
    assert out.rate_too_low.dtype == out.above_warn.dtype == bool
    assert not out.rate_too_low.any() and not out.above_warn.any()
    np.testing.assert_array_equal(out.observed_low, [np.inf] * 3)
    # Each field its own array: writing one row of one field changes no other.
    out.frequency[0] = 1.0
    assert np.isnan(out.frequency_low[0]) and np.isnan(out.above_band[0])
    assert np.isnan(empty_estimates(2, 'no fit').duration).all()


def test_put_writes_the_rows_of_every_field():
    out = empty_estimates(4, 'no oscillation')
    part = empty_estimates(2, 'collecting', 7.0)._replace(frequency=np.array([3.0, 4.0]))
    put(out, np.array([1, 3]), part)
    np.testing.assert_array_equal(out.level, [OK, STALE, OK, STALE])
    np.testing.assert_array_equal(out.frequency, [np.nan, 3.0, np.nan, 4.0])
    np.testing.assert_array_equal(out.duration, [np.nan, 7.0, np.nan, 7.0])
    np.testing.assert_array_equal(out.note, [1, 3, 1, 3])


def _row(**values):
    """One estimate row with a frequency, an amplitude and a damping ratio, and these."""
    out = empty_estimates(1, 'no oscillation')
    base = {'frequency': 10.0, 'frequency_low': 9.0, 'frequency_high': 11.0,
            'amplitude': 1e-3, 'amplitude_low': 0.5e-3, 'amplitude_high': 1.5e-3,
            'damping_ratio': 0.02, 'damping_low': 0.01, 'damping_high': 0.03, 'level': OK,
            'estimate': RUNNING}
    base.update(values)
    return out._replace(**{k: np.array([v], dtype=getattr(out, k).dtype)
                           for k, v in base.items()})


def test_a_row_whose_intervals_are_no_wider_than_its_values_keeps_them():
    out = _consistent(_row())
    assert (out.frequency[0], out.frequency_low[0], out.frequency_high[0]) == (10.0, 9.0, 11.0)
    assert (out.amplitude[0], out.amplitude_low[0], out.amplitude_high[0]) == (
        1e-3, 0.5e-3, 1.5e-3)
    assert (out.damping_ratio[0], out.damping_low[0], out.damping_high[0]) == (
        0.02, 0.01, 0.03)
    # An interval exactly as wide as its value is still supported.
    edge = _consistent(_row(frequency_low=5.0, frequency_high=15.0, amplitude_low=0.0,
                            amplitude_high=1e-3))
    assert edge.frequency[0] == 10.0 and edge.amplitude[0] == 1e-3


@pytest.mark.parametrize('field', ['frequency', 'amplitude'])
def test_a_frequency_or_amplitude_wider_than_itself_is_left_out_alone(field):
    value = {'frequency': 10.0, 'amplitude': 1e-3}[field]
    out = _consistent(_row(**{f'{field}_low': 0.0, f'{field}_high': 2.0001 * value}))
    for name in (field, f'{field}_low', f'{field}_high'):
        assert np.isnan(getattr(out, name)[0])
    other = {'frequency': 'amplitude', 'amplitude': 'frequency'}[field]
    assert getattr(out, other)[0] == {'frequency': 10.0, 'amplitude': 1e-3}[other]
    assert out.damping_ratio[0] == 0.02


@pytest.mark.parametrize('low, high', [(np.nan, 0.03), (0.01, np.nan), (-np.inf, 0.03)])
def test_a_damping_ratio_without_a_finite_interval_is_left_out(low, high):
    out = _consistent(_row(damping_low=low, damping_high=high))
    assert np.isnan([out.damping_ratio[0], out.damping_low[0], out.damping_high[0]]).all()
    assert out.frequency[0] == 10.0


def test_a_wide_damping_interval_is_shown():
    out = _consistent(_row(damping_low=-0.5, damping_high=0.5))
    assert (out.damping_ratio[0], out.damping_low[0], out.damping_high[0]) == (0.02, -0.5, 0.5)


@pytest.mark.parametrize('level, estimate, kept', [
    (OK, RUNNING, False), (WARN, RUNNING, False), (OK, RINGDOWN, False),
    (ERROR, RUNNING, True), (OK, TRANSIENT, True), (ERROR, TRANSIENT, True)])
def test_a_negative_damping_ratio_comes_only_with_a_growth_or_a_transient(level, estimate, kept):
    out = _consistent(_row(damping_ratio=-0.02, damping_low=-0.03, damping_high=-0.01,
                           level=level, estimate=estimate))
    assert np.isfinite(out.damping_ratio[0]) == kept
    assert np.isfinite(out.damping_low[0]) == np.isfinite(out.damping_high[0]) == kept
    # Zero is no negative damping ratio.
    zero = _consistent(_row(damping_ratio=0.0, damping_low=-0.01, damping_high=0.01,
                            level=level, estimate=estimate))
    assert zero.damping_ratio[0] == 0.0


def test_the_rows_of_a_batch_are_judged_each_on_its_own():
    rows = [_row(), _row(frequency_high=30.0), _row(damping_ratio=-0.01, damping_low=-0.02,
                                                    damping_high=0.0)]
    batch = Estimates(*(np.concatenate(fields) for fields in zip(*rows)))
    out = _consistent(batch)
    np.testing.assert_array_equal(out.frequency, [10.0, np.nan, 10.0])
    np.testing.assert_array_equal(out.damping_ratio, [0.02, 0.02, np.nan])


def unit(frequency):
    return np.ones_like(np.asarray(frequency, dtype=float))


def test_a_batchs_response_is_asked_for_its_own_rows():
    asked = []

    def response(frequency, ratio, rows):
        asked.append((frequency, ratio, rows))
        return frequency * 2
    rows = np.array([2, 5])
    restricted = _rows(response, rows)
    assert restricted(np.array([1.0, 3.0]), np.array([0.1, 0.2])).tolist() == [2.0, 6.0]
    (frequency, ratio, given), = asked
    assert frequency.tolist() == [1.0, 3.0] and ratio.tolist() == [0.1, 0.2]
    assert given is rows


def test_ssi_cov_reads_each_row_on_its_own_valid_samples():
    # Three rows of randomly excited modes (8, 12, 8 Hz), valid on 3 000, 2 000 and 3 000
    # samples; zeros fill the shorter row's start, which SSI-COV must not read.
    rng = np.random.default_rng(5)
    t = np.arange(3000) / FS
    x = np.stack([Mode(8.0, 0.02).random(rng, t, 1.0), Mode(12.0, 0.02).random(rng, t, 1.0),
                  Mode(8.0, 0.02).random(rng, t, 1.0)])
    x[1, :1000] = 0.0
    x[1, 1000:] = Mode(12.0, 0.02).random(rng, t[:2000], 1.0)
    lengths = np.array([3000, 2000, 3000])
    frequency, ratio, f_half, z_half = _ssi(x, lengths, FS, np.array([8.0, 12.0, 8.0]))
    np.testing.assert_allclose(frequency, [8.0, 12.0, 8.0], rtol=0.02)
    assert ((ratio > 0) & (ratio < 0.05)).all()           # 0.02, over 120 to 180 cycles
    assert (f_half > 0).all() and (z_half > 0).all()
    # The short row alone, on its valid samples only, gives the same.
    alone = _ssi(x[1:2, 1000:], np.array([2000]), FS, np.array([12.0]))
    assert [v[0] for v in alone] == [frequency[1], ratio[1], f_half[1], z_half[1]]
    # With its zeros read as data the short row reads otherwise.
    zeros_read = _ssi(x[1:2], np.array([3000]), FS, np.array([12.0]))
    assert zeros_read[1][0] != ratio[1]


SETTINGS = VibrationSettings(rate_hz=10.0, max_frequency=40.0)
BAND = SimpleNamespace(low=5.0, high=20.0, detect_s=5.0)


def _sines(f=10.0, samples=2000, amplitude=1e-2, seed=6):
    rng = np.random.default_rng(seed)
    t = np.arange(samples) / FS
    return t, amplitude * np.sin(2 * np.pi * f * t) + 1e-5 * rng.normal(size=samples)


def test_estimate_band_finds_a_sustained_sine_and_keeps_the_detections_own_values():
    _, x = _sines()
    rows = np.stack([x, np.zeros_like(x)])
    lengths = np.array([2000, 1])
    found = (np.array([10.0, np.nan]), np.array([5.0, 6.0]), np.array([40.0, 33.0]))
    out = estimate_band(rows, rows, lengths, 1 / FS, BAND, SETTINGS, np.array([2.0, 2.0]),
                        (5.0, 20.0), found=found)
    assert out.frequency[0] == pytest.approx(10.0, rel=1e-3)
    assert out.amplitude[0] == pytest.approx(2.0 * 1e-2, rel=0.01)      # the scale: L
    assert out.estimate[0] == RUNNING and out.level[0] == WARN
    assert np.isnan(out.frequency[1]) and out.note[1] == NOTES.index('no oscillation')
    # The span of the window's samples: 2000 at 200 Hz span 9.995 s; one spans none.
    np.testing.assert_allclose(out.duration, [1999 / FS, 0.0], rtol=1e-12)
    np.testing.assert_array_equal(out.observed_low, [5.0, 6.0])
    np.testing.assert_array_equal(out.above_band, [40.0, 33.0])      # each row's own


def test_estimate_band_searches_itself_without_a_detection():
    _, x = _sines(f=12.0)
    out = estimate_band(x[None, :], x[None, :], np.array([2000]), 1 / FS, BAND, SETTINGS,
                        np.array([1.0]), (5.0, 20.0))
    assert out.frequency[0] == pytest.approx(12.0, rel=1e-3)
    assert out.observed_low[0] == 5.0          # 10 s hold 3 cycles of all the band


@pytest.mark.parametrize('power', [1, 2])
def test_estimate_band_fits_a_velocity_or_position_as_its_derivative(power):
    # x is the band's signal (a sine's integral, power times); level the same: the fits read
    # its central differences, whose gain sin(omega dt) / dt per difference is divided out:
    # the tip amplitude is that of the acceleration-shaped sine, times scale.
    f, amplitude = 10.0, 1e-2
    t = np.arange(2000) / FS
    w = 2 * np.pi * f
    integral = amplitude * np.sin(w * t - power * np.pi / 2) / w ** power
    integral += 1e-9 * np.random.default_rng(7).normal(size=t.size)
    out = estimate_band(integral[None, :], integral[None, :], np.array([2000]), 1 / FS, BAND,
                        SETTINGS, np.array([1.0]), (5.0, 20.0), power=power,
                        found=(np.array([f]), np.array([5.0]), np.array([np.nan])))
    assert out.frequency[0] == pytest.approx(f, rel=1e-3)
    assert out.amplitude[0] == pytest.approx(amplitude, rel=0.01)


def test_estimate_band_divides_the_filters_gain_out_of_the_amplitude():
    _, x = _sines()

    def gain(f):
        return np.full(np.shape(f), 0.5)

    out = estimate_band(x[None, :], x[None, :], np.array([2000]), 1 / FS, BAND, SETTINGS,
                        np.array([1.0]), (5.0, 20.0), gains=(gain, gain),
                        found=(np.array([10.0]), np.array([5.0]), np.array([np.nan])))
    assert out.amplitude[0] == pytest.approx(2 * 1e-2, rel=0.01)


# ---- what grows: the recent fit's gates, then the record's shape -----------------------------


def _growth(rng, zeta=-0.02, cycles=12, fs=100.0, f=10.0, past_s=10.0, start=5.0):
    """Return a growth of ``cycles`` cycles from ``start`` times the noise, after a quiet past."""
    t = np.arange(int(cycles * fs / f)) / fs
    w = 2 * np.pi * f
    noise = rng.normal(0, 1.0, int(past_s * fs) + t.size)
    x = noise.copy()
    x[-t.size:] += start * np.exp(-zeta * w * t) * np.sin(w * t)
    return x, start * np.exp(-zeta * w * t[-1])


def _trend(rows, **given):
    """Return a DampedSine of ``rows`` rows of a 10 Hz growth (zeta -0.02 +/- 0.005, r2 0.9)."""
    from crb_stability.vibration.ringdown import DampedSine
    base = {'frequency': 10.0, 'damping_ratio': -0.02, 'amplitude_start': 1.0,
            'amplitude_end': 1.0, 'frequency_half': 0.01, 'damping_half': 0.005,
            'amplitude_half': 0.01, 'r2': 0.9, 'duration': 0.5}
    base.update(given)
    return DampedSine(**{k: np.broadcast_to(np.asarray(v, dtype=float), (rows,)).copy()
                         for k, v in base.items()})


def test_a_growth_must_be_below_zero_across_its_interval_fit_well_and_not_too_fast():
    from crb_stability.vibration.estimate import _growing, GROWTH_MAX_RATE
    from crb_stability.vibration.settings import GROWTH_MIN_R2
    x, end = _growth(np.random.default_rng(8))
    # Each row the same record; the recent fit's values set each gate at and past its edge.
    cases = [  # (damping_ratio, damping_half, r2, grows)
        (-0.02, 0.005, 0.9, True),
        (-0.02, 0.02, 0.9, False),                 # its interval reaches 0
        (-0.02, 0.03, 0.9, False),                 # across 0
        (-0.02, 0.0199, 0.9, True),
        (-0.02, 0.005, GROWTH_MIN_R2, True),       # fits just well enough
        (-0.02, 0.005, GROWTH_MIN_R2 - 1e-9, False),
        (-GROWTH_MAX_RATE, 0.005, 0.9, True),      # as fast as a growth may be
        (-GROWTH_MAX_RATE - 1e-9, 0.005, 0.9, False),
        (-0.02, 0.005, 0.4, False), (-0.5, 0.005, 0.9, False)]
    ratio, half, r2, grows = (np.array(v) for v in zip(*cases))
    rows = len(cases)
    trend = _trend(rows, damping_ratio=ratio, damping_half=half, r2=r2, amplitude_end=end)
    band_x = np.tile(x, (rows, 1))
    got = _growing(band_x, np.full(rows, x.size), 100.0, np.full(rows, 50), trend, np.ones(rows))
    np.testing.assert_array_equal(got, grows)


def test_a_growths_newest_cycle_stands_four_envelopes_out_of_noise_six_out_of_a_mode():
    # The past before the growth is noise: 4 RMS envelopes are enough; a randomly excited
    # mode at the growth's frequency with the same RMS: 6 are needed (SSI-COV sees it stable
    # over the past, cut where the growth began). The growth's newest peak is 7 RMS (4.9
    # envelopes) in both.
    from bench.arm_streams import Mode
    from crb_stability.vibration.estimate import _growing
    fs, f = 100.0, 10.0
    rng = np.random.default_rng(9)
    t = np.arange(int(8 * fs / f)) / fs
    w = 2 * np.pi * f
    growth = 7.0 * np.exp(0.02 * w * (t - t[-1])) * np.sin(w * t)
    past_t = np.arange(int(20 * fs)) / fs
    noisy = np.concatenate([rng.normal(size=past_t.size), growth])
    moded = np.concatenate([Mode(f, 0.02).random(rng, past_t, 1.0), growth])
    band_x = np.stack([noisy, moded])
    trend = _trend(2, amplitude_end=growth[-8:].max())
    got = _growing(band_x, np.full(2, band_x.shape[1]), fs, np.full(2, 50), trend, np.ones(2))
    np.testing.assert_array_equal(got, [True, False])


def test_a_slow_growth_is_judged_over_the_record_since_it_began():
    # zeta -0.005 rises by 1.17 in the 5 recent cycles, short of GROWTH_FACTOR, by 2.6 over
    # the 30 since it began: found where it began (the recent fit's rate and end amplitude,
    # through the band's gain: here the band holds twice the fitted signal).
    from crb_stability.vibration.estimate import _growing
    from crb_stability.vibration.shapes import GROWTH_FACTOR
    fs, f = 100.0, 10.0
    rng = np.random.default_rng(10)
    t = np.arange(int(30 * fs / f)) / fs
    w = 2 * np.pi * f
    growth = 6.0 * np.exp(0.005 * w * t) * np.sin(w * t)
    assert np.exp(0.005 * w * 5 / f) < GROWTH_FACTOR < np.exp(0.005 * w * 30 / f)
    band_x = np.concatenate([0.3 * rng.normal(size=int(20 * fs)), growth])[None, :]
    end = 6.0 * np.exp(0.005 * w * t[-1])
    trend = _trend(1, damping_ratio=-0.005, damping_half=0.002, amplitude_end=end / 2)
    assert _growing(band_x, np.array([band_x.size]), fs, np.array([50]), trend,
                    np.array([2.0]))[0]


def _sine_fit(limits, candidate=10.0, scale=2.0, tip_gain=unit):
    """Return _recent_fit of a 10 Hz sine (200 Hz, 10 s) against ``limits``."""
    from crb_stability.vibration.estimate import _recent_fit
    _, x = _sines()
    gains = (tip_gain, unit, unit)
    return _recent_fit(x[None, :], np.array([x.size]), 1 / FS, SETTINGS, limits,
                       np.array([candidate]), np.array([scale]), gains)


def test_a_recent_fit_counts_in_the_band_on_its_edges_within_its_own_interval():
    wide = _sine_fit((1.0, 50.0))
    f, half = wide.trend.frequency[0], wide.trend.frequency_half[0]
    assert wide.fitted[0] and f == pytest.approx(10.0, rel=1e-3) and 0 < half < 0.01
    for limits, fitted in (((f + half, 50.0), True), ((f + half + 1e-9, 50.0), False),
                           ((f - half / 2, 50.0), True), ((1.0, f - half), True),
                           ((1.0, f - half - 1e-9), False), ((1.0, f + half / 2), True)):
        fit = _sine_fit(limits)
        assert fit.fitted[0] == fitted, limits
        assert np.isnan(fit.trend.frequency[0]) != fitted        # masked where not fitted
    # A candidate 30 % off is no fit of it, however well the sine fits.
    assert not _sine_fit((1.0, 50.0), candidate=13.0).fitted[0]


def test_the_tip_amplitude_per_unit_is_the_scale_over_the_gain_at_the_fitted_frequency():
    # The gain at the fitted frequency (10 Hz), not at the candidate's (10.5 Hz).
    def rising(f):
        return np.asarray(f, dtype=float) / 10.0
    fit = _sine_fit((1.0, 50.0), candidate=10.5, scale=2.0, tip_gain=rising)
    f = fit.trend.frequency[0]
    assert fit.tip_per_unit[0] == pytest.approx(2.0 / (f / 10.0), rel=1e-12)
    low = min(fit.trend.amplitude_start[0], fit.trend.amplitude_end[0])
    assert fit.tip_low[0] == pytest.approx(low * fit.tip_per_unit[0], rel=1e-12)
    assert fit.tip_low[0] == pytest.approx(2.0 * 1e-2, rel=0.01)


def _band_estimate(x, candidate=10.0, scale=1.0, settings=SETTINGS):
    found = (np.array([candidate]), np.array([5.0]), np.array([np.nan]))
    return estimate_band(x[None, :], x[None, :], np.array([x.size]), 1 / FS, BAND, settings,
                         np.array([scale]), (5.0, 20.0), found=found)


def test_a_candidate_that_no_oscillation_fits_has_no_estimate():
    out = _band_estimate(1e-3 * np.random.default_rng(11).normal(size=2000))
    assert out.estimate[0] == ESTIMATES.index('') and out.note[0] == NOTES.index('no fit')
    assert out.level[0] == OK and np.isnan(out.frequency[0])


def test_a_ringdowns_cycles_are_those_since_its_onset_not_the_recent_fits():
    # A free decay 8 cycles old (zeta 0.02) after a quiet second: a ringdown resting on its
    # 8 cycles, more than the 5 of the recent fit.
    rng = np.random.default_rng(12)
    t = np.arange(int(0.8 * FS)) / FS
    w = 2 * np.pi * 10.0
    x = np.concatenate([np.zeros(int(9.2 * FS)), 1e-2 * np.exp(-0.02 * w * t) * np.sin(w * t)])
    out = _band_estimate(x + 1e-5 * rng.normal(size=x.size))
    assert out.estimate[0] == RINGDOWN
    assert out.cycles[0] == pytest.approx(8.0, abs=1.0)
    assert out.damping_ratio[0] == pytest.approx(0.02, rel=0.1)


@pytest.mark.parametrize('share, warn', [(0.9, False), (1.1, True)])
def test_a_sustained_oscillation_is_warn_when_its_lowest_envelope_less_its_interval_is_above(
        share, warn):
    # WARN iff tip_low - amplitude_half x tip_per_unit >= amplitude_warn (scale 2: the tip is
    # twice the signal); the recent fit's own values set amplitude_warn either side of it.
    fit = _sine_fit((5.0, 20.0), scale=2.0)
    half = fit.trend.amplitude_half[0] * fit.tip_per_unit[0]
    assert half > 0
    _, x = _sines()
    settings = VibrationSettings(rate_hz=10.0, max_frequency=40.0,
                                 amplitude_warn=fit.tip_low[0] - share * half)
    out = _band_estimate(x, scale=2.0, settings=settings)
    assert out.estimate[0] == RUNNING and out.above_warn[0] == warn
    assert out.level[0] == (WARN if warn else OK)


def test_each_value_lies_inside_its_interval_and_the_cycles_are_the_records():
    # The running estimate of a 10 s sustained sine rests on its 10 s (100 cycles); the
    # ringdown on its span (above). Lower bound below the value, upper above, each (a
    # sustained sine's damping ratio, about 0 either side, is left out where below 0).
    _, x = _sines()
    out = _band_estimate(x, scale=2.0)
    assert out.estimate[0] == RUNNING
    for value, low, high in ((out.frequency, out.frequency_low, out.frequency_high),
                             (out.amplitude, out.amplitude_low, out.amplitude_high)):
        assert low[0] < value[0] < high[0]
    assert out.cycles[0] == pytest.approx(100.0, rel=0.01)
    t = np.arange(int(0.8 * FS)) / FS
    w = 2 * np.pi * 10.0
    decay = np.concatenate([np.zeros(int(9.2 * FS)),
                            1e-2 * np.exp(-0.02 * w * t) * np.sin(w * t)])
    ring = _band_estimate(decay + 1e-5 * np.random.default_rng(12).normal(size=decay.size))
    assert ring.estimate[0] == RINGDOWN
    for value, low, high in ((ring.frequency, ring.frequency_low, ring.frequency_high),
                             (ring.damping_ratio, ring.damping_low, ring.damping_high),
                             (ring.amplitude, ring.amplitude_low, ring.amplitude_high)):
        assert low[0] < value[0] < high[0]


def test_estimate_band_looks_above_the_band_when_asked_without_a_detection():
    _, x = _sines(f=30.0)
    out = estimate_band(x[None, :], x[None, :], np.array([2000]), 1 / FS, BAND, SETTINGS,
                        np.array([1.0]), (5.0, 20.0), above_limit=50.0)
    assert out.above_band[0] == pytest.approx(30.0, rel=0.01)
    assert np.isnan(out.frequency[0])


@pytest.mark.parametrize('model, cause', [(None, 'mechanical'), (10.0, 'mechanical'),
                                          (15.0, 'unknown')])
def test_with_a_command_that_does_not_move_the_cause_is_the_models_mode_or_unknown(
        model, cause):
    from crb_stability.vibration import CAUSES
    _, x = _sines()
    found = (np.array([10.0]), np.array([5.0]), np.array([np.nan]))
    out = estimate_band(x[None, :], x[None, :], np.array([2000]), 1 / FS, BAND, SETTINGS,
                        np.array([1.0]), (5.0, 20.0), found=found,
                        model_frequency=None if model is None else np.array([model]),
                        command=np.zeros((1, 2000)))
    assert CAUSES[out.cause[0]] == cause
