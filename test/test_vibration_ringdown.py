"""
The damped-sine fits (vibration.ringdown), against analytic damped sines and scipy's filters.

Free decays of a known frequency, damping ratio, amplitude and phase, with and without white
or low-passed noise of a known level; the expected values are the signals' own construction.
"""

from crb_stability.vibration import fit_damped_sine, fit_damped_sines, matrix_pencil
import numpy as np
import pytest
import scipy.signal


def damped(f, zeta, seconds, fs, amplitude=1.0, phase=0.3, offset=0.0):
    """Return t and a free decay of natural frequency f [Hz], damping ratio zeta."""
    t = np.arange(int(round(seconds * fs))) / fs
    w = 2 * np.pi * f
    return t, amplitude * np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta ** 2) * t
                                                         + phase) + offset


@pytest.mark.parametrize('f, zeta', [(5.0, 0.01), (12.0, 0.03), (30.0, 0.05)])
def test_a_noise_free_ringdown_is_fitted_exactly(f, zeta):
    t, x = damped(f, zeta, 6 / f, 20 * f, offset=0.2)
    fit = fit_damped_sine(x, t[1], f * 1.05)
    assert fit.frequency[0] == pytest.approx(f, rel=1e-9)
    assert fit.damping_ratio[0] == pytest.approx(zeta, rel=1e-7)
    assert fit.r2[0] == pytest.approx(1.0, abs=1e-12)
    assert fit.amplitude_start[0] == pytest.approx(1.0, rel=1e-7)
    assert fit.amplitude_end[0] == pytest.approx(np.exp(-zeta * 2 * np.pi * f * t[-1]),
                                                 rel=1e-7)


def test_the_matrix_pencil_finds_the_poles_of_a_damped_sine():
    f, zeta = 8.0, 0.02
    t, x = damped(f, zeta, 1.0, 200.0)
    poles = matrix_pencil(x, t[1])
    assert poles.shape == (2,)                          # order 2: the pair
    w = 2 * np.pi * f
    expected = -zeta * w + 1j * w * np.sqrt(1 - zeta ** 2)
    assert np.min(np.abs(poles - expected)) < 1e-6 * w


def test_ringdown_intervals_hold_the_truth_about_90_percent_of_the_time():
    rng = np.random.default_rng(7)
    held_f = held_z = 0
    trials = 300
    for _ in range(trials):
        f = rng.uniform(5, 30)
        t, x = damped(f, 0.03, 5 / f, 20 * f, phase=rng.uniform(0, 2 * np.pi))
        x = x + rng.normal(0, 0.0707, x.size)          # 20 dB below the initial RMS
        fit = fit_damped_sine(x, t[1], f * rng.uniform(0.95, 1.05))
        held_f += abs(fit.frequency[0] - f) <= fit.frequency_half[0]
        held_z += abs(fit.damping_ratio[0] - 0.03) <= fit.damping_half[0]
    assert 0.84 <= held_f / trials <= 0.96
    assert 0.84 <= held_z / trials <= 0.96


def _filtered_ringdowns(rng, trials, sos, fs, grid_rate, f=12.0, zeta=0.03):
    """Yield (record on the grid, its start [s]) of noisy ringdowns low-passed, then gridded."""
    w = 2 * np.pi * f
    t = np.arange(int(0.6 * fs)) / fs
    for _ in range(trials):
        phase = rng.uniform(0, 2 * np.pi)
        x = 1e-4 * np.exp(-zeta * w * t) * np.sin(w * np.sqrt(1 - zeta ** 2) * t + phase)
        noisy = np.concatenate([rng.normal(0, 1e-5, 1000), x + rng.normal(0, 1e-5, t.size)])
        filtered = scipy.signal.sosfilt(sos, noisy)[1000:]
        grid = np.arange(0.02, 0.02 + 5 / f, 1 / grid_rate)
        yield np.interp(grid, t, filtered)


