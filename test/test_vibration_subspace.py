"""
SSI-COV on running data (vibration.subspace), on signals whose modes are known.

Sines (whose correlations are cosines of the lag: an undamped pole), sums of two, randomly
excited modes of a known pole, and signals with no oscillation. Expected values are the
signals' own construction, direct sums, or Student's t from its table.
"""

from bench.arm_streams import Mode
from crb_stability.vibration import subspace
from crb_stability.vibration.subspace import ssi_cov, ssi_cov_interval
import numpy as np
import pytest

FS = 200.0
#: A numpy warning is an error here: none may reach the user.
pytestmark = pytest.mark.filterwarnings('error')


def sines(parts, seconds=20.0, fs=FS, noise=0.0, seed=0):
    """Return the sum of amplitude sin(2 pi f t + phase) over ``parts`` (f, amplitude, phase)."""
    t = np.arange(int(round(seconds * fs))) / fs
    x = sum(a * np.sin(2 * np.pi * f * t + p) for f, a, p in parts)
    return x + noise * np.random.default_rng(seed).normal(size=t.size)


def test_the_autocorrelation_is_the_unbiased_mean_of_lagged_products():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(2, 300)) + np.array([[3.0], [-1.0]])
    got = subspace._autocorrelation(x, 40)
    assert got.shape == (2, 41)
    for row, y in zip(got, x - x.mean(axis=1, keepdims=True)):
        direct = [np.dot(y[:y.size - k], y[k:]) / (y.size - k) for k in range(41)]
        assert row == pytest.approx(direct, rel=1e-10, abs=1e-12)


def test_the_autocorrelation_reaches_the_longest_lag_without_wrapping_around():
    # An FFT shorter than twice the record would fold the products of the far lags back.
    x = np.zeros((1, 64))
    x[0, 0], x[0, -1] = 1.0, 1.0
    got = subspace._autocorrelation(x, 63)
    y = x[0] - x[0].mean()
    assert got[0, 63] == pytest.approx(y[0] * y[63])


@pytest.mark.parametrize('f', [0.5, 3.3, 10.0, 20.0, 60.0])
def test_a_sustained_sine_is_identified_undamped_at_its_frequency(f):
    # 0.5 and 60 Hz on the same grid: the lag spacing follows the candidate (at 60 Hz, 3.3
    # samples a cycle, a lag of one sample: of two, it would alias to 40 Hz).
    frequency, ratio = ssi_cov(sines([(f, 1.0, 0.3)])[None, :], FS, np.array([1.04 * f]))
    # (A finite record's cross terms: about 1 / (4 pi f T), 1.6e-3 at 0.5 Hz over 20 s.)
    assert frequency[0] == pytest.approx(f, rel=1e-3)
    assert abs(ratio[0]) < 2e-3


def test_of_two_modes_the_one_nearest_the_candidate_is_identified():
    x = sines([(10.0, 1.0, 0.3), (13.0, 0.6, 1.1)], noise=0.01)
    rows = np.stack([x, x])
    frequency, ratio = ssi_cov(rows, FS, np.array([9.5, 13.4]))
    assert frequency == pytest.approx([10.0, 13.0], rel=1e-3)
    assert np.all(np.abs(ratio) < 5e-3)


def test_a_second_mode_of_a_hundredth_of_the_power_is_noise():
    # Its singular values are about a hundredth of the first mode's, below SECOND_MODE: two
    # states only, and the one pole is the strong mode's, whatever the candidate.
    x = sines([(10.0, 1.0, 0.3), (13.0, 0.1, 1.1)], noise=0.01)
    frequency, _ = ssi_cov(x[None, :], FS, np.array([13.0]))
    assert frequency[0] == pytest.approx(10.0, rel=1e-3)


