"""Vibration monitoring's core: against analytic damped sines, scipy's filters and the model."""

import dataclasses

from crb_stability.model import analyze, FlexibleJointArm, Stream
from crb_stability.params import (load_robot_params, ParameterError, read_params_file, resolve,
                                  RobotParams)
from crb_stability.serde import OK, STALE, WARN
from crb_stability.vibration import (CAUSES, command_component, ESTIMATES, resonant_gain,
                                     ssi_cov_interval, VibrationMonitor, VibrationSettings)
import numpy as np
import pytest
import scipy.signal

MS = 1_000_000
T0 = 1_700_000_000 * 10 ** 9
SETTINGS = VibrationSettings(rate_hz=2.0, window=10.0, min_frequency=0.5, max_frequency=20.0,
                             amplitude_warn=0.001, min_cycles=5.0)


def resonator(f, zeta, samples, fs, rng):
    """Return a lightly damped mode driven by white noise (exact discrete poles)."""
    r = np.exp(-zeta * 2 * np.pi * f / fs)
    theta = 2 * np.pi * f * np.sqrt(1 - zeta ** 2) / fs
    y = scipy.signal.lfilter([1.0], [1.0, -2 * r * np.cos(theta), r * r],
                             rng.normal(size=samples + 4000))[4000:]
    return y / y.std()


# ---- SSI-COV ---------------------------------------------------------------------------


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


def test_ssi_cov_without_a_candidate_gives_nan_for_that_row_only():
    # A spectral stage that found no peak gives NaN (it raised ValueError: "Maximum allowed
    # size exceeded" from the lags of a NaN spacing).
    rng = np.random.default_rng(4)
    f, fs = 11.0, 220.0
    y = resonator(f, 0.02, int(100 * fs / f), fs, rng)
    rows = np.stack([y, y, y])
    frequency, ratio, f_half, z_half = ssi_cov_interval(rows, fs, np.array([np.nan, f, 0.0]))
    alone = ssi_cov_interval(y[None, :], fs, np.array([f]))
    assert np.isnan([frequency[0], ratio[0], f_half[0], z_half[0]]).all()
    assert np.isnan([frequency[2], ratio[2], f_half[2], z_half[2]]).all()
    assert (frequency[1], ratio[1], f_half[1], z_half[1]) == tuple(v[0] for v in alone)
    assert frequency[1] == pytest.approx(f, rel=0.02)


def test_unbiased_autocorrelation_gives_a_sustained_sine_no_damping():
    # Dividing the autocorrelation by N (not N - k) read a pure 1 Hz sine over 10 s at zeta
    # 0.0177: a mode looked better damped than it is.
    fs = 50.0
    t = np.arange(int(10 * fs)) / fs
    x = np.sin(2 * np.pi * 1.0 * t) + 1e-3 * np.random.default_rng(0).normal(size=t.size)
    _, ratio, _, _ = (v[0] for v in ssi_cov_interval(x[None, :], fs, np.array([1.0])))
    assert abs(ratio) < 0.002


def test_command_component_weighs_amplitude_and_coherence():
    fs, f = 200.0, 10.0
    t = np.arange(2000) / fs
    command = np.sin(2 * np.pi * f * t)
    forced = 3.0 * np.sin(2 * np.pi * f * t + 0.7)
    noise = np.random.default_rng(2).normal(size=t.size)
    coherence, signal_amplitude, command_amplitude = command_component(
        forced + 0.1 * noise, command, fs, f)
    assert coherence > 0.95
    assert signal_amplitude == pytest.approx(3.0, rel=0.02)
    assert command_amplitude == pytest.approx(1.0, rel=0.02)
    assert command_component(forced, noise, fs, f)[0] < 0.5
    assert command_component(forced, np.zeros(t.size), fs, f)[0] == 0.0    # a stopped command
    assert np.isnan(command_component(forced[:40], command[:40], fs, f)[0])   # 2 cycles
    np.testing.assert_allclose(resonant_gain(np.array([0.05, 0.001, np.nan])), [10, 50, 50])