def test_intervals_of_fits_to_low_passed_noise_hold_with_the_noise_colour():
    # White noise low-passed to half the grid's Nyquist frequency before it is gridded, as the
    # octaves' filters do: the residuals hold the noise's mean power, the fit feels its power
    # at 12 Hz, twice that. Without the colour the intervals held the truth 76 % of the time.
    fs, grid_rate, f, zeta = 1000.0, 160.0, 12.0, 0.03
    sos = scipy.signal.butter(4, 0.25 * grid_rate, fs=fs, output='sos')
    # The colour from scipy's response: |H(f)|^2 over its mean on [0, grid Nyquist].
    _, response = scipy.signal.sosfreqz(sos, worN=np.linspace(0, grid_rate / 2, 4001), fs=fs)
    _, at_mode = scipy.signal.sosfreqz(sos, worN=[f], fs=fs)
    colour = abs(at_mode[0]) ** 2 / np.mean(np.abs(response) ** 2)
    held = {None: [0, 0], colour: [0, 0]}
    for record in _filtered_ringdowns(np.random.default_rng(1), 300, sos, fs, grid_rate):
        for choice in held:
            fit = fit_damped_sines(record[None, :], np.ones((1, record.size)), 1 / grid_rate,
                                   np.zeros(1), np.array([2 * np.pi * f]),
                                   trend=0, noise_colour=None if choice is None else [choice])
            held[choice][0] += abs(fit.frequency[0] - f) <= fit.frequency_half[0]
            held[choice][1] += abs(fit.damping_ratio[0] - zeta) <= fit.damping_half[0]
    assert 1.8 <= colour <= 2.2
    assert max(held[None]) / 300 <= 0.80                     # white: too narrow
    assert 0.84 * 300 <= min(held[colour]) and max(held[colour]) <= 0.96 * 300


# ---- statistics of a fit, against the construction of the signal ------------------------


def noisy_ringdowns(trials, rng, f=10.0, zeta=0.03, cycles=6, fs=200.0, noise=0.15,
                    amplitude=3.0):
    """Yield (t, x, truth end amplitude) of ringdowns in white noise of std ``noise``."""
    for _ in range(trials):
        t, x = damped(f, zeta, cycles / f, fs, amplitude, phase=rng.uniform(0, 2 * np.pi))
        yield (t, x + rng.normal(0, noise, x.size),
               amplitude * np.exp(-zeta * 2 * np.pi * f * t[-1]))


def test_the_end_amplitudes_interval_holds_the_truth_about_90_percent_of_the_time():
    rng = np.random.default_rng(11)
    held = 0
    for t, x, end in noisy_ringdowns(300, rng):
        fit = fit_damped_sine(x, t[1], 10.0)
        held += abs(fit.amplitude_end[0] - end) <= fit.amplitude_half[0]
    assert 0.84 * 300 <= held <= 0.96 * 300


def test_r2_is_the_share_of_the_variance_the_oscillation_explains():
    # Noise of std 0.2 on a unit ringdown of 6 cycles at zeta 0.03: the signal's mean square is
    # the mean of exp(-2 sigma t) / 2 over the record; r2 = signal / (signal + noise), within
    # the noise's sampling spread.
    rng = np.random.default_rng(12)
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    signal = np.mean(x ** 2)
    for noise in (0.2, 0.5):
        got = [fit_damped_sine(x + rng.normal(0, noise, x.size), t[1], 10.0).r2[0]
               for _ in range(40)]
        assert np.median(got) == pytest.approx(signal / (signal + noise ** 2), abs=0.03)


def test_a_ramp_under_the_oscillation_is_the_trend_and_explains_nothing():
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    noise = np.random.default_rng(13).normal(0, 0.1, t.size)
    ramp = 50.0 * t
    plain = fit_damped_sines((x + noise)[None, :], np.ones((1, t.size)), t[1], np.zeros(1),
                             np.array([2 * np.pi * 10.0]), trend=1)
    moved = fit_damped_sines((x + noise + ramp)[None, :], np.ones((1, t.size)), t[1],
                             np.zeros(1), np.array([2 * np.pi * 10.0]), trend=1)
    # The ramp (30 units, 30 times the oscillation) changes neither the fit nor its r2.
    for field in ('frequency', 'damping_ratio', 'amplitude_end', 'r2', 'damping_half'):
        assert getattr(moved, field)[0] == pytest.approx(getattr(plain, field)[0], rel=1e-6)
    assert 0.5 < plain.r2[0] < 1.0