def test_a_randomly_excited_mode_is_identified_at_its_pole():
    rng = np.random.default_rng(3)
    f, zeta = 11.0, 0.02
    t = np.arange(int(200 * FS / f)) / FS
    estimates = np.array([ssi_cov(Mode(f, zeta).random(rng, t, 1.0)[None, :], FS,
                                  np.array([1.03 * f])) for _ in range(30)])[:, :, 0]
    assert np.median(estimates[:, 0]) == pytest.approx(f, rel=2e-3)
    assert np.median(estimates[:, 1]) == pytest.approx(zeta, rel=0.15)


def test_a_lag_spacing_of_one_sample_needs_a_record_of_sixteen_lags():
    # 60 Hz at 200 Hz: fs / (8 f) = 0.42, a spacing of 1 sample: 2 x 8 lags.
    x = sines([(60.0, 1.0, 0.3)])
    assert np.isnan(ssi_cov(x[None, :16], FS, np.array([60.0]))[0]).all()
    assert ssi_cov(x[None, :17], FS, np.array([60.0]))[0][0] == pytest.approx(60.0, rel=0.02)


def test_a_record_of_two_block_rows_of_lags_or_less_gives_no_mode():
    # 0.5 Hz at 200 Hz: a lag spacing of fs / (8 f) = 50 samples, 2 x 8 x 50 = 800 needed.
    f = 0.5
    spacing = FS / (subspace.LAGS_PER_CYCLE * f)
    assert spacing == 50
    needed = int(2 * subspace.BLOCK_ROWS * spacing)
    x = sines([(f, 1.0, 0.3)], seconds=30.0)
    short, short_ratio = ssi_cov(x[None, :needed], FS, np.array([f]))
    enough, _ = ssi_cov(x[None, :needed + 1], FS, np.array([f]))
    assert np.isnan(short[0]) and np.isnan(short_ratio[0])
    assert enough[0] == pytest.approx(f, rel=0.05)


@pytest.mark.parametrize('signal', ['decay', 'constant'])
def test_a_signal_with_no_oscillation_has_no_mode_and_no_warning(signal):
    t = np.arange(4000) / FS
    # Their correlations fall without crossing zero, or are none: real poles, or none.
    x = {'decay': np.exp(-t / 3.0), 'constant': np.full(t.size, 2.0)}[signal]
    frequency, ratio = ssi_cov(x[None, :], FS, np.array([5.0]))
    interval = ssi_cov_interval(x[None, :], FS, np.array([5.0]))
    assert np.isnan(frequency[0]) and np.isnan(ratio[0])
    assert np.isnan(np.array(interval)).all()


def test_rows_without_a_candidate_are_nan_and_the_others_as_alone():
    x = sines([(10.0, 1.0, 0.3)], noise=0.05)
    rows = np.stack([x, x, x, x])
    frequency, ratio = ssi_cov(rows, FS, np.array([np.nan, 10.2, 0.0, -3.0]))
    alone = ssi_cov(x[None, :], FS, np.array([10.2]))
    assert np.isnan(frequency[[0, 2, 3]]).all() and np.isnan(ratio[[0, 2, 3]]).all()
    assert (frequency[1], ratio[1]) == (alone[0][0], alone[1][0])


def test_the_interval_is_students_t_over_the_four_parts_estimates():
    # t(0.95, 3 degrees of freedom) = 2.3534 (the table); over sqrt(4) parts.
    rng = np.random.default_rng(5)
    f = 8.0
    t = np.arange(int(160 * FS / f)) / FS
    rows = np.stack([Mode(f, 0.01).random(rng, t, 1.0) for _ in range(2)])
    frequency, ratio, f_half, z_half = ssi_cov_interval(rows, FS, np.array([8.3, 7.7]))
    # One mode: no close pair widens these intervals.
    assert np.isnan(subspace.close_modes(rows, FS, frequency)[0]).all()
    whole = ssi_cov(rows, FS, np.array([8.3, 7.7]))
    # (The same but for rounding: its autocorrelation reaches the close modes' longer lags.)
    assert frequency == pytest.approx(whole[0], rel=1e-12)
    assert ratio == pytest.approx(whole[1], rel=1e-9)
    part = rows.shape[1] // 4
    for k in range(2):
        quarters = rows[k, :4 * part].reshape(4, part)
        f_parts, z_parts = ssi_cov(quarters, FS, np.full(4, frequency[k]))
        assert f_half[k] == pytest.approx(2.3534 / 2 * np.std(f_parts, ddof=1), rel=1e-4)
        assert z_half[k] == pytest.approx(2.3534 / 2 * np.std(z_parts, ddof=1), rel=1e-4)
        assert 0 < f_half[k] < 0.05 * f


