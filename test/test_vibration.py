"""Vibration monitoring's core: against analytic damped sines, resonators and the model's modes."""

import dataclasses

from crb_stability.model import analyze, Stream
from crb_stability.params import (load_robot_params, ParameterError, read_params_file, resolve,
                                  RobotParams)
from crb_stability.serde import ERROR, OK, STALE, WARN
from crb_stability.vibration import (CAUSES, coherence_at, dominant_peaks, estimate_windows,
                                     ESTIMATES, fit_damped_sine, matrix_pencil, NOTES,
                                     ssi_cov_interval, stiffness_and_damping, UniformSignal,
                                     VibrationMonitor, VibrationSettings, welch)
import numpy as np
import pytest
import scipy.signal

MS = 1_000_000
T0 = 1_700_000_000 * 10 ** 9
SETTINGS = VibrationSettings(rate_hz=2.0, window=10.0, min_frequency=0.5, max_frequency=20.0,
                             amplitude_warn=0.001, min_cycles=5.0)


def damped(f, zeta, seconds, fs, amplitude=1.0, phase=0.3, offset=0.0):
    """Return t and a free decay of natural frequency f [Hz], damping ratio zeta."""
    t = np.arange(int(round(seconds * fs))) / fs
    w = 2 * np.pi * f
    return t, amplitude * np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta ** 2) * t
                                                         + phase) + offset


def resonator(f, zeta, samples, fs, rng):
    """Return a lightly damped mode driven by white noise (exact discrete poles)."""
    r = np.exp(-zeta * 2 * np.pi * f / fs)
    theta = 2 * np.pi * f * np.sqrt(1 - zeta ** 2) / fs
    y = scipy.signal.lfilter([1.0], [1.0, -2 * r * np.cos(theta), r * r],
                             rng.normal(size=samples + 4000))[4000:]
    return y / y.std()


# ---- the fits ---------------------------------------------------------------------------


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


def test_ssi_cov_identifies_a_randomly_excited_mode_and_its_interval():
    rng = np.random.default_rng(3)
    f, fs = 11.0, 220.0
    held = 0
    for _ in range(40):
        y = resonator(f, 0.02, int(100 * fs / f), fs, rng)
        frequency, ratio, f_half, z_half = (v[0] for v in ssi_cov_interval(
            y[None, :], fs, np.array([f * 1.03])))
        assert frequency == pytest.approx(f, rel=0.02)
        assert 0 < ratio < 0.1
        held += abs(frequency - f) <= f_half
    assert held >= 0.8 * 40


def test_the_welch_estimate_is_scipys_up_to_its_scaling():
    x = np.random.default_rng(0).normal(size=(3, 1000))
    freqs, power = welch(x, 100.0, 500)
    reference_freqs, reference = scipy.signal.welch(x, 100.0, nperseg=500, axis=-1)
    np.testing.assert_allclose(freqs, reference_freqs)
    ratio = power[:, 1:-1] / reference[:, 1:-1]
    np.testing.assert_allclose(ratio, ratio[0, 0], rtol=1e-9)


def test_the_spectral_stage_finds_a_sine_in_noise_and_nothing_in_noise_or_a_constant():
    rng = np.random.default_rng(1)
    fs = 100.0
    t = np.arange(1000) / fs
    sine = np.sin(2 * np.pi * 7.3 * t) * 0.5 + rng.normal(size=t.size)
    noise = rng.normal(size=t.size)
    constant = np.full(t.size, 3.0)
    peaks, prominence = dominant_peaks(np.stack([sine, noise, constant]), fs, 0.5, 20.0)
    assert peaks[0] == pytest.approx(7.3, abs=0.1)
    assert np.isnan(peaks[1]) and np.isnan(peaks[2])
    assert np.isnan(prominence[2])


def test_coherence_tells_a_forced_oscillation_from_a_free_one():
    fs, f = 200.0, 10.0
    t = np.arange(2000) / fs
    command = np.sin(2 * np.pi * f * t)
    forced = 3.0 * np.sin(2 * np.pi * f * t + 0.7)
    noise = np.random.default_rng(2).normal(size=t.size)
    assert coherence_at(forced + 0.1 * noise, command, fs, f) > 0.95
    assert coherence_at(forced, noise, fs, f) < 0.5
    assert coherence_at(forced, np.zeros(t.size), fs, f) == 0.0       # a stopped command
    assert np.isnan(coherence_at(forced[:40], command[:40], fs, f))    # fewer than 3 cycles