def test_a_record_that_starts_later_in_a_batch_is_fitted_as_alone():
    # Right-aligned: zeros of weight 0 before a record's start change nothing, whatever lies
    # there in x.
    rng = np.random.default_rng(14)
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    x = x + rng.normal(0, 0.05, x.size)
    alone = fit_damped_sines(x[None, :], np.ones((1, x.size)), t[1], np.zeros(1),
                             np.array([2 * np.pi * 10.0]))
    padded = np.concatenate([rng.normal(0, 5.0, 40), x])
    weight = np.concatenate([np.zeros(40), np.ones(x.size)])
    late = fit_damped_sines(padded[None, :], weight[None, :], t[1], np.zeros(1),
                            np.array([2 * np.pi * 10.0]))
    for field, value in zip(alone._fields, alone):
        assert getattr(late, field)[0] == pytest.approx(value[0], rel=1e-9), field


def test_fewer_than_eight_samples_give_no_fit():
    t, x = damped(10.0, 0.03, 0.1, 200.0)                   # 20 samples
    for samples, fitted in ((8, True), (7, False)):
        weight = np.zeros((1, x.size))
        weight[0, x.size - samples:] = 1.0
        fit = fit_damped_sines(x[None, :], weight, t[1], np.zeros(1),
                               np.array([2 * np.pi * 10.0]))
        assert np.isfinite(fit.frequency[0]) == fitted


def test_the_t_quantile_is_students_95_percent_point():
    import scipy.stats
    from crb_stability.vibration import ringdown
    ringdown._QUANTILES.clear()
    for dof in (1, 5, 40):
        assert ringdown._quantile(dof) == pytest.approx(scipy.stats.t.ppf(0.95, dof), rel=1e-12)
        assert ringdown._QUANTILES[dof] == ringdown._quantile(dof)


def test_the_matrix_pencil_of_a_short_record_and_of_silence():
    # 12 samples: a pencil of order + 1 columns; a silent record has no pole and no warning.
    f, zeta = 8.0, 0.02
    t, x = damped(f, zeta, 12 / 100.0, 100.0)
    w = 2 * np.pi * f
    expected = -zeta * w + 1j * w * np.sqrt(1 - zeta ** 2)
    assert np.min(np.abs(matrix_pencil(x, t[1]) - expected)) < 1e-6 * w
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        poles = matrix_pencil(np.zeros(30), 0.01)
    assert not np.isfinite(poles).all()


def test_a_heavily_damped_ringdown_far_from_its_candidate_is_fitted_exactly():
    # zeta 0.2, the candidate 30 % off, on an offset: from the pencil's pole or a given one.
    f, zeta = 10.0, 0.2
    t, x = damped(f, zeta, 0.4, 200.0, offset=3.0)
    fit = fit_damped_sine(x, t[1], 1.3 * f)
    assert fit.frequency[0] == pytest.approx(f, rel=1e-6)
    assert fit.damping_ratio[0] == pytest.approx(zeta, rel=1e-6)
    given = fit_damped_sine(x, t[1], 1.3 * f, pole=(zeta * 2 * np.pi * f, 2 * np.pi * f))
    assert given.damping_ratio[0] == pytest.approx(zeta, rel=1e-6)


# ---- Gauss-Newton: steps halved, rows of a batch on their own ---------------------------


def fit_from(x, dt, sigma, omega, **options):
    """Fit one record x (N,) from the pole (sigma, omega)."""
    return fit_damped_sines(x[None, :], np.ones((1, x.size)), dt, np.array([sigma]),
                            np.array([omega]), **options)