def test_a_slow_mode_is_identified_as_a_fast_one():
    # 0.1 Hz: a pole of 0.63 rad/s, its imaginary part below 1.
    fs = 20.0
    frequency, ratio = ssi_cov(sines([(0.1, 1.0, 0.3)], seconds=100.0, fs=fs)[None, :], fs,
                               np.array([0.1]))
    assert frequency[0] == pytest.approx(0.1, rel=2e-3)
    assert abs(ratio[0]) < 5e-3


def pair_of_modes(rng, f1, f2, zeta, seconds=30.0, fs=100.0, second_rms=1.0):
    """Return two randomly excited modes of known poles, summed, with 1 % sensor noise."""
    t = np.arange(int(round(seconds * fs))) / fs
    return (Mode(f1, zeta).random(rng, t, 1.0) + Mode(f2, zeta).random(rng, t, second_rms)
            + rng.normal(0, 0.01, t.size))


def test_two_modes_five_percent_apart_are_resolved_each_within_its_margin():
    # The estimate's own 2-cycle span reads them as one pole between them (8.13-8.36 Hz in
    # the bench of 2026-12-25); the 16-cycle span resolves them.
    rng = np.random.default_rng(11)
    found = 0
    for _ in range(10):
        x = pair_of_modes(rng, 8.0, 8.4, 0.01)
        pair_f, pair_z = subspace.close_modes(x[None, :], 100.0, np.array([8.2]))
        if np.isfinite(pair_f[0]).all():
            found += 1
            assert pair_f[0] == pytest.approx([8.0, 8.4], rel=subspace.CLOSE_MARGIN)
            assert np.all((pair_z[0] > 0) & (pair_z[0] < 0.05))
    assert found >= 9


@pytest.mark.parametrize('zeta, most', [(0.005, 0), (0.01, 1), (0.05, 3)])
def test_one_mode_is_seldom_a_pair_and_its_interval_then_still_holds_it(zeta, most):
    # Measured (2026-12-25, 30 s at 100 Hz, 40 records): a second pole beside a well-damped
    # mode in 0, 0-2 and 4-9 of 40 at zeta 0.005, 0.01 and 0.05 (the correlations' own noise
    # at the long lags); its interval is then wider, and holds the mode still.
    rng = np.random.default_rng(12)
    t = np.arange(3000) / 100.0
    x = np.stack([Mode(8.0, zeta).random(rng, t, 1.0) + rng.normal(0, 0.01, t.size)
                  for _ in range(10)])
    pair_f, pair_z = subspace.close_modes(x, 100.0, np.full(10, 8.0))
    paired = np.isfinite(pair_f).all(axis=1)
    assert paired.sum() <= most
    assert (np.isnan(pair_f).all(axis=1) == ~paired).all()
    assert (np.isfinite(pair_z).all(axis=1) == paired).all()
    frequency, _, f_half, _ = ssi_cov_interval(x, 100.0, np.full(10, 8.0))
    assert np.all(np.abs(frequency[paired] - 8.0) <= f_half[paired])


def pair_rule(natural, ratio, share=0.1, frequency=8.2):
    """Return :func:`subspace.close_pair` of one row of poles."""
    return subspace.close_pair(np.array([natural], dtype=float),
                               np.array([ratio], dtype=float), np.array([share]),
                               np.array([frequency]))