def test_the_voltage_response_is_the_closed_form_of_the_flexible_joint():
    # beta / V = -s b / ((s^2 + S / I_arm) (I1 s + c) + S s), from eqs. 14-15.
    robot = load_robot_params()
    model = FlexibleJointArm(robot)
    f = np.array([0.5, 3.0, 12.0, 40.0, 7.0, 7.0])
    joints = np.array([0, 1, 2, 3, 4, 5])
    s = 2j * np.pi * f
    b = model.torque_per_volt[joints]
    c = model.back_emf_damping[joints] + robot.joint_damping[joints]
    stiffness, i1 = robot.joint_stiffness[joints], robot.motor_side_inertia[joints]
    i_arm = robot.arm_inertia[joints]
    expected = np.abs(-s * b / ((s ** 2 + stiffness / i_arm) * (i1 * s + c) + stiffness * s))
    np.testing.assert_allclose(model.deflection_per_volt(f, joints), expected, rtol=1e-9)


# ---- the monitor ----------------------------------------------------------------------------


def feed(monitor, stamps, x, step=20):
    for a in range(0, stamps.size, step):
        b = min(a + step, stamps.size)
        monitor.add(stamps[a:b], x[a:b], np.zeros(b - a, dtype=bool))
    return monitor.take()


def test_a_short_window_is_stale_only_while_no_band_could_show_three_cycles():
    # 100 Hz samples of silence: after 0.1 s the top band (12.5-25 Hz) holds 3 cycles of its
    # lowest frequency; until 6 s, the message says what the lowest band waits for.
    stamps = T0 + np.arange(700, dtype=np.int64) * 10 * MS
    monitor = VibrationMonitor(dataclasses.replace(SETTINGS, max_frequency=0.0, rate_hz=10.0),
                               np.ones(1))
    out = feed(monitor, stamps, np.zeros((700, 1)))
    age = (out.stamp_ns - stamps[0]) * 1e-9
    assert set(out.level[age < 0.2, 0].tolist()) == {STALE}
    assert set(out.level[age >= 0.3, 0].tolist()) == {OK}
    middle = np.flatnonzero((age > 1.0) & (age < 5.0))
    assert all('(3 cycles of 0.5 Hz need 6 s)' in m for m in out.message[middle, 0])
    assert not any('need' in m for m in out.message[age > 6.5, 0])


def test_a_slow_rate_is_never_a_silent_ok():
    stamps = T0 + np.arange(1000, dtype=np.int64) * 20 * MS        # 50 Hz for a 20 Hz band
    monitor = VibrationMonitor(SETTINGS, np.ones(1))
    out = feed(monitor, stamps, np.zeros((1000, 1)))
    assert out.level[-1, 0] == WARN and monitor.rate_note().startswith(
        'joint-state rate 50 Hz too low for vibration up to 20 Hz (needs 80 Hz')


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
    from crb_stability.monitor.vibration_feed import command_response
    robot = stream.robot
    modes = analyze(robot)
    # The voltage's response through the model: a coherent command is the cause only if it
    # could produce the amplitude.
    response = command_response('effort', robot, (FlexibleJointArm(robot),) * 2)
    monitor = VibrationMonitor(settings, robot.link_length, 'deflection', 10 ** 9,
                               modes.natural_frequency / (2 * np.pi), response)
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