@pytest.mark.parametrize('cycles, off', [(20, 1.1), (40, 1.2)])
def test_a_start_far_off_over_many_cycles_converges_by_halving_its_steps(cycles, off):
    # A full Gauss-Newton step from 10-20 % off overshoots over 20-40 cycles (without halving
    # the fit stops at 10.4-12 Hz); halved, it reaches the mode within its 10 iterations
    # (1.3e-6 of it from 20 % off over 40 cycles).
    t, x = damped(10.0, 0.01, cycles / 10.0, 200.0)
    fit = fit_from(x, t[1], 0.0, 2 * np.pi * 10.0 * off)
    assert fit.frequency[0] == pytest.approx(10.0, rel=1e-5)
    assert fit.damping_ratio[0] == pytest.approx(0.01, rel=1e-2)


def test_each_row_of_a_batch_is_fitted_as_alone():
    # A row that starts on its pole converges at once, one far off needs halvings, one
    # shorter still: each the same as its own fit.
    rows = []
    # (The longest first: the one far off is padded, its halvings on weighted samples.)
    for cycles, f, off in ((25, 10.0, 1.0), (20, 10.0, 1.1), (8, 7.0, 1.05)):
        t, x = damped(f, 0.02, cycles / f, 200.0, offset=0.5)
        rows.append((x, 2 * np.pi * f * off))
    size = max(x.size for x, _ in rows)
    batch = np.zeros((3, size))
    weight = np.zeros((3, size))
    for k, (x, _) in enumerate(rows):
        batch[k, size - x.size:], weight[k, size - x.size:] = x, 1.0
    omega = np.array([w for _, w in rows])
    together = fit_damped_sines(batch, weight, 1 / 200.0, np.zeros(3), omega, trend=1)
    for k, (x, w) in enumerate(rows):
        alone = fit_from(x, 1 / 200.0, 0.0, w, trend=1)
        for field, value in zip(alone._fields, alone):
            assert getattr(together, field)[k] == pytest.approx(value[0], rel=1e-9, abs=1e-15)


def test_a_late_record_with_a_trend_is_fitted_as_alone():
    rng = np.random.default_rng(15)
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    x = x + 10.0 * t + rng.normal(0, 0.05, x.size)
    alone = fit_from(x, t[1], 0.0, 2 * np.pi * 10.0, trend=1)
    padded = np.concatenate([np.zeros(30), x])[None, :]
    weight = np.concatenate([np.zeros(30), np.ones(x.size)])[None, :]
    late = fit_damped_sines(padded, weight, t[1], np.zeros(1), np.array([2 * np.pi * 10.0]),
                            trend=1)
    for field, value in zip(alone._fields, alone):
        assert getattr(late, field)[0] == pytest.approx(value[0], rel=1e-9), field


def test_the_trend_is_a_polynomial_of_the_degree_asked():
    # A parabola under the oscillation: a degree-2 trend takes it out, a degree-1 trend cannot.
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    parabola = 20.0 * (t - 0.3) ** 2
    clean = fit_from(x, t[1], 0.0, 2 * np.pi * 10.0, trend=2)
    two = fit_from(x + parabola, t[1], 0.0, 2 * np.pi * 10.0, trend=2)
    one = fit_from(x + parabola, t[1], 0.0, 2 * np.pi * 10.0, trend=1)
    assert two.r2[0] == pytest.approx(1.0, abs=1e-9)
    assert two.damping_ratio[0] == pytest.approx(clean.damping_ratio[0], rel=1e-7)
    assert one.r2[0] < 0.999


def test_r2_is_one_less_the_residual_energy_over_the_energy_about_the_trend_alone():
    rng = np.random.default_rng(16)
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    x = x + 3.0 * t + rng.normal(0, 0.3, x.size)
    fit, residual = fit_from(x, t[1], 0.0, 2 * np.pi * 10.0, trend=1, residuals=True)
    about = x - np.polyval(np.polyfit(t, x, 1), t)
    assert fit.r2[0] == pytest.approx(1.0 - np.sum(residual ** 2) / np.sum(about ** 2),
                                      rel=1e-9)
    assert 0.3 < fit.r2[0] < 0.95


def test_the_residuals_are_the_record_less_the_fitted_model():
    t, x = damped(10.0, 0.03, 0.6, 200.0, offset=0.7)
    fit, residual = fit_from(x, t[1], 0.0, 2 * np.pi * 10.0, residuals=True)
    assert residual.shape == (1, x.size)
    assert np.abs(residual).max() < 1e-9