def test_a_pair_is_two_lightly_damped_poles_near_the_estimate_apart_by_their_bandwidths():
    pair_f, pair_z = pair_rule([8.4, 8.0], [0.01, 0.02])
    assert pair_f[0].tolist() == [8.0, 8.4] and pair_z[0].tolist() == [0.02, 0.01]
    # Their bandwidths: 8.0 x 0.02 + 8.4 x 0.01 = 0.244 Hz; 0.24 apart is one broad mode.
    assert np.isnan(pair_rule([8.0, 8.24], [0.02, 0.01])[0]).all()
    assert np.isfinite(pair_rule([8.0, 8.25], [0.02, 0.01])[0]).all()
    # Exactly their bandwidths apart (0.5 = 8 x 0.0126953125 + 8.5 x 0.046875, in binary):
    # not farther, one broad mode.
    assert np.isnan(pair_rule([8.0, 8.5], [0.0126953125, 0.046875])[0]).all()


@pytest.mark.parametrize('natural, ratio, share, why', [
    ([8.0, 8.4], [0.01, 0.01], 0.0499, 'the second pair carries under SECOND_MODE'),
    ([6.55, 8.4], [0.01, 0.01], 0.1, 'a pole 20.1 % from the estimate'),
    ([9.85, 8.0], [0.01, 0.01], 0.1, 'a pole 20.1 % from the estimate, above'),
    ([8.0, 9.6], [0.01, 0.1], 0.1, 'a pole damped by CLOSE_MAX_DAMPING'),
    ([8.0, 8.4], [0.0, 0.01], 0.1, 'a pole undamped'),
    ([8.0, 8.4], [-0.01, 0.01], 0.1, 'a pole unstable'),
    ([8.0, np.nan], [0.01, np.nan], 0.1, 'one pole'),
    ([8.0, 8.2, 8.4], [0.01, 0.01, 0.01], 0.1, 'three poles'),
])
def test_no_pair_where_the_rule_is_not_met(natural, ratio, share, why):
    pair_f, pair_z = pair_rule(natural, ratio, share)
    assert np.isnan(pair_f).all() and np.isnan(pair_z).all(), why


def test_a_pole_exactly_at_the_range_is_out_of_it():
    # 8 is 2.0 below 10, and 0.2 x 10 is 2.0: not nearer than CLOSE_RANGE.
    assert np.isnan(pair_rule([8.0, 11.0], [0.01, 0.01], frequency=10.0)[0]).all()
    assert np.isfinite(pair_rule([8.01, 11.0], [0.01, 0.01], frequency=10.0)[0]).all()


@pytest.mark.parametrize('natural, ratio, share', [
    ([8.0, 8.4], [0.01, 0.01], 0.05),
    ([6.57, 8.4], [0.01, 0.01], 0.1),
    ([9.83, 8.0], [0.01, 0.01], 0.1),
    ([8.0, 9.0], [0.01, 0.0999], 0.1),
    ([8.0, 8.4, 3.0], [0.01, 0.01, 0.01], 0.1),
    ([8.0, 8.4, 8.3], [0.01, 0.01, 0.2], 0.1),
])
def test_a_pair_at_the_rules_edges_and_beside_other_poles(natural, ratio, share):
    pair_f, _ = pair_rule(natural, ratio, share)
    assert pair_f[0].tolist() == sorted(natural[:2])


def test_rows_of_poles_are_judged_each_on_its_own():
    pair_f, pair_z = subspace.close_pair(
        np.array([[8.0, 8.4], [8.0, 8.4], [4.0, 4.1]]),
        np.array([[0.01, 0.01], [0.01, 0.01], [0.005, 0.005]]),
        np.array([0.1, 0.01, 0.3]), np.array([8.2, 8.2, 4.05]))
    assert pair_f[0].tolist() == [8.0, 8.4] and pair_f[2].tolist() == [4.0, 4.1]
    assert np.isnan(pair_f[1]).all() and np.isnan(pair_z[1]).all()
    assert pair_z[2].tolist() == [0.005, 0.005]


