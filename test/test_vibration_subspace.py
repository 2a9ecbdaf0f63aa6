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
    rows = np.stack([Mode(f, 0.02).random(rng, t, 1.0) for _ in range(2)])
    frequency, ratio, f_half, z_half = ssi_cov_interval(rows, FS, np.array([8.3, 7.7]))
    whole = ssi_cov(rows, FS, np.array([8.3, 7.7]))
    assert (frequency == whole[0]).all() and (ratio == whole[1]).all()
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