def test_a_slow_oscillation_is_fitted_and_a_negative_frequency_is_none():
    # 0.1 Hz (0.63 rad/s) over 3 cycles; from -omega the same fit has omega < 0: no fit.
    t, x = damped(0.1, 0.02, 30.0, 10.0)
    assert fit_from(x, t[1], 0.0, 2 * np.pi * 0.1).frequency[0] == pytest.approx(0.1, rel=1e-6)
    assert np.isnan(fit_from(x, t[1], 0.0, -2 * np.pi * 0.1).frequency[0])


# ---- scale: a fit in other units is the same fit -----------------------------------------


def test_a_fit_scales_with_the_time_unit_and_the_signal_unit():
    # The same samples 10 times faster (a 0.1 Hz mode becomes 1 Hz) and 1e-3 times as large:
    # frequencies and their intervals scale with the rate, amplitudes with the signal; the
    # damping ratio, its interval and r2 do not change.
    rng = np.random.default_rng(17)
    t, x = damped(0.1, 0.03, 40.0, 5.0)
    x = x + rng.normal(0, 0.05, x.size)
    base = fit_from(x, t[1], 0.0, 2 * np.pi * 0.1)
    fast = fit_from(x, t[1] / 10, 0.0, 2 * np.pi * 1.0)
    small = fit_from(1e-3 * x, t[1], 0.0, 2 * np.pi * 0.1)
    for field in ('frequency', 'frequency_half'):
        assert getattr(fast, field)[0] == pytest.approx(10 * getattr(base, field)[0], rel=1e-7)
    for field in ('amplitude_end', 'amplitude_half', 'amplitude_start'):
        assert getattr(small, field)[0] == pytest.approx(1e-3 * getattr(base, field)[0],
                                                         rel=1e-7)
    for other in (fast, small):
        for field in ('damping_ratio', 'damping_half', 'r2'):
            assert getattr(other, field)[0] == pytest.approx(getattr(base, field)[0], rel=1e-7)


def test_a_constant_record_is_no_fit_and_warns_of_nothing():
    # No oscillation: its normal matrix is singular (no covariance), every field NaN.
    import warnings
    t = np.arange(60) / 200.0
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        fit = fit_from(np.full(t.size, 2.0), t[1], 0.0, 2 * np.pi * 10.0)
    assert all(np.isnan(value[0]) for value in fit)


def test_a_record_that_cannot_be_fitted_leaves_the_others_of_its_batch():
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    batch = np.stack([x, np.full(x.size, np.nan)])
    fit = fit_damped_sines(batch, np.ones(batch.shape), t[1], np.zeros(2),
                           np.full(2, 2 * np.pi * 10.0))
    assert fit.frequency[0] == pytest.approx(10.0, rel=1e-9) and np.isnan(fit.frequency[1])


def test_a_long_ringdown_far_from_its_candidate_starts_from_the_pencils_pole():
    # 40 cycles at zeta 0.01 on an offset, the candidate 20 % off: from the pencil's pole (of
    # the record less its mean) the fit is exact; from (0, candidate) its 10 iterations end
    # 1.3e-6 off.
    t, x = damped(10.0, 0.01, 4.0, 200.0, offset=0.5)
    fit = fit_damped_sine(x, t[1], 12.0)
    assert fit.frequency[0] == pytest.approx(10.0, rel=1e-10)
    assert fit.damping_ratio[0] == pytest.approx(0.01, rel=1e-8)
    start = fit_from(x, t[1], 0.0, 2 * np.pi * 12.0)
    assert abs(start.frequency[0] - 10.0) > 1e-6