@pytest.mark.parametrize('phase_s', [0.2, 0.45])
def test_a_ringdown_shorter_than_six_cycles_is_judged_after_its_stop(phase_s):
    # At these phases of the 2 Hz ticks, an estimate falls 0.55 s (5.5 cycles) after a stop
    # or a start: three coherence blocks of two cycles reached back to the command's step
    # and called the ringdown the command's (sim_node at 250 Hz, CI).
    settings = VibrationSettings(rate_hz=2.0, window=4.0, min_frequency=1.0,
                                 command_topic='applied_voltages')
    stream = Stream(stiff_values(), 250.0, 12.0, start_ns=T0 + int(phase_s * 1e9), seed=7)
    estimates, _ = run_monitor(stream, settings, command=stream.voltages)
    rows = estimates.estimate[:, 0] == ESTIMATES.index('ringdown')
    short = rows & (estimates.cycles[:, 0] < 6)
    assert short.sum() >= 3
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
    # A band set (the packaged default is automatic: a quarter of the rate) keeps its meaning.
    values = resolve(dict(read_params_file(None), deflection_source='torque_sensor',
                          **{'vibration.max_frequency': 20.0}), MONITOR_PARAMETERS)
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
    assert dict(status)['vibration_bridged'] == '0'
    assert dict(status)['vibration_band_top_hz'] == '5.0'        # what 20 Hz can show
    estimates = monitor.vibration.take()
    prefix = 'joint-state rate too low: 20 Hz gives fewer than 4 samples per cycle of 20 Hz'
    # Before the gap, once the window holds 6 s: WARN for the rate, never a silent OK.
    full = (estimates.stamp_ns >= T0 + 6 * 10 ** 9) & (estimates.stamp_ns < T0 + 8 * 10 ** 9)
    assert full.sum() == 2 and set(estimates.level[full].ravel().tolist()) == {WARN}
    assert all(m.startswith(prefix) for m in estimates.message[full].ravel())
    # After it the window starts again: the bands that hold 3 cycles already estimate, and
    # the rate is still said.
    assert set(estimates.level[-1].tolist()) == {WARN}
    assert all(m.startswith(prefix) for m in estimates.message[-1])


def test_the_input_status_says_where_a_line_above_the_band_was_seen():
    from crb_stability.monitor import (batch_of, input_status, Messages, MONITOR_PARAMETERS,
                                       StabilityMonitor)
    values = resolve(dict(read_params_file(None), deflection_source='torque_sensor',
                          **{'vibration.max_frequency': 20.0, 'vibration.rate_hz': 2.0}),
                     MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    names = tuple(values['joint_names'])
    rng = np.random.default_rng(0)
    stamps = T0 + np.arange(4000, dtype=np.int64) * MS                 # 4 s at 1 kHz
    t = (stamps - T0) * 1e-9
    line = np.sin(2 * np.pi * 31.0 * t)                                 # a 31 Hz torque line
    for block in range(0, 4000, 500):
        messages = [(int(stamps[k]), names, [0.01 * np.sin(t[k])] * 6, [0.0] * 6,
                     [0.0, line[k] + 1e-4 * rng.normal(), 0.0, 0.0, 0.0, 0.0])
                    for k in range(block, block + 500)]
        monitor.process(joint_states=Messages(batch_of(messages), stamps[block:block + 500]),
                        now_ns=int(stamps[block + 499]))
    level, _, message, _, status = input_status(monitor, 'm: input', 'arm', 0.1)
    assert level == OK
    assert message == ('all input valid; a spectral line at 31 Hz above the vibration band '
                       '(up to 20 Hz) on joint_2: vibration.max_frequency 38.8 would see it')
    assert dict(status)['vibration_band_top_hz'] == '20.0'


def test_the_monitors_parameters_include_vibration_with_a_command_topic():
    from crb_stability.monitor import MONITOR_PARAMETERS
    values = resolve(read_params_file(None), MONITOR_PARAMETERS)
    settings = VibrationSettings.from_values(values)
    assert settings.command_topic == 'applied_voltages' and settings.command_field == 'effort'
    assert settings.enabled and settings.rate_hz == 1.0


def test_an_estimate_is_supported_when_its_interval_is_no_wider_than_itself():
    from crb_stability.vibration import supported
    value = np.array([1.0, 1.0, -0.02, 0.02, np.nan, 1.0])
    low = np.array([0.5, 0.0, -0.03, 0.0, 0.0, np.nan])
    high = np.array([1.5, 1.01, -0.01, 0.021, 1.0, 2.0])
    np.testing.assert_array_equal(supported(value, low, high),
                                  [True, False, True, False, False, False])