def test_close_modes_need_four_block_rows_of_lags_and_a_frequency():
    rng = np.random.default_rng(16)
    x = pair_of_modes(rng, 8.0, 8.4, 0.01)
    # 8.2 Hz at 100 Hz: a lag spacing of round(100 / (4 x 8.2)) = 3 samples; 4 x 32 x 3.
    needed = 4 * subspace.CLOSE_BLOCK_ROWS * 3
    assert np.isnan(subspace.close_modes(x[None, :needed], 100.0, np.array([8.2]))[0]).all()
    rows = np.stack([x, x, x])
    pair_f, _ = subspace.close_modes(rows, 100.0, np.array([np.nan, 8.2, 0.0]))
    alone, _ = subspace.close_modes(x[None, :], 100.0, np.array([8.2]))
    assert np.isnan(pair_f[[0, 2]]).all()
    assert (pair_f[1] == alone[0]).all() and np.isfinite(alone).all()
    none = subspace.close_modes(rows, 100.0, np.full(3, np.nan))
    assert np.isnan(np.array(none)).all()


def damped_sines(fs, samples, parts):
    """Return the sum of a exp(-zeta w t) sin(w_d t + phase) over (f, zeta, a, phase)."""
    t = np.arange(samples) / fs
    return sum(a * np.exp(-z * 2 * np.pi * f * t)
               * np.sin(2 * np.pi * f * np.sqrt(1 - z * z) * t + phase)
               for f, z, a, phase in parts)


@pytest.mark.parametrize('fs, spacing', [(40.0, 1), (100.0, 3)])
def test_close_modes_need_a_record_of_twice_their_longest_lag(fs, spacing):
    # Noise-free, two damped sines 5 % apart are resolved from the shortest record allowed:
    # 8.2 Hz at 40 Hz, a lag spacing of round(40 / 32.8) = 1 sample; at 100 Hz, 3.
    needed = 4 * subspace.CLOSE_BLOCK_ROWS * spacing
    modes = [(8.0, 0.01, 1.0, 0.3), (8.4, 0.01, 1.0, 1.1)]
    short = damped_sines(fs, needed, modes)[None, :]
    enough = damped_sines(fs, needed + 1, modes)[None, :]
    assert np.isnan(subspace.close_modes(short, fs, np.array([8.2]))[0]).all()
    assert subspace.close_modes(enough, fs, np.array([8.2]))[0][0] == pytest.approx(
        [8.0, 8.4], rel=0.01)


@pytest.mark.parametrize('scale', [10.0, 100.0])
def test_close_modes_scale_with_the_time_unit(scale):
    # The same samples at fs / scale: every frequency / scale (0.082 Hz: a pole's imaginary
    # part of 0.52 rad/s, below 1).
    x = damped_sines(100.0, 1000, [(8.0, 0.01, 1.0, 0.3), (8.4, 0.01, 1.0, 1.1)])[None, :]
    pair_f, pair_z = subspace.close_modes(x, 100.0, np.array([8.2]))
    slow_f, slow_z = subspace.close_modes(x, 100.0 / scale, np.array([8.2 / scale]))
    assert np.isfinite(pair_f).all()
    assert slow_f == pytest.approx(pair_f / scale, rel=1e-9)
    assert slow_z == pytest.approx(pair_z, rel=1e-6)