def test_a_candidate_the_pencil_finds_nothing_near_is_the_start_itself():
    # The mode at 10 Hz, the candidate at 22 Hz: the pencil's pole is 12 Hz away, more than
    # half of 22: the fit starts from (0, 2 pi 22).
    rng = np.random.default_rng(18)
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    x = x + rng.normal(0, 0.3, x.size)
    fit = fit_damped_sine(x, t[1], 22.0)
    start = fit_from(x, t[1], 0.0, 2 * np.pi * 22.0)
    for field, value in zip(start._fields, start):
        assert getattr(fit, field)[0] == pytest.approx(value[0], rel=1e-12, nan_ok=True), field
    assert not fit.frequency[0] == pytest.approx(10.0, rel=0.01)


def test_a_record_without_an_oscillation_leaves_the_others_of_its_batch():
    # A constant row's normal matrix is singular: it stopped every row's Gauss-Newton and
    # made every row of the batch NaN. Now it alone is no fit.
    rng = np.random.default_rng(19)
    t, x = damped(10.0, 0.03, 0.6, 200.0)
    x = x + rng.normal(0, 0.05, x.size)
    batch = np.stack([x, np.full(x.size, 2.0), x[::-1].copy()])
    together = fit_damped_sines(batch, np.ones(batch.shape), t[1], np.zeros(3),
                                np.full(3, 2 * np.pi * 10.5))
    assert all(np.isnan(value[1]) for value in together)
    for k in (0, 2):
        alone = fit_from(batch[k], t[1], 0.0, 2 * np.pi * 10.5)
        for field, value in zip(alone._fields, alone):
            assert getattr(together, field)[k] == pytest.approx(value[0], rel=1e-9), field


def test_the_damping_interval_of_a_heavily_damped_ringdown_is_its_spread():
    # At zeta 0.6 the damping ratio's gradient has sigma omega beside omega^2, and its sign
    # matters: over 300 noises on one ringdown the half-width is 1.645 times the estimates'
    # spread (0.99 here; 0.50 with the term's sign flipped).
    rng = np.random.default_rng(21)
    t, x = damped(10.0, 0.6, 0.4, 200.0, phase=1.0)
    fits = [fit_from(x + rng.normal(0, 0.02, x.size), t[1], 0.0, 2 * np.pi * 10.0)
            for _ in range(300)]
    spread = 1.645 * np.std([fit.damping_ratio[0] for fit in fits])
    assert np.median([fit.damping_half[0] for fit in fits]) == pytest.approx(spread, rel=0.15)


def test_eight_samples_and_a_quadratic_trend_leave_one_degree_of_freedom():
    # 8 samples, 7 parameters: s^2 has one degree of freedom (median 0.455 sigma^2) and the t
    # quantile is 6.314, so the median half-width is 6.314 x 0.674 = 4.26 standard deviations
    # of the estimate, 2.59 times the 1.645 of a known noise (with 2 it would be 0.85).
    rng = np.random.default_rng(22)
    t, x = damped(10.0, 0.03, 8 / 40.0, 40.0, phase=0.4)
    fits = [fit_from(x + rng.normal(0, 0.01, x.size), t[1], 0.0, 2 * np.pi * 10.0, trend=2)
            for _ in range(400)]
    spread = 1.645 * np.std([fit.frequency[0] for fit in fits])
    median = np.median([fit.frequency_half[0] for fit in fits])
    assert median / spread == pytest.approx(6.314 * np.sqrt(0.455) / 1.645, rel=0.15)


def test_the_least_squares_residual_is_each_rows_own_polyfit_residual_where_weighted():
    from crb_stability.vibration.ringdown import least_squares_residual
    rng = np.random.default_rng(3)
    t = np.linspace(-1.0, 1.0, 40)
    x = rng.normal(size=(3, 40)) + np.array([[1.0], [-2.0], [0.5]]) * t ** 2
    weight = np.ones((3, 40))
    weight[1, :7] = 0.0                                       # a record that starts later
    basis = t[None, :, None] ** np.arange(3) * weight[..., None]
    out = least_squares_residual(x * weight, basis, weight)
    for row in range(3):
        keep = weight[row] > 0
        fitted = np.polyval(np.polyfit(t[keep], x[row, keep], 2), t[keep])
        np.testing.assert_allclose(out[row, keep], x[row, keep] - fitted, atol=1e-12)
        assert np.all(out[row, ~keep] == 0.0)
