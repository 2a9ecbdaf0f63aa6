"""
The vibration monitor (vibration.monitor): when it estimates, what it reads and what it says.

On sums of sines of known frequency and amplitude at 200 Hz (a band of 2-20 Hz in four
octaves), and on hand-made estimates for how the octaves' are merged: each expected value is
the signal's own (its frequency, its amplitude times the scale) or a count of stamps.
"""

from types import SimpleNamespace

from crb_stability.serde import ERROR, OK, STALE, WARN
from crb_stability.vibration import CAUSES, NOTES, VibrationMonitor, VibrationSettings
from crb_stability.vibration.estimate import empty_estimates, Estimates
from crb_stability.vibration.monitor import _above_limit, _band_input, _merge
import numpy as np
import pytest

T0 = 1_800_000_000 * 10 ** 9            # a multiple of the 0.5 s tick
FS = 200.0
SETTINGS = VibrationSettings(rate_hz=2.0, window=5.0, min_frequency=2.0, max_frequency=20.0)


def stream(seconds, *lines, joints=1, noise=1e-6, seed=0, fs=FS):
    """Return stamps (K,) [ns] and (K, joints) sines ``(frequency, amplitude)`` in noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(seconds * fs))) / fs
    x = np.zeros((t.size, joints))
    for f, amplitude in lines:
        x += amplitude * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 2 * np.pi, joints))
    return T0 + np.round(t * 1e9).astype(np.int64), x + noise * rng.normal(size=x.shape)


def run(monitor, stamps, x, block=50, ready_ns=None):
    """Feed ``monitor`` in blocks of ``block`` samples; return all its estimates."""
    for a in range(0, stamps.size, block):
        b = min(a + block, stamps.size)
        monitor.add(stamps[a:b], x[a:b], np.zeros(b - a, dtype=bool),
                    None if ready_ns is None else ready_ns[a:b])
    return monitor.take()


def full(estimates, seconds=SETTINGS.window):
    """Return the rows made once the window is full."""
    return (estimates.stamp_ns - T0) * 1e-9 >= seconds


# ---- what is seen ---------------------------------------------------------------------------


@pytest.mark.parametrize('frequency', [2.2, 3.0, 5.0, 10.0, 19.8])
def test_a_clean_sine_is_estimated_in_every_estimate_of_a_full_window(frequency):
    # 1 mm in 1 um of noise, on the octaves' shared edges too (5, 10 Hz): whitened, the high-
    # pass's stop band lifted the line's own leakage above it (2.2, 3, 10 Hz read "no
    # oscillation" once the window was full), and a line on an edge was in neither octave.
    stamps, x = stream(8.0, (frequency, 1e-3))
    out = run(VibrationMonitor(SETTINGS, np.ones(1)), stamps, x)
    rows = full(out)
    assert rows.sum() == 6
    np.testing.assert_allclose(out.frequency[rows, 0], frequency, rtol=0.005)
    np.testing.assert_allclose(out.amplitude[rows, 0], 1e-3, rtol=0.02)


@pytest.mark.parametrize('frequency', [2.02, 5.05, 10.1])
def test_a_clean_sine_at_an_octaves_bottom_reads_its_amplitude_to_a_ten_thousandth(frequency):
    # The fits read the level before the octave's high-pass: its gain is divided out, the
    # high-pass's is not (at the octave's bottom, twice its corner, a 4th-order Butterworth
    # passes 0.998: +0.2 % if divided out too). Measured: within 5e-7 in 1 nm of noise.
    stamps, x = stream(8.0, (frequency, 1e-3), noise=1e-9)
    out = run(VibrationMonitor(SETTINGS, np.ones(1)), stamps, x)
    rows = full(out)
    assert rows.sum() == 6
    np.testing.assert_allclose(out.amplitude[rows, 0], 1e-3, rtol=1e-4)


def test_a_clean_sine_near_the_top_reads_its_amplitude_through_the_low_passes_gain():
    # At 1 kHz into a 2-20 Hz band the anti-alias low-pass and the halvings pass 0.999994 of
    # 19.6 Hz (the octaves' plan): divided out, the amplitude is within 1e-6 (measured 3e-7).
    settings = VibrationSettings(rate_hz=2.0, window=5.0, min_frequency=2.0, max_frequency=20.0)
    stamps, x = stream(8.0, (19.6, 1e-3), noise=1e-9, fs=1000.0)
    out = run(VibrationMonitor(settings, np.ones(1)), stamps, x, block=100)
    rows = full(out)
    assert rows.sum() == 6
    np.testing.assert_allclose(out.amplitude[rows, 0], 1e-3, rtol=1e-6)


@pytest.mark.parametrize('lines', [((12.0, 1e-3), (7.0, 1e-3)), ((12.0, 1e-3), (36.0, 3e-3)),
                                   ((17.0, 1e-3), (9.0, 1e-3)), ((12.0, 1e-3), (24.0, 1e-3)),
                                   ((8.0, 1e-3), (2.3, 1e-3))])
def test_two_lines_in_two_octaves_or_one_above_the_band_are_each_estimated(lines):
    # Each octave's fits read the level before its high-pass: every other line was in them
    # ("a spectral peak that no damped oscillation fits" at 12 + 36, 12 + 24, 17 + 9 Hz; 12 Hz
    # beside 7 Hz read 1.21 mm). The dominant is either line, at its own amplitude. (Two
    # lines in one octave are open: doc/vibration.md.)
    stamps, x = stream(8.0, *lines, noise=1e-5)
    out = run(VibrationMonitor(SETTINGS, np.ones(1)), stamps, x)
    rows = full(out)
    frequency = out.frequency[rows, 0]
    inside = [f for f, _ in lines if f <= SETTINGS.max_frequency]
    assert np.all(np.min([np.abs(frequency / f - 1) for f in inside], axis=0) < 0.005)
    np.testing.assert_allclose(out.amplitude[rows, 0], 1e-3, rtol=0.02)


def test_the_tip_amplitude_is_the_signals_times_each_joints_scale():
    stamps, x = stream(6.0, (12.0, 1e-3), joints=2)
    monitor = VibrationMonitor(SETTINGS, np.array([1.0, 3.0]))
    out = run(monitor, stamps, x)
    rows = full(out)
    np.testing.assert_allclose(out.amplitude[rows], [[1e-3, 3e-3]] * rows.sum(), rtol=0.02)
    # A payload or a new model swaps the scale without a new history.
    monitor.reconfigure(np.array([2.0, 0.5]), np.array([12.0, np.nan]))
    later = stamps + 6 * 10 ** 9
    more = run(monitor, later, x)
    assert more.stamp_ns[0] == later[0]                 # the first tick after the pause
    np.testing.assert_allclose(more.amplitude[-1], [2e-3, 5e-4], rtol=0.02)


@pytest.mark.parametrize('kind, power', [('velocity', 1), ('position', 2)])
def test_a_velocity_or_position_is_read_as_its_acceleration(kind, power):
    # beta's shape is the link acceleration: a position sine of a has (2 pi f)^2 a of it.
    f, a = 12.0, 1e-6
    stamps, x = stream(6.0, (f, a), noise=1e-12)
    monitor = VibrationMonitor(SETTINGS, np.ones(1), kind)
    assert monitor.kind == kind                     # what the feed reads the joint states by
    out = run(monitor, stamps, x)
    rows = full(out)
    np.testing.assert_allclose(out.frequency[rows, 0], f, rtol=0.002)
    np.testing.assert_allclose(out.amplitude[rows, 0], a * (2 * np.pi * f) ** power, rtol=0.02)


# ---- when it estimates ----------------------------------------------------------------------


@pytest.mark.parametrize('block', [1, 7, 256, 1000])
def test_an_estimate_follows_each_sample_whose_stamp_is_in_a_new_tick(block):
    # Ticks of 0.5 s on the stamps: the first sample starts one, so the estimates follow the
    # samples at 0.5, 1.0, ... 3.5 s, however the stream is cut, each stamped by its sample
    # and made when that sample was used (ready_ns).
    stamps, x = stream(4.0, (12.0, 1e-3))
    ready = stamps + 3_000_000
    monitor = VibrationMonitor(SETTINGS, np.ones(1))
    assert monitor.latest is None
    out = run(monitor, stamps, x, block, ready)
    expected = T0 + np.arange(1, 8) * 500_000_000
    np.testing.assert_array_equal(out.stamp_ns, expected)
    np.testing.assert_array_equal(out.now_ns, expected + 3_000_000)
    np.testing.assert_array_equal(monitor.latest.stamp_ns, expected[-1:])
    np.testing.assert_array_equal(monitor.latest.frequency, out.frequency[-1:])
    assert len(monitor.take()) == 0 and monitor.take().frequency.shape == (0, 1)
    same = run(VibrationMonitor(SETTINGS, np.ones(1)), stamps, x, 1)
    np.testing.assert_array_equal(out.frequency, same.frequency)
    np.testing.assert_array_equal(out.message, same.message)


def test_estimates_are_the_same_across_a_change_of_rate_in_one_block_or_many():
    # 200 Hz for 3 s, then 100 Hz: a new segment and plan. One block holds estimates of both.
    a_stamps, a = stream(3.0, (12.0, 1e-3))
    b_stamps, b = stream(4.0, (12.0, 1e-3), fs=100.0, seed=1)
    stamps = np.concatenate([a_stamps, b_stamps + 3 * 10 ** 9])
    x = np.concatenate([a, b])
    one = run(VibrationMonitor(SETTINGS, np.ones(1)), stamps, x, stamps.size)
    many = run(VibrationMonitor(SETTINGS, np.ones(1)), stamps, x, 10)
    assert len(one) == 13
    np.testing.assert_array_equal(one.stamp_ns, many.stamp_ns)
    np.testing.assert_array_equal(one.message, many.message)
    np.testing.assert_allclose(one.frequency, many.frequency, rtol=1e-12, equal_nan=True)
    assert np.isfinite(one.frequency[-1, 0])


def test_an_empty_block_changes_nothing():
    monitor = VibrationMonitor(SETTINGS, np.ones(2))
    monitor.add(np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros(0, dtype=bool))
    assert len(monitor.take()) == 0 and monitor.top is None


def test_a_joint_without_a_valid_sample_for_stale_timeout_is_stale_with_its_age():
    stamps, x = stream(4.0, (12.0, 1e-3), joints=3)
    x[400:, 1] = np.nan                     # joint 1 lost after 2 s
    x[:, 2] = np.nan                        # joint 2 never valid
    out = run(VibrationMonitor(SETTINGS, np.ones(3), stale_ns=500_000_000), stamps, x)
    at = (out.stamp_ns - T0) * 1e-9
    last_valid = stamps[399]
    np.testing.assert_allclose(out.age[:, 1], np.where(at >= 2.0, (out.stamp_ns - last_valid)
                                                       * 1e-9, 0.0), atol=1e-12)
    # Stale more than 0.5 s after its last sample (1.995 s): from the tick at 2.5 s.
    np.testing.assert_array_equal(out.level[:, 1] == STALE, at >= 2.5)
    assert out.message[at == 3.0, 1][0] == 'no valid data for 1.01 s'          # 1.005 s
    assert np.isinf(out.age[:, 2]).all() and set(out.level[:, 2].tolist()) == {STALE}
    assert set(out.message[:, 2].tolist()) == {'no valid data yet'}
    assert (out.level[at > 1.0, 0] != STALE).all()


def test_a_gap_shorter_than_the_stale_timeout_and_an_eighth_period_is_bridged():
    # A 25 ms gap at 200 Hz: bridged under the default stale_timeout (the bridge is an eighth
    # of 2 Hz's half period, 31 ms); a stale_timeout of 10 ms bridges nothing: a restart.
    stamps, x = stream(3.0, (12.0, 1e-3))
    keep = np.ones(stamps.size, dtype=bool)
    keep[200:204] = False
    for stale_ns, bridged, restarts in ((10 ** 9, 1, 0), (10_000_000, 0, 1)):
        monitor = VibrationMonitor(SETTINGS, np.ones(1), stale_ns=stale_ns)
        run(monitor, stamps[keep], x[keep])
        assert (monitor.signal.bridged, monitor.signal.restarts) == (bridged, restarts)
    keep[200:220] = False                               # 105 ms: longer than 31 ms, a restart
    monitor = VibrationMonitor(SETTINGS, np.ones(1))
    run(monitor, stamps[keep], x[keep])
    assert (monitor.signal.bridged, monitor.signal.restarts) == (0, 1)


# ---- what it says about the stream ---------------------------------------------------------


def test_the_rate_is_judged_against_the_band_asked_for_and_the_models_mode():
    monitor = VibrationMonitor(SETTINGS, np.ones(2))
    assert monitor.rate_note() is None and monitor.top is None
    stamps, x = stream(1.0, (12.0, 1e-3), joints=2, fs=80.0)       # 4 x 20 Hz: enough
    run(monitor, stamps, x)
    assert monitor.rate_note() is None and monitor.top == 20.0
    assert monitor.above_note(['a', 'b']) is None                  # no line above it seen
    monitor.reconfigure(np.ones(2), np.array([30.0, np.nan]))      # a mode above the band
    assert monitor.rate_note() == (
        'joint-state rate 80 Hz too low for vibration up to 30 Hz (needs 120 Hz: 4 samples per '
        'cycle; lower vibration.max_frequency or raise the rate)')
    out = run(monitor, stamps + 10 ** 9, x)
    assert out.message[-1, 0].startswith('joint-state rate too low: 80 Hz gives fewer than 4 '
                                         'samples per cycle of 30 Hz (needs 120 Hz)')
    assert out.message[-1, 1].startswith('joint-state rate too low: 80 Hz gives fewer than 4 '
                                         'samples per cycle of 20 Hz (needs 80 Hz)')
    monitor.reconfigure(np.ones(2), np.array([np.nan, np.nan]))
    assert monitor.rate_note() is None


def test_a_rate_too_low_is_warn_but_never_hides_an_error_or_a_stale_joint():
    monitor = VibrationMonitor(SETTINGS, np.ones(4))
    out = empty_estimates(4, 'no oscillation')
    out.level[:] = [OK, WARN, ERROR, STALE]
    monitor._rate_check(out)                      # no rate yet: nothing said
    assert not out.rate_too_low.any() and out.level.tolist() == [OK, WARN, ERROR, STALE]
    stamps, x = stream(1.0, (5.0, 1e-3), joints=4, fs=79.0)
    run(monitor, stamps, x)
    monitor._rate_check(out)
    assert out.rate_too_low.all() and out.level.tolist() == [WARN, WARN, ERROR, STALE]
    fast = VibrationMonitor(SETTINGS, np.ones(4))
    run(fast, *stream(1.0, (5.0, 1e-3), joints=4, fs=80.0))
    out.level[:] = [OK, WARN, ERROR, STALE]
    fast._rate_check(out)
    assert not out.rate_too_low.any() and out.level.tolist() == [OK, WARN, ERROR, STALE]


def test_the_highest_line_seen_above_the_band_is_kept_and_said():
    # Joint 1: 36 Hz for 3 s, then 25 Hz; joint 0: 31 Hz; joint 2: 50 Hz, beyond what the top
    # octave looks at (twice the band's top, 40 Hz); joint 3: 20.3 Hz, 1.5 % above the top (the
    # band's own top reaches nothing beyond it).
    monitor = VibrationMonitor(SETTINGS, np.ones(4))
    assert monitor.above_note(['a', 'b', 'c', 'd']) is None
    stamps, x = stream(6.0, joints=4)
    t = (stamps - T0) * 1e-9
    x[:, 1] += 1e-3 * np.where(t < 3.0, np.sin(2 * np.pi * 36.0 * t), np.sin(2 * np.pi * 25 * t))
    x[:, 0] += 1e-3 * np.sin(2 * np.pi * 31.0 * t)
    x[:, 2] += 1e-3 * np.sin(2 * np.pi * 50.0 * t)
    x[:, 3] += 1e-3 * np.sin(2 * np.pi * 20.3 * t)
    out = run(monitor, stamps, x)
    np.testing.assert_allclose(monitor.above_band[[0, 1, 3]], [31.0, 36.0, 20.3], rtol=0.01)
    assert np.isnan(monitor.above_band[2]) and np.isnan(out.above_band[:, 2]).all()
    np.testing.assert_allclose(out.above_band[-1, :2], [31.0, 25.0], rtol=0.01)
    assert np.isnan(out.frequency[full(out, 1.0), 3]).all()
    assert monitor.above_note(['a', 'b', 'c', 'd']) == (
        'a spectral line at 36 Hz above the vibration band (up to 20 Hz) on b: '
        'vibration.max_frequency 45 would see it')


def test_the_level_signal_is_drained_as_tip_displacement_from_when_it_is_kept():
    stamps, x = stream(2.0, (12.0, 1e-3), joints=2)
    monitor = VibrationMonitor(SETTINGS, np.array([1.0, 2.0]))
    run(monitor, stamps[:100], x[:100])
    times, values = monitor.drain_signal()              # not kept: nothing
    assert times.dtype == np.int64 and times.shape == (0,) and values.shape == (0, 2)
    run(monitor, stamps[100:110], x[100:110])           # nor after a drain
    assert monitor.drain_signal()[0].size == 0 and monitor.signal.tap is None
    monitor.keep_signal()
    run(monitor, stamps[110:300], x[110:300])
    monitor.keep_signal()                               # asked again: what is kept stays
    run(monitor, stamps[300:], x[300:])
    times, values = monitor.drain_signal()
    # At 200 Hz the grid's points are the samples themselves (no decimation).
    np.testing.assert_array_equal(times, stamps[110:])
    np.testing.assert_allclose(values, x[110:] * [1.0, 2.0], rtol=1e-12, atol=1e-18)
    assert monitor.drain_signal()[0].size == 0


@pytest.mark.parametrize('kind, shape', [('velocity', lambda t: 3.0 * t),
                                         ('position', lambda t: t ** 2)])
def test_a_velocity_or_position_is_drained_as_its_acceleration(kind, shape):
    # d/dt of 3 t is 3; d2/dt2 of t^2 is 2 (exact for central differences inside).
    stamps, _ = stream(1.0)
    t = (stamps - stamps[0]) * 1e-9
    monitor = VibrationMonitor(SETTINGS, np.array([0.5]), kind)
    monitor.keep_signal()
    run(monitor, stamps[:100], shape(t[:100])[:, None])
    times, values = monitor.drain_signal()
    np.testing.assert_array_equal(times, stamps[:100])
    np.testing.assert_allclose(values[2:-2, 0], 0.5 * (3.0 if kind == 'velocity' else 2.0),
                               rtol=1e-6)
    monitor.add(stamps[100:101], shape(t[100:101])[:, None], np.zeros(1, dtype=bool))
    times, values = monitor.drain_signal()              # one point: no derivative
    np.testing.assert_array_equal(times, stamps[100:101])
    assert values.shape == (1, 1) and np.isnan(values).all()
    monitor.add(stamps[101:103], shape(t[101:103])[:, None], np.zeros(2, dtype=bool))
    values = monitor.drain_signal()[1]                  # two: a first difference
    if kind == 'velocity':
        np.testing.assert_allclose(values[:, 0], 0.5 * 3.0, rtol=1e-6)
    else:
        assert np.isfinite(values).all()


# ---- the command ----------------------------------------------------------------------------


def test_commands_are_read_where_fresh_and_each_joint_has_two():
    settings = VibrationSettings(**{**SETTINGS.__dict__, 'command_topic': 'cmd'})
    monitor = VibrationMonitor(settings, np.ones(3), stale_ns=100_000_000)
    times = T0 + np.arange(5, dtype=np.int64) * 50_000_000
    assert VibrationMonitor(SETTINGS, np.ones(3))._command_on(times) is None
    assert np.isnan(monitor._command_on(times)).all()            # none yet
    stamps = T0 + np.array([0, 100, 200], dtype=np.int64) * 1_000_000
    values = np.array([[0.0, 1.0, 5.0], [1.0, np.nan, np.nan], [2.0, np.nan, 5.0]])
    monitor.add_commands(stamps[2:], values[2:])                  # out of order: sorted
    monitor.add_commands(stamps[:2], values[:2])
    monitor.add_commands(np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
    on = monitor._command_on(times)
    np.testing.assert_allclose(on[:, 0], [0.0, 0.5, 1.0, 1.5, 2.0])   # interpolated
    assert np.isnan(on[:, 1]).all()                                     # one command only
    np.testing.assert_array_equal(on[:, 2], [5.0] * 5)             # two commands: enough
    # The window ends 100 ms after the newest command: still fresh; 1 ns later it is not.
    later = times + 100_000_000
    assert np.isfinite(monitor._command_on(later)[:, 0]).all()
    assert np.isnan(monitor._command_on(later + 1)[:, 0]).all()
    assert monitor._command_on(times[:0]).shape == (0, 3)


def test_commands_are_merged_in_blocks_and_forgotten_beyond_the_window():
    settings = VibrationSettings(**{**SETTINGS.__dict__, 'command_topic': 'cmd'})
    monitor = VibrationMonitor(settings, np.ones(1))
    for k in range(63):
        monitor.add_commands(np.array([T0 + k * 10 ** 8]), np.array([[float(k)]]))
    assert len(monitor._commands) == 0                    # kept back until read or many
    monitor.add_commands(np.array([T0 + 63 * 10 ** 8]), np.array([[63.0]]))
    assert len(monitor._commands) == 64
    np.testing.assert_array_equal(monitor._commands.values[:, 0], np.arange(64.0))
    # A block between the kept ones (after the second, before the last) is sorted in.
    monitor.add_commands(np.array([T0 + 625 * 10 ** 7]), np.array([[99.0]]))
    np.testing.assert_allclose(monitor._command_on(np.array([T0 + 625 * 10 ** 7]))[:, 0], 99.0)
    assert np.all(np.diff(monitor._commands.times) > 0)
    # Kept: the window (5 s) and 2 s more before the newest (6.3 s): from 0.3 s on.
    monitor.add_commands(np.array([T0 + 100 * 10 ** 8]), np.array([[100.0]]))
    monitor._command_on(np.array([T0 + 100 * 10 ** 8]))
    assert monitor._commands.times[0] == T0 + 30 * 10 ** 8


# ---- the octaves ----------------------------------------------------------------------------


def test_a_bands_windows_are_right_aligned_with_their_valid_lengths():
    band = SimpleNamespace(rate=100.0)
    plan = SimpleNamespace(bands=[band])
    long_values, short_values = np.arange(8.0).reshape(4, 2), np.arange(4.0).reshape(2, 2)
    windows = [(long_values, long_values + 10, 3, long_values + 20),
               (short_values, short_values + 10, 2, short_values + 20)]
    got, x, level, lengths, command = _band_input(2, plan, 0, windows, 2)
    assert got is band
    np.testing.assert_array_equal(x, [[0, 2, 4, 6], [1, 3, 5, 7], [0, 0, 0, 2], [0, 0, 1, 3]])
    np.testing.assert_array_equal(level[2], [0, 0, 10, 12])
    np.testing.assert_array_equal(lengths, [3, 3, 2, 2])
    np.testing.assert_array_equal(command[3], [np.nan, np.nan, 21, 23])
    assert _band_input(2, plan, 0, [w[:3] + (None,) for w in windows], 2)[4] is None


def test_the_top_octave_looks_above_the_band_up_to_twice_its_top_or_what_its_rate_shows():
    plan = SimpleNamespace(top=20.0, bands=[SimpleNamespace(rate=200.0),
                                            SimpleNamespace(rate=100.0)])
    assert _above_limit(plan, 0) == 40.0 and _above_limit(plan, 1) is None
    plan.bands[0].rate = 80.0
    assert _above_limit(plan, 0) == 32.0


def _estimates(**fields):
    """Return four rows of estimates with ``fields`` set (the rest as empty_estimates)."""
    out = empty_estimates(4, 'no oscillation', 1.0)
    for name, values in fields.items():
        getattr(out, name)[:] = values
    return out


def test_the_octaves_merge_by_severity_then_tip_amplitude():
    nan = np.nan
    out = _estimates(level=[WARN, OK, OK, ERROR], frequency=[5.0, 5.0, 5.0, 5.0],
                     amplitude=[1.0, 1.0, 2.0, 1.0], observed_low=[3.0, 3.0, 3.0, 3.0],
                     above_band=[30.0, nan, 30.0, nan], duration=[1.0, 4.0, 1.0, 1.0])
    part = _estimates(level=[OK, OK, OK, WARN], frequency=[9.0, 9.0, 9.0, 9.0],
                      amplitude=[5.0, 1.5, 2.0, 9.0], observed_low=[2.0, 4.0, nan, 2.0],
                      above_band=[nan, 40.0, 41.0, nan], duration=[2.0, 2.0, 2.0, 2.0])
    _merge(out, np.arange(4), part)
    # A WARN beats a larger OK; of two OKs the larger; equal amplitudes keep the first; ERROR
    # beats WARN whatever the amplitude.
    np.testing.assert_array_equal(out.frequency, [5.0, 9.0, 5.0, 5.0])
    np.testing.assert_array_equal(out.level, [WARN, OK, OK, ERROR])
    np.testing.assert_array_equal(out.observed_low, [2.0, 3.0, 3.0, 2.0])
    np.testing.assert_array_equal(out.above_band, [30.0, 40.0, 41.0, nan])
    np.testing.assert_array_equal(out.duration, [2.0, 4.0, 2.0, 2.0])


def test_an_octave_that_observes_lifts_a_row_out_of_collecting_and_a_no_fit_is_said():
    nan = np.nan
    out = empty_estimates(5, 'collecting', 1.0)
    out.frequency[4], out.amplitude[4], out.note[4] = 5.0, nan, 0
    part = empty_estimates(5, 'no oscillation', 2.0)
    part.observed_low[:] = [3.0, nan, 3.0, 3.0, 3.0]
    part.note[2:] = NOTES.index('no fit')
    part.frequency[3], part.amplitude[3], part.note[3] = 7.0, nan, 0   # NaN weighs 0
    part.level[3] = OK
    _merge(out, np.arange(5), part)
    # Row 4 had an oscillation: an octave's no fit says nothing of it.
    assert [NOTES[k] for k in out.note] == ['no oscillation', 'collecting', 'no fit', '', '']
    np.testing.assert_array_equal(out.frequency, [nan, nan, nan, 7.0, 5.0])
    # Merged into rows 1 and 3 of a larger batch: the others untouched.
    wide = empty_estimates(4, 'collecting', 1.0)
    two = Estimates(*(f[:2] for f in _estimates(frequency=[2.5] * 4, observed_low=[2.0] * 4)))
    _merge(wide, np.array([1, 3]), two)
    np.testing.assert_array_equal(wide.frequency, [nan, 2.5, nan, 2.5])
    np.testing.assert_array_equal(wide.observed_low, [np.inf, 2.0, np.inf, 2.0])


def test_a_nan_amplitude_weighs_nothing_and_a_no_fit_is_said_beside_no_oscillation():
    nan = np.nan
    out = _estimates(frequency=[nan, 5.0, 5.0, nan], amplitude=[nan, 0.5, nan, nan],
                     observed_low=[3.0] * 4)
    part = _estimates(frequency=[6.0, 6.0, 6.0, nan], amplitude=[nan, nan, 0.5, nan],
                      observed_low=[3.0] * 4)
    part.note[3] = NOTES.index('no fit')
    _merge(out, np.arange(4), part)
    # An oscillation beats none, whatever its amplitude; a NaN amplitude does not beat 0.5; 0.5
    # beats a NaN; an octave's no fit is said where no octave found an oscillation.
    np.testing.assert_array_equal(out.frequency, [6.0, 5.0, 6.0, nan])
    assert NOTES[out.note[3]] == 'no fit'


def test_the_octaves_overlap_where_they_meet_and_not_at_the_bands_ends():
    from crb_stability.vibration.monitor import _overlap
    from crb_stability.vibration.spectrum import EDGE_OVERLAP
    three = SimpleNamespace(bands=[None] * 3)
    assert [_overlap(three, k) for k in range(3)] == [
        (EDGE_OVERLAP, 0.0), (EDGE_OVERLAP, EDGE_OVERLAP), (0.0, EDGE_OVERLAP)]
    assert _overlap(SimpleNamespace(bands=[None]), 0) == (0.0, 0.0)


def test_an_early_estimate_says_what_the_window_waits_for():
    stamps, x = stream(0.3, (12.0, 1e-3))
    out = run(VibrationMonitor(VibrationSettings(rate_hz=10.0, window=5.0, min_frequency=2.0,
                                                 max_frequency=20.0), np.ones(1)), stamps, x)
    message = out.message[0, 0]
    assert message.startswith('collecting: the window holds 0.1')             # 0.1 s in
    assert message.endswith(', 3 cycles of 20 Hz need 0.15 s')


def test_collecting_says_the_time_since_the_first_sample_and_not_a_coarse_octaves_step():
    # At 1 kHz a 0.5-20 Hz band's lowest octave is on a grid of 1000 / 128 Hz: its one
    # sample 0.1 s in was counted as 0.128 s ("the window holds 0.13 s" for 0.10).
    stamps, x = stream(0.2, (12.0, 1e-3), fs=1000.0)
    settings = VibrationSettings(rate_hz=50.0, max_frequency=20.0)
    out = run(VibrationMonitor(settings, np.ones(1)), stamps, x, block=10)
    collecting = [(m, t) for m, t in zip(out.message[:, 0], (out.stamp_ns - T0) * 1e-9)
                  if m.startswith('collecting')]
    assert len(collecting) == 7                    # 0.02-0.14 s: 3 cycles of 20 Hz in 0.15
    for message, since in collecting:
        assert message.startswith(f'collecting: the window holds {since:.2f} s,')


def test_a_joint_valid_later_reads_its_own_window_only():
    # Joint 1 has no sample for its first 3 s: at 3.5 s its window holds 0.5 s, joint 0's 3.5.
    stamps, x = stream(4.0, (12.0, 1e-3), joints=2)
    x[:600, 1] = np.nan
    out = run(VibrationMonitor(SETTINGS, np.ones(2)), stamps, x)
    at = (out.stamp_ns[-1] - T0) * 1e-9
    assert at == 3.5
    assert out.duration[-1, 0] == pytest.approx(at, abs=0.05)
    assert out.duration[-1, 1] == pytest.approx(at - 3.0, abs=0.05)


def test_the_cause_reads_each_joints_command_model_and_response():
    # 12 Hz on both joints; joint 0's command a 12 Hz sine (coherent), joint 1's constant.
    # A response that can produce it: joint 0 is the command's; joint 1 none's (mechanical
    # by its model's mode, unknown with a model 30 Hz away). One that cannot: mechanical.
    settings = VibrationSettings(**{**SETTINGS.__dict__, 'command_topic': 'cmd'})
    stamps, x = stream(8.0, (12.0, 1e-3), joints=2)
    t = (stamps - T0) * 1e-9
    command = np.stack([np.sin(2 * np.pi * 12.0 * t + 0.3), np.full(t.size, 0.5)], axis=1)
    calls = []

    def response(bound):
        def bounded(frequency, ratio, joints):
            calls.append((np.asarray(frequency), np.asarray(ratio), np.asarray(joints)))
            return np.full(np.size(frequency), bound)
        return bounded

    monitor = VibrationMonitor(settings, np.ones(2), model_frequency=np.array([12.0, 30.0]),
                               response=response(1.0))
    out = feed_with_commands(monitor, stamps, x, command)
    rows = full(out)
    assert {CAUSES[c] for c in out.cause[rows, 0]} == {'command'}
    assert {CAUSES[c] for c in out.cause[rows, 1]} == {'unknown'}
    frequency, ratio, joints = (np.concatenate(v) for v in zip(*calls))
    assert set(joints.tolist()) == {0, 1} and joints.size == frequency.size == ratio.size
    assert np.nanmax(np.abs(frequency / 12.0 - 1)) < 0.01
    monitor.reconfigure(np.ones(2), np.array([12.0, 12.0]), response(0.0))
    out = feed_with_commands(monitor, stamps + 8 * 10 ** 9, x, command)
    assert {CAUSES[c] for c in out.cause[full(out, 13.0)].ravel()} == {'mechanical'}


def feed_with_commands(monitor, stamps, x, command, block=50):
    """Feed the joint states and their commands as a node gets them; return the estimates."""
    for a in range(0, stamps.size, block):
        b = min(a + block, stamps.size)
        monitor.add_commands(stamps[a:b], command[a:b])
        monitor.add(stamps[a:b], x[a:b], np.zeros(b - a, dtype=bool))
    return monitor.take()