def test_the_interval_makes_one_autocorrelation_for_its_estimate_and_the_close_modes(
        monkeypatch):
    rng = np.random.default_rng(19)
    x = np.stack([pair_of_modes(rng, 8.0, 8.4, 0.01) for _ in range(3)])
    candidate = np.array([8.2, 8.2, np.nan])
    calls = []
    original = subspace._autocorrelation

    def counted(rows, max_lag):
        calls.append(rows.shape)
        return original(rows, max_lag)
    expected = [ssi_cov_interval(x[:, :samples], 100.0, candidate) for samples in (3000, 500)]
    monkeypatch.setattr(subspace, '_autocorrelation', counted)
    for samples, alone in zip((3000, 500), expected):
        calls.clear()
        got = ssi_cov_interval(x[:, :samples], 100.0, candidate)
        # The whole record's (the estimate and the close modes, also of the rows with a
        # candidate among others without), the parts' together. At 500 samples the close
        # modes' lags reach 192, beyond a third of the record.
        assert calls == [(3, samples), (8, samples // 4)]
        for a, b in zip(got, alone):
            assert a == pytest.approx(b, rel=1e-12, nan_ok=True)
        # (Both rows with a candidate have an estimate: the close modes were looked for.)
        assert np.isfinite(got[0][:2]).all()


def test_the_interval_of_the_pole_between_two_close_modes_holds_both():
    rng = np.random.default_rng(17)
    x = np.stack([pair_of_modes(rng, 8.0, 8.4, 0.01), pair_of_modes(rng, 8.0, 8.4, 0.01)])
    frequency, ratio, f_half, z_half = ssi_cov_interval(x, 100.0, np.array([8.2, 8.2]))
    pair_f, pair_z = subspace.close_modes(x, 100.0, frequency)
    assert np.isfinite(pair_f).all()
    part = x.shape[1] // 4
    for k in range(2):
        assert 8.0 < frequency[k] < 8.4
        reach = np.abs(pair_f[k] - frequency[k]) + subspace.CLOSE_MARGIN * pair_f[k]
        f_parts, z_parts = ssi_cov(x[k, :4 * part].reshape(4, part), 100.0,
                                   np.full(4, frequency[k]))
        batch = 2.3534 / 2 * np.array([np.std(f_parts, ddof=1), np.std(z_parts, ddof=1)])
        # The larger of the batch means' half-width and the reach to the farther mode.
        assert f_half[k] == pytest.approx(max(batch[0], reach.max()), rel=1e-6)
        assert z_half[k] == pytest.approx(
            max(batch[1], np.abs(pair_z[k] - ratio[k]).max()), rel=1e-6)
        assert frequency[k] - f_half[k] <= 8.0 and 8.4 <= frequency[k] + f_half[k]
    # One mode alone keeps the batch means' interval.
    one = Mode(8.0, 0.01).random(rng, np.arange(3000) / 100.0, 1.0)[None, :]
    _, _, one_half, _ = ssi_cov_interval(one, 100.0, np.array([8.0]))
    assert one_half[0] < 0.01 * 8.0


def test_a_given_autocorrelation_is_used_and_a_short_one_computed_again():
    rng = np.random.default_rng(18)
    t = np.arange(int(100 * FS / 8.0)) / FS
    x = np.stack([Mode(8.0, 0.01).random(rng, t, 1.0) for _ in range(2)])
    candidate = np.array([8.0, 8.1])
    own = ssi_cov(x, FS, candidate)
    given = ssi_cov(x, FS, candidate, subspace._autocorrelation(x, 400))
    short = ssi_cov(x, FS, candidate, subspace._autocorrelation(x, 5))
    for got in (given, short):
        assert got[0] == pytest.approx(own[0], rel=1e-12)
        assert got[1] == pytest.approx(own[1], rel=1e-9)
    # 8 Hz at 200 Hz: a spacing of round(200 / 64) = 3, lags to 2 x 8 x 3 = 48; 49 reach it,
    # 48 do not (computed again).
    wrong = np.ones((2, 49))
    assert not np.allclose(ssi_cov(x, FS, candidate, wrong)[0], own[0], equal_nan=True)
    assert ssi_cov(x, FS, candidate, np.ones((2, 48)))[0] == pytest.approx(own[0], rel=1e-12)
    pair = pair_of_modes(rng, 8.0, 8.4, 0.01)[None, :]
    alone = subspace.close_modes(pair, 100.0, np.array([8.2]))[0]
    longer = subspace.close_modes(pair, 100.0, np.array([8.2]),
                                  subspace._autocorrelation(pair, 300))[0]
    assert longer == pytest.approx(alone, rel=1e-9)
    assert np.isnan(subspace.close_modes(pair, 100.0, np.array([8.2]), np.ones((1, 193)))[0]).all()