# ---- the grid ---------------------------------------------------------------------------


def _append_all(signal, stamps, values, cuts):
    for a, b in zip([0] + cuts, cuts + [stamps.size]):
        signal.append(stamps[a:b], values[a:b], np.zeros(b - a, dtype=bool))


def test_the_grid_interpolates_a_line_exactly_through_jitter_and_lost_samples():
    rng = np.random.default_rng(4)
    steps = np.round(rng.uniform(8, 12, 400) * MS).astype(np.int64)
    stamps = T0 + np.cumsum(steps)
    keep = rng.random(stamps.size) > 0.05
    stamps = stamps[keep]
    values = np.stack([(stamps - T0) * 1e-9 * 2.0 + 1.0, -(stamps - T0) * 1e-9], axis=1)
    signal = UniformSignal(2, max_frequency=20.0, keep_ns=10 ** 12)
    _append_all(signal, stamps, values, [7, 100, 101, 250])
    assert signal.restarts == 0
    assert np.all(np.diff(signal.times) == signal.dt_ns)
    expected = np.stack([(signal.times - T0) * 1e-9 * 2.0 + 1.0,
                         -(signal.times - T0) * 1e-9], axis=1)
    np.testing.assert_allclose(signal.values, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize('cuts', [[1], [16, 17], [5, 77, 300], list(range(1, 500, 37))])
def test_the_grid_is_the_same_however_the_stream_is_cut(cuts):
    rng = np.random.default_rng(5)
    stamps = T0 + np.cumsum(np.round(rng.uniform(0.8, 1.2, 600) * MS)).astype(np.int64)
    values = rng.normal(size=(600, 3))
    values[200:203, 1] = np.nan
    whole = UniformSignal(3, 20.0, 10 ** 12)
    _append_all(whole, stamps, values, [])
    parts = UniformSignal(3, 20.0, 10 ** 12)
    _append_all(parts, stamps, values, cuts)
    assert whole.dt_ns == parts.dt_ns == 6 * whole.nominal_ns    # 1 kHz: 8 samples per 20 Hz
    np.testing.assert_array_equal(whole.times, parts.times)
    np.testing.assert_array_equal(whole.values, parts.values)


def test_the_grid_is_scipys_butterworth_then_linear_interpolation():
    """Decimating 1 kHz to 166.7 Hz: sosfilt from rest on the first sample, then np.interp."""
    rng = np.random.default_rng(6)
    stamps = T0 + np.arange(3000, dtype=np.int64) * MS
    values = rng.normal(size=(3000, 2)) + np.sin(np.arange(3000) * 0.05)[:, None]
    signal = UniformSignal(2, 20.0, 10 ** 12)
    _append_all(signal, stamps, values, [3, 10, 11, 500, 2999])
    sos = scipy.signal.butter(4, 0.8 / 6, output='sos')
    zi = scipy.signal.sosfilt_zi(sos)[:, :, None] * values[0]
    filtered, _ = scipy.signal.sosfilt(sos, values, axis=0, zi=zi)
    for j in range(2):
        expected = np.interp(signal.times.astype(float), stamps.astype(float), filtered[:, j])
        np.testing.assert_allclose(signal.values[:, j], expected, rtol=0, atol=1e-12)


def test_the_history_keeps_earlier_views_as_they_were():
    from crb_stability.vibration.history import TimedRows
    rows = TimedRows(2, capacity=4)
    rows.append(np.arange(3), np.ones((3, 2)))
    view = rows.values
    rows.append(np.arange(3, 9), np.full((6, 2), 2.0))        # grows: a new storage
    rows.forget_before(5)
    rows.append(np.arange(9, 30), np.full((21, 2), 3.0))
    np.testing.assert_array_equal(view, np.ones((3, 2)))
    assert rows.times.tolist() == list(range(5, 30)) and len(rows) == 25
    assert rows.values[:4].tolist() == [[2.0, 2.0]] * 4
    rows.replace(np.array([1, 2]), np.zeros((2, 2)))
    assert rows.times.tolist() == [1, 2]


def test_a_gap_or_a_change_of_rate_restarts_the_grid_and_is_counted():
    stamps = T0 + np.arange(100, dtype=np.int64) * 10 * MS
    later = stamps[-1] + 500 * MS + np.arange(100, dtype=np.int64) * 10 * MS    # a 0.5 s gap
    faster = later[-1] + np.arange(1, 101, dtype=np.int64) * 2 * MS               # 500 Hz
    signal = UniformSignal(1, 20.0, 10 ** 12)
    for block in (stamps, later, faster):
        signal.append(block, np.ones((block.size, 1)), np.zeros(block.size, dtype=bool))
    assert signal.restarts == 2
    assert signal.nominal_ns == 2 * MS and signal.times[0] > later[-1]


def test_a_joint_missing_longer_than_a_gap_starts_its_window_again():
    stamps = T0 + np.arange(200, dtype=np.int64) * 10 * MS
    values = np.ones((200, 2))
    values[50:80, 1] = np.nan                       # 0.3 s: longer than 4 intervals
    values[120:122, 1] = np.nan                     # 20 ms: held over
    signal = UniformSignal(2, 20.0, 10 ** 12)
    signal.append(stamps, values, np.zeros(200, dtype=bool))
    _, _, starts = signal.window(10 ** 12)
    assert starts[0] == 0
    assert signal.times[starts[1]] >= stamps[80]
    assert np.all(np.isfinite(signal.values))
    assert signal.newest_valid_ns.tolist() == [stamps[-1], stamps[-1]]


# ---- estimates ----------------------------------------------------------------------------


def _levels(windows, settings=SETTINGS, **kwargs):
    fs = 100.0
    lengths = np.full(windows.shape[0], windows.shape[1])
    return estimate_windows(windows, lengths, 1 / fs, settings, np.ones(windows.shape[0]),
                            **kwargs)


def _five_kinds():
    """Return 10 s at 100 Hz of: sustained, small, growing, free decay (from 8 s), quiet."""
    fs = 100.0
    t = np.arange(1000) / fs
    rng = np.random.default_rng(6)
    noise = 1e-5 * rng.normal(size=(5, t.size))
    w = 2 * np.pi * 6.0
    sustained = 0.004 * np.sin(w * t)                           # 4 mm, steady: WARN
    small = 0.0004 * np.sin(w * t)                              # below amplitude_warn: OK
    growing = 0.0001 * np.exp(0.02 * w * t) * np.sin(w * t)     # zeta -0.02: ERROR
    free = np.where(t > 8.0, 0.004 * np.exp(-0.03 * w * (t - 8.0))
                    * np.cos(w * np.sqrt(1 - 0.03 ** 2) * (t - 8.0)), 0.0)    # OK, ringdown
    quiet = np.zeros(t.size)
    return np.stack([sustained, small, growing, free, quiet]) + noise


def test_each_level_and_what_the_estimate_rests_on():
    out = _levels(_five_kinds())
    assert out.level.tolist() == [WARN, OK, ERROR, OK, OK]
    assert [ESTIMATES[e] for e in out.estimate] == ['running', 'running', 'transient',
                                                    'ringdown', '']
    np.testing.assert_allclose(out.frequency[:4], 6.0, rtol=0.01)
    assert out.damping_ratio[2] == pytest.approx(-0.02, rel=0.1)
    assert out.damping_high[2] < 0
    assert out.damping_ratio[3] == pytest.approx(0.03, rel=0.1)
    assert out.damping_low[3] > 0
    assert out.amplitude[0] == pytest.approx(0.004, rel=0.02)
    assert out.above_warn.tolist() == [True, False, False, False, False]
    assert np.isnan(out.frequency[4]) and CAUSES[out.cause[4]] == 'none'
    assert [CAUSES[c] for c in out.cause[:4]] == ['unknown'] * 4       # no command given


def test_each_estimate_lies_in_its_interval_and_the_tip_is_the_signal_times_scale():
    windows = _five_kinds()
    out = _levels(windows)
    fitted = slice(0, 4)
    for low, value, high in [('frequency_low', 'frequency', 'frequency_high'),
                             ('damping_low', 'damping_ratio', 'damping_high'),
                             ('amplitude_low', 'amplitude', 'amplitude_high')]:
        np.testing.assert_array_less(getattr(out, low)[fitted], getattr(out, value)[fitted])
        np.testing.assert_array_less(getattr(out, value)[fitted], getattr(out, high)[fitted])
    assert out.amplitude_low[0] < 0.004 < out.amplitude_high[0]        # the sine's, 4 mm
    np.testing.assert_array_equal(out.duration, 10.0)                   # the window [s]
    assert out.cycles[0] == pytest.approx(60.0, rel=0.01)               # running: the window
    assert 11.0 <= out.cycles[3] <= 12.0                                # the decay since 8 s
    assert not out.rate_too_low.any()
    # The tip amplitude is the deflection times the link length; nothing else changes.
    scale = np.array([0.5, 3.0, 1.5, 3.0, 1.0])
    scaled = estimate_windows(windows, np.full(5, windows.shape[1]), 0.01, SETTINGS, scale)
    for field in ('amplitude', 'amplitude_low', 'amplitude_high'):
        np.testing.assert_allclose(getattr(scaled, field)[fitted],
                                   scale[fitted] * getattr(out, field)[fitted], rtol=1e-12)
    np.testing.assert_array_equal(scaled.frequency, out.frequency)
    # 0.4 mm x 3 crosses amplitude_warn (1 mm): WARN; 4 mm x 0.5 stays above it.
    assert scaled.level.tolist() == [WARN, WARN, ERROR, OK, OK]


def test_a_sudden_onset_is_no_growth():
    fs = 100.0
    t = np.arange(1000) / fs
    w = 2 * np.pi * 6.0
    onset = np.where(t > 9.6, 0.004 * np.exp(-0.03 * w * (t - 9.6)) * np.sin(w * (t - 9.6)),
                     0.0)
    out = _levels(onset[None, :] + 1e-6 * np.random.default_rng(1).normal(size=t.size))
    assert out.level[0] != ERROR


def test_an_oscillation_that_ended_is_never_estimated_at_another_frequency():
    # 4 mm sines at 1-15 Hz that stop anywhere in the window, in noise of 1 um to 1 mm, some
    # on a drift. Once a sine has stopped more than min_cycles ago, the recent cycles hold only
    # noise; their fit had given up to 6 times the sine's frequency (39 of these 400 windows).
    fs = 100.0
    t = np.arange(1000) / fs
    rng = np.random.default_rng(0)
    truth = rng.uniform(1.0, 15.0, 400)
    stops = rng.uniform(2.0, 9.9, 400)
    noise = 10 ** rng.uniform(-6, -3, 400)
    windows = (np.where(t < stops[:, None], 0.004 * np.sin(2 * np.pi * truth[:, None] * t), 0.0)
               + noise[:, None] * rng.normal(size=(400, t.size))
               + rng.integers(0, 2, 400)[:, None] * 0.001 * t)
    out = _levels(windows)
    found = np.isfinite(out.frequency)
    assert 100 < found.sum() < 400                  # ended long ago: no estimate for some
    np.testing.assert_array_less(np.abs(out.frequency[found] / truth[found] - 1), 0.21)
    assert {NOTES[n] for n in out.note[~found]} <= {'no fit', 'no oscillation'}
    assert {ESTIMATES[e] for e in out.estimate[~found]} == {''}
    assert set(out.level[~found].tolist()) == {OK}


def test_a_ringdown_that_died_into_the_noise_is_fitted_from_its_onset():
    # The recent cycles are noise (the recent fit explains little): the onset is the largest
    # half cycle of the last 30 cycles, and the fit starts there, never before it.
    fs = 100.0
    t = np.arange(1000) / fs
    w = 2 * np.pi * 6.0
    zeta = 0.05
    onsets = np.array([7.0, 7.5, 8.0, 8.25])
    age = t - onsets[:, None]
    free = np.where(age > 0, 0.004 * np.exp(-zeta * w * age)
                    * np.cos(w * np.sqrt(1 - zeta ** 2) * age + 0.3), 0.0)
    out = _levels(free + 1e-4 * np.random.default_rng(3).normal(size=free.shape))
    assert [ESTIMATES[e] for e in out.estimate] == ['ringdown'] * onsets.size
    assert out.level.tolist() == [OK] * onsets.size
    np.testing.assert_allclose(out.frequency, 6.0, rtol=0.005)
    np.testing.assert_allclose(out.damping_ratio, zeta, rtol=0.1)
    cycles_since_onset = (t[-1] + 1 / fs - onsets) * 6.0
    assert np.all(out.cycles <= cycles_since_onset)
    assert np.all(out.cycles >= cycles_since_onset - 1.0)


def test_cause_command_mechanical_or_unknown():
    fs = 100.0
    t = np.arange(1000) / fs
    w = 2 * np.pi * 6.0
    forced = 0.004 * np.sin(w * t + 0.4)
    free = np.where(t > 8.0, 0.004 * np.exp(-0.03 * w * (t - 8.0)) * np.sin(w * (t - 8.0)), 0)
    command = np.stack([np.sin(w * t), np.where(t > 8.0, 0.0, 1.0)])
    out = _levels(np.stack([forced, free]) + 1e-6, command=command,
                  model_frequency=np.array([6.1, 6.1]))
    assert [CAUSES[c] for c in out.cause] == ['command', 'mechanical']
    # The model's mode far from the oscillation: not known to be mechanical.
    far = _levels(free[None, :] + 1e-6, command=command[1:], model_frequency=np.array([2.0]))
    assert CAUSES[far.cause[0]] == 'unknown'


def test_a_short_window_is_stale_and_a_slow_rate_is_never_a_silent_ok():
    short = _levels(np.zeros((1, 300)))                 # 3 s: 3 cycles of 0.5 Hz need 6
    assert short.level[0] == STALE
    fs = 50.0                                           # 4 x 20 Hz need 80
    out = estimate_windows(np.zeros((1, 500)), np.array([500]), 1 / fs, SETTINGS,
                           np.ones(1))
    assert out.level[0] == WARN and out.rate_too_low[0]


def test_settings_refuse_a_band_or_window_that_cannot_be():
    with pytest.raises(ParameterError, match="'vibration.min_frequency'"):
        VibrationSettings(min_frequency=30.0, max_frequency=20.0)
    with pytest.raises(ParameterError, match="'vibration.window'.*at least 6 s"):
        VibrationSettings(window=5.0, min_frequency=0.5)


# ---- the monitor on the model ----------------------------------------------------------


def stiff_values(**overrides):
    """Return the packaged arm with a 10 Hz mode per joint (S = I (2 pi 10)^2), stopping."""
    values = read_params_file(None)
    inertia = np.array(values['inertia_without_payload'])
    values.update({'joint_stiffness': list(inertia * (2 * np.pi * 10) ** 2),
                   'voltage_profile': 'stop_and_go', 'voltage_frequency': 0.2,
                   'sensor_noise_std': 1e-5})
    values.update(overrides)
    return values


@pytest.fixture(scope='module')
def stiff_stream():
    return Stream(stiff_values(), 500.0, 30.0, seed=2)


def run_monitor(stream, settings=SETTINGS, cuts=50, command=None):
    robot = stream.robot
    modes = analyze(robot)
    monitor = VibrationMonitor(settings, robot.link_length, 'deflection', 10 ** 9,
                               modes.natural_frequency / (2 * np.pi))
    link, motor = stream.joint_states()[0], stream.motor_states()[0]
    beta = link - motor
    stamps = stream.stamps_ns
    for a in range(0, stamps.size, cuts):
        b = min(a + cuts, stamps.size)
        if command is not None:              # as they come: each step's with its states
            monitor.add_commands(stamps[a:b], command[a:b])
        monitor.add(stamps[a:b], beta[a:b], np.zeros(b - a, dtype=bool))
    return monitor.take(), modes


def test_the_ringdowns_of_the_simulator_give_the_models_modes(stiff_stream):
    estimates, modes = run_monitor(stiff_stream)
    truth_f = modes.natural_frequency / (2 * np.pi)
    for j in (0, 2, 4, 5):                             # light damping: many ringdowns
        rows = estimates.estimate[:, j] == ESTIMATES.index('ringdown')
        assert rows.sum() >= 10
        np.testing.assert_allclose(estimates.frequency[rows, j], truth_f[j], rtol=0.005)
        np.testing.assert_allclose(estimates.damping_ratio[rows, j], modes.damping_ratio[j],
                                   rtol=0.05)


def test_a_ringdown_is_fitted_from_its_onset_whatever_the_estimates_phase():
    # Estimates fall on the stamps' 2 Hz ticks, anywhere in a move or a stop: less than
    # min_cycles after one, the recent fit straddles two responses (it was 1.2 % off, 3x the
    # damping). Ten phases of the ticks in the 5 s profile, at sim_node's 250 Hz; the
    # transients' tip amplitude reaches 0.8 mm: amplitude_warn below it.
    settings = VibrationSettings(rate_hz=2.0, window=4.0, min_frequency=1.0,
                                 amplitude_warn=0.0005)
    values = dict(stiff_values(), sensor_noise_std=1e-5)
    robot = RobotParams.from_values(values)
    modes = analyze(robot)
    truth_f = modes.natural_frequency[0] / (2 * np.pi)
    short = louds = 0
    for phase_s in np.arange(10) * 0.05:
        stream = Stream(values, 250.0, 12.0, start_ns=T0 + int(phase_s * 1e9), seed=7)
        estimates, _ = run_monitor(stream, settings)
        rows = estimates.estimate[:, 0] == ESTIMATES.index('ringdown')
        assert rows.sum() >= 10
        np.testing.assert_allclose(estimates.frequency[rows, 0], truth_f, rtol=0.001)
        np.testing.assert_allclose(estimates.damping_ratio[rows, 0], modes.damping_ratio[0],
                                   rtol=0.05)
        short += int((estimates.cycles[rows, 0] < settings.min_cycles).sum())
        transient = estimates.estimate[:, 0] == ESTIMATES.index('transient')
        # A decaying transient above amplitude_warn is no sustained oscillation: OK, and said.
        loud = transient & (estimates.amplitude[:, 0] >= settings.amplitude_warn)
        assert set(estimates.level[loud, 0].tolist()) <= {OK}
        assert all(m.startswith('transient oscillation at ') for m in estimates.message[loud, 0])
        louds += int(loud.sum())
    assert short > 0 and louds > 0          # both cases happened: fitted short, or a transient


def test_estimates_are_the_same_however_the_samples_come(stiff_stream):
    one, _ = run_monitor(stiff_stream, cuts=1)
    block, _ = run_monitor(stiff_stream, cuts=4096)
    assert len(one) == len(block) == 60                # 2 Hz over 30 s
    np.testing.assert_array_equal(one.stamp_ns, block.stamp_ns)
    np.testing.assert_array_equal(one.level, block.level)
    for field in ('frequency', 'damping_ratio', 'amplitude', 'cycles'):
        np.testing.assert_allclose(getattr(one, field), getattr(block, field), rtol=1e-9,
                                   atol=1e-15, equal_nan=True)


def test_a_free_ringdown_is_mechanical_and_the_applied_voltage_is_the_command(stiff_stream):
    settings = dataclasses.replace(SETTINGS, command_topic='applied_voltages')
    estimates, _ = run_monitor(stiff_stream, settings, command=stiff_stream.voltages)
    rows = estimates.estimate[:, 0] == ESTIMATES.index('ringdown')
    assert {CAUSES[c] for c in estimates.cause[rows, 0]} == {'mechanical'}


def test_a_sine_command_off_the_mode_is_the_command():
    values = stiff_values(voltage_profile='sine', voltage_frequency=3.0)
    stream = Stream(values, 500.0, 20.0, seed=3)
    settings = dataclasses.replace(SETTINGS, command_topic='applied_voltages')
    estimates, _ = run_monitor(stream, settings, command=stream.voltages)
    late = estimates.stamp_ns > stream.stamps_ns[0] + 12 * 10 ** 9
    assert {CAUSES[c] for c in estimates.cause[late].ravel()} == {'command'}
    np.testing.assert_allclose(estimates.frequency[late], 3.0, rtol=0.01)


def test_no_valid_sample_for_stale_timeout_is_stale(stiff_stream):
    robot = stiff_stream.robot
    monitor = VibrationMonitor(SETTINGS, robot.link_length, 'deflection', 10 ** 9)
    beta = stiff_stream.joint_states()[0] - stiff_stream.motor_states()[0]
    beta[2000:, 3] = np.nan                             # joint_4 lost after 4 s
    monitor.add(stiff_stream.stamps_ns, beta, np.zeros(beta.shape[0], dtype=bool))
    estimates = monitor.take()
    last = len(estimates) - 1
    assert estimates.level[last, 3] == STALE
    assert estimates.message[last, 3].startswith('no valid data for ')
    assert estimates.level[last, 0] != STALE


def test_the_input_status_says_a_rate_too_low_for_the_band_and_counts_restarts():
    from crb_stability.monitor import (batch_of, input_status, Messages, MONITOR_PARAMETERS,
                                       StabilityMonitor)
    values = resolve(dict(read_params_file(None), deflection_source='torque_sensor'),
                     MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    names = tuple(values['joint_names'])
    # 20 Hz joint states for 8 s, a 2 s gap, 4 s more: too slow for 20 Hz (needs 80 Hz).
    stamps = np.concatenate([np.arange(160), np.arange(200, 280)]) * 50 * MS + T0
    for k, stamp in enumerate(stamps.tolist()):
        value = 0.01 * np.sin(0.3 * k)                  # moving: not frozen values
        message = (stamp, names, [value] * 6, [0.0] * 6, [value] * 6)
        monitor.process(joint_states=Messages(batch_of([message]), np.array([stamp])),
                        now_ns=stamp)
    level, _, message, _, status = input_status(monitor, 'm: input', 'arm', 0.1)
    assert level == WARN
    assert message.endswith(
        'joint-state rate 20 Hz too low for vibration up to 20 Hz (needs 80 Hz: 4 samples per '
        'cycle; lower vibration.max_frequency or raise the rate)')
    assert dict(status)['vibration_restarts'] == '1'
    estimates = monitor.vibration.take()
    prefix = 'joint-state rate too low: 20 Hz gives fewer than 4 samples per cycle of 20 Hz'
    # Before the gap, once the window holds 6 s: WARN for the rate, never a silent OK.
    full = (estimates.stamp_ns >= T0 + 6 * 10 ** 9) & (estimates.stamp_ns < T0 + 8 * 10 ** 9)
    assert full.sum() == 2 and set(estimates.level[full].ravel().tolist()) == {WARN}
    assert all(m.startswith(prefix) for m in estimates.message[full].ravel())
    # After it the window starts again: STALE while collecting, and still said.
    assert set(estimates.level[-1].tolist()) == {STALE}
    assert estimates.message[-1][0].startswith(prefix + ' (needs 80 Hz); collecting: ')


# ---- identification -----------------------------------------------------------------------


def test_the_stiffness_and_damping_that_give_a_mode_reproduce_it_exactly():
    robot = load_robot_params()
    stiff = dataclasses.replace(robot, joint_stiffness=robot.inertia_without_payload
                                * (2 * np.pi * 10) ** 2)
    modes = analyze(stiff)
    stiffness, damping, reasons = stiffness_and_damping(
        robot, modes.natural_frequency / (2 * np.pi), modes.damping_ratio)
    assert reasons == ('',) * 6
    np.testing.assert_allclose(stiffness, stiff.joint_stiffness, rtol=1e-12)
    np.testing.assert_allclose(damping, stiff.joint_damping, rtol=1e-9)


def test_a_mode_the_model_cannot_have_is_refused_with_the_reason():
    robot = load_robot_params()
    _, _, reasons = stiffness_and_damping(robot, np.array([10.0, 10.0, np.nan, 10, 10, 10]),
                                          np.array([0.5, -0.01, 0.02, 0.02, 0.02, 0.02]))
    assert 'too large for I_arm / I1 = 1' in reasons[0]
    assert 'not positive' in reasons[1]
    assert reasons[2] == 'no mode measured' and reasons[3:5] == ('',) * 2
    # joint_6: a 10 Hz mode at zeta 0.02 needs, with either real pole, less damping than the
    # motor's back-EMF alone gives (k_e = eta_m eta_g kt N^2 kb / Ra, 3.66 N m s/rad).
    assert reasons[5].startswith('the mode needs c = Ct + k_e = 3.11 N m s/rad at most')


def test_the_monitors_parameters_include_vibration_with_a_command_topic():
    from crb_stability.monitor import MONITOR_PARAMETERS
    values = resolve(read_params_file(None), MONITOR_PARAMETERS)
    settings = VibrationSettings.from_values(values)
    assert settings.command_topic == 'applied_voltages' and settings.command_field == 'effort'
    assert settings.enabled and settings.rate_hz == 1.0
