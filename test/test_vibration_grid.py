"""The uniform grid: resampling, anti-aliasing, gaps, restarts and missing joints."""

from crb_stability.params import NEVER
from crb_stability.vibration import UniformSignal, VibrationSettings
import numpy as np
import pytest
import scipy.signal

MS = 1_000_000
T0 = 1_700_000_000 * 10 ** 9
SETTINGS = VibrationSettings(rate_hz=2.0, window=10.0, min_frequency=0.5, max_frequency=20.0,
                             amplitude_warn=0.001, min_cycles=5.0)


def _append_all(signal, stamps, values, cuts):
    for a, b in zip([0] + cuts, cuts + [stamps.size]):
        signal.append(stamps[a:b], values[a:b], np.zeros(b - a, dtype=bool))


def _grid(signal):
    times, values = zip(*signal.tap)
    return np.concatenate(times), np.concatenate(values)


def test_the_grid_interpolates_a_line_exactly_through_jitter_and_lost_samples():
    rng = np.random.default_rng(4)
    steps = np.round(rng.uniform(8, 12, 400) * MS).astype(np.int64)
    stamps = T0 + np.cumsum(steps)
    keep = rng.random(stamps.size) > 0.05
    stamps = stamps[keep]
    values = np.stack([(stamps - T0) * 1e-9 * 2.0 + 1.0, -(stamps - T0) * 1e-9], axis=1)
    signal = UniformSignal(2, SETTINGS, 50 * MS)
    signal.tap = []
    _append_all(signal, stamps, values, [7, 100, 101, 250])
    assert signal.restarts == 0
    times, grid = _grid(signal)
    assert np.all(np.diff(times) == signal.dt_ns) and times[0] == stamps[0]
    expected = np.stack([(times - T0) * 1e-9 * 2.0 + 1.0, -(times - T0) * 1e-9], axis=1)
    np.testing.assert_allclose(grid, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize('cuts', [[1], [16, 17], [5, 77, 300], list(range(1, 500, 37))])
def test_the_grid_and_the_bands_are_the_same_however_the_stream_is_cut(cuts):
    rng = np.random.default_rng(5)
    stamps = T0 + np.cumsum(np.round(rng.uniform(0.8, 1.2, 600) * MS)).astype(np.int64)
    values = rng.normal(size=(600, 3))
    values[200:203, 1] = np.nan
    whole, parts = (UniformSignal(3, SETTINGS, 50 * MS) for _ in range(2))
    whole.tap, parts.tap = [], []
    _append_all(whole, stamps, values, [])
    _append_all(parts, stamps, values, cuts)
    assert whole.dt_ns == parts.dt_ns == 6 * whole.nominal_ns    # 1 kHz: 8 samples per 20 Hz
    for a, b in zip(_grid(whole), _grid(parts)):
        np.testing.assert_array_equal(a, b)
    for k in range(len(whole.plan.bands)):
        for a, b in zip(whole.pyramid.window(k, 10 ** 12), parts.pyramid.window(k, 10 ** 12)):
            np.testing.assert_array_equal(a, b)


def test_the_grid_is_scipys_butterworth_then_linear_interpolation():
    """Decimating 1 kHz by 6: the plan's anti-alias sosfilt from rest, then np.interp."""
    rng = np.random.default_rng(6)
    stamps = T0 + np.arange(3000, dtype=np.int64) * MS
    values = rng.normal(size=(3000, 2)) + np.sin(np.arange(3000) * 0.05)[:, None]
    signal = UniformSignal(2, SETTINGS, 50 * MS)
    signal.tap = []
    _append_all(signal, stamps, values, [3, 10, 11, 500, 2999])
    sos = scipy.signal.butter(6, 50.0, fs=1000.0, output='sos')     # 2.5 x the band's top
    zi = scipy.signal.sosfilt_zi(sos)[:, :, None] * values[0]
    filtered, _ = scipy.signal.sosfilt(sos, values, axis=0, zi=zi)
    times, grid = _grid(signal)
    for j in range(2):
        expected = np.interp(times.astype(float), stamps.astype(float), filtered[:, j])
        np.testing.assert_allclose(grid[:, j], expected, rtol=0, atol=1e-12)


def test_a_short_gap_is_bridged_a_long_one_or_a_change_of_rate_restarts():
    stamps = T0 + np.arange(100, dtype=np.int64) * 10 * MS
    bridged = stamps[-1] + 60 * MS + np.arange(100, dtype=np.int64) * 10 * MS   # 50 ms lost
    later = bridged[-1] + 500 * MS + np.arange(100, dtype=np.int64) * 10 * MS   # 0.5 s lost
    faster = later[-1] + np.arange(1, 101, dtype=np.int64) * 2 * MS              # 500 Hz
    signal = UniformSignal(1, SETTINGS, 100 * MS)
    for block in (stamps, bridged):
        signal.append(block, np.ones((block.size, 1)), np.zeros(block.size, dtype=bool))
    assert (signal.restarts, signal.bridged) == (0, 1)
    for block in (later, faster):
        signal.append(block, np.ones((block.size, 1)), np.zeros(block.size, dtype=bool))
    assert (signal.restarts, signal.bridged) == (2, 1)
    assert signal.nominal_ns == 2 * MS


def test_a_joint_missing_longer_than_a_bands_bridge_starts_that_bands_window_again():
    stamps = T0 + np.arange(2000, dtype=np.int64) * 10 * MS
    values = np.ones((2000, 2))
    values[500:530, 1] = np.nan                     # 0.3 s: longer than any band's bridge
    signal = UniformSignal(2, SETTINGS, 100 * MS)
    signal.append(stamps, values, np.zeros(2000, dtype=bool))
    for k in range(len(signal.plan.bands)):
        times, _, _, starts = signal.pyramid.window(k, 10 ** 12)
        assert starts[0] == 0
        assert times[starts[1]] >= stamps[530]
    assert signal.newest_valid_ns.tolist() == [stamps[-1], stamps[-1]]


# ---- values by hand at 100 Hz (no decimation: the grid points are the samples) ------------

#: Each band's longest bridged hole at 100 Hz [ms]: BRIDGE_FRACTION (1/8) of its shortest
#: period, for the bands 10-20, 5-10, 2.5-5, 1.25-2.5, 0.625-1.25 and 0.5-0.625 Hz.
BRIDGES_MS = [6.25, 12.5, 25.0, 50.0, 100.0, 200.0]
TEN_MS = 10 * MS


def streamed(n, stamps, values, cuts=(), restarts=(), max_bridge_ns=100 * MS):
    """Return a UniformSignal (its tap on) fed ``stamps`` in blocks cut at ``cuts``."""
    signal = UniformSignal(n, SETTINGS, max_bridge_ns)
    signal.tap = []
    flags = np.zeros(stamps.size, dtype=bool)
    flags[list(restarts)] = True
    cuts = sorted(cuts)
    for a, b in zip([0] + cuts, cuts + [stamps.size]):
        signal.append(stamps[a:b], values[a:b], flags[a:b])
    return signal


def regular(count, start=T0, step=TEN_MS):
    return start + np.arange(count, dtype=np.int64) * step


def valid_from(signal):
    """Return where each band's window may start, per joint: (bands, n) [ns]."""
    return np.array(signal.pyramid.valid_from)


def test_the_band_plan_at_100_hz_is_what_these_tests_assume():
    signal = streamed(1, regular(20), np.zeros((20, 1)))
    assert signal.plan.decimation == 1 and signal.plan.antialias is None
    limits = [1e3 * 0.125 / band.high for band in signal.plan.bands]
    assert limits == BRIDGES_MS


def test_a_regular_stream_cut_anywhere_gives_each_sample_once_as_a_grid_point():
    stamps = regular(300)
    values = np.stack([np.arange(300.0), -np.arange(300.0)], axis=1)
    signal = streamed(2, stamps, values, cuts=[16, 17, 40, 41, 42, 299])
    times, grid = _grid(signal)
    assert times.dtype == np.int64
    np.testing.assert_array_equal(times, stamps)
    np.testing.assert_array_equal(grid, values)
    assert signal.rate_hz == signal.input_rate_hz == 100.0
    assert np.all(valid_from(signal) == stamps[0])


def test_every_band_starts_at_rest_on_the_first_sample():
    # A line from 5: each band's high-pass from rest on 5 (scipy's sosfilt from its
    # steady state), not on the second sample.
    stamps = regular(400)
    values = 5.0 + 0.01 * np.arange(400.0)[:, None]
    signal = streamed(1, stamps, values, cuts=[16, 100])
    for k, band in enumerate(signal.plan.bands):
        if band.level:
            continue
        _, band_signal, level, _ = signal.pyramid.window(k, 10 ** 12)
        zi = scipy.signal.sosfilt_zi(band.highpass)[:, :, None] * 5.0
        expected, _ = scipy.signal.sosfilt(band.highpass, values, axis=0, zi=zi)
        np.testing.assert_allclose(band_signal, expected, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(level, values)


def test_the_rate_is_learned_from_16_samples_however_many_joints():
    signal = UniformSignal(3, SETTINGS, 100 * MS)
    signal.append(regular(15), np.zeros((15, 3)), np.zeros(15, dtype=bool))
    assert signal.nominal_ns is None and signal.rate_hz is None and signal.pyramid is None
    signal.append(regular(1, T0 + 15 * TEN_MS), np.zeros((1, 3)), np.zeros(1, dtype=bool))
    assert signal.nominal_ns == TEN_MS and signal.rate_hz == 100.0


def test_stamps_that_repeat_give_a_rate_of_one_per_nanosecond_not_a_division_by_zero():
    signal = UniformSignal(1, SETTINGS, 100 * MS)
    signal.append(np.full(16, T0, dtype=np.int64), np.zeros((16, 1)), np.zeros(16, dtype=bool))
    assert signal.nominal_ns == 1


def test_the_newest_valid_stamp_is_per_joint_and_never_for_a_joint_never_finite():
    stamps = regular(40)
    values = np.zeros((40, 3))
    values[:, 2] = np.nan
    values[30:, 1] = np.nan
    signal = streamed(3, stamps[:20], values[:20])
    assert signal.newest_valid_ns.tolist() == [stamps[19], stamps[19], NEVER]
    signal.append(stamps[20:], values[20:], np.zeros(20, dtype=bool))
    assert signal.newest_valid_ns.tolist() == [stamps[39], stamps[29], NEVER]
    finite = UniformSignal(2, SETTINGS, 100 * MS)
    finite.append(stamps, np.zeros((40, 2)), np.zeros(40, dtype=bool))
    assert finite.newest_valid_ns.tolist() == [stamps[39], stamps[39]]


# ---- gaps -----------------------------------------------------------------------------------


def test_a_bridged_gap_is_filled_at_the_nominal_rate_on_the_line_between_its_ends():
    # 60 ms between samples 49 and 50 (5 missing), then one late sample (14 ms: off rate).
    steps = np.full(100, TEN_MS)
    steps[50], steps[60] = 60 * MS, 14 * MS
    stamps = T0 + np.cumsum(steps) - steps[0]
    seconds = (stamps - T0) * 1e-9
    values = np.stack([seconds ** 2, seconds], axis=1)
    values[50, 1] = np.nan                          # joint 1's sample after the gap is lost
    signal = streamed(2, stamps, values, cuts=[30])
    assert (signal.bridged, signal.restarts) == (1, 0)
    times, grid = _grid(signal)
    # The grid keeps its 10 ms spacing from the first sample (the late one moves the samples
    # off it, not the grid).
    np.testing.assert_array_equal(times, np.arange(stamps[0], stamps[-1] + 1, TEN_MS))
    gap = (times > stamps[49]) & (times < stamps[50])
    assert gap.sum() == 5
    chord = np.interp((times[gap] - T0) * 1e-9, seconds[49:51], values[49:51, 0])  # no parabola
    np.testing.assert_allclose(grid[gap, 0], chord, rtol=0, atol=1e-12)
    on_samples = np.isin(times, stamps[:60])
    np.testing.assert_array_equal(grid[on_samples, 0], values[:60, 0])
    np.testing.assert_array_equal(grid[gap | (times == stamps[50]), 1], seconds[49])   # held
    # The gap is a hole of 60 ms for both joints, and joint 1's of 70 ms ends at its next
    # sample: the bands whose bridge is shorter start again after them.
    shorter = np.array(BRIDGES_MS) < 60
    expected = np.stack([np.where(shorter, stamps[50], stamps[0]),
                         np.where(shorter, stamps[51], stamps[0])], axis=1)
    np.testing.assert_array_equal(valid_from(signal), expected)


def test_a_decimated_grid_filters_the_bridged_samples_at_the_nominal_rate():
    """1 kHz with 10 ms lost: the filter runs over 9 samples made up on the chord."""
    rng = np.random.default_rng(7)
    stamps = regular(3000, step=MS)
    values = rng.normal(size=(3000, 1)) + np.sin(np.arange(3000) * 0.05)[:, None]
    kept = np.ones(3000, dtype=bool)
    kept[1000:1009] = False
    signal = streamed(1, stamps[kept], values[kept], cuts=[500, 1000], max_bridge_ns=50 * MS)
    assert (signal.bridged, signal.restarts) == (1, 0)
    filled = values.copy()
    filled[1000:1009, 0] = np.interp(np.arange(1000, 1009), [999, 1009], values[[999, 1009], 0])
    sos = scipy.signal.butter(6, 50.0, fs=1000.0, output='sos')
    zi = scipy.signal.sosfilt_zi(sos)[:, :, None] * values[0]
    filtered, _ = scipy.signal.sosfilt(sos, filled, axis=0, zi=zi)
    times, grid = _grid(signal)
    np.testing.assert_array_equal(times, stamps[::6])
    np.testing.assert_allclose(grid, filtered[::6], rtol=0, atol=1e-12)


def test_a_bridge_counts_each_gap_and_a_joint_missing_before_it_as_one_hole_with_it():
    # Joint 1 has no finite sample from 10 ms after sample 29 to the gap's end (110 ms in
    # all): the samples the bridge makes up are not its own.
    steps = np.full(120, TEN_MS)
    steps[35] = steps[80] = 60 * MS
    stamps = T0 + np.cumsum(steps) - steps[0]
    values = np.zeros((120, 2))
    values[30:35, 1] = np.nan
    signal = streamed(2, stamps, values, cuts=[20, 35])
    assert (signal.bridged, signal.restarts) == (2, 0)
    first = np.where(np.array(BRIDGES_MS) < 60, stamps[80], stamps[0])
    second = np.where(np.array(BRIDGES_MS) < 110, stamps[35], stamps[0])
    np.testing.assert_array_equal(valid_from(signal), np.stack([first, np.maximum(first, second)],
                                                               axis=1))


@pytest.mark.parametrize('gap_ms, bridged, restarts',
                         [(40, 0, 0), (41, 1, 0), (100, 1, 0), (101, 0, 1)])
def test_a_gap_is_a_step_beyond_4_intervals_bridged_up_to_max_bridge(gap_ms, bridged, restarts):
    steps = np.full(60, TEN_MS)
    steps[40] = gap_ms * MS
    stamps = T0 + np.cumsum(steps) - steps[0]
    signal = streamed(1, stamps, np.zeros((60, 1)))
    assert (signal.bridged, signal.restarts) == (bridged, restarts)


# ---- changes of rate and stamp jumps --------------------------------------------------------


@pytest.mark.parametrize('late, cuts, restarts', [
    (15, [], 0), (16, [], 1),
    (15, [30], 0), (16, [30], 1),                   # the run carried over a block's end
    (15, [20], 0), (16, [20], 1),                   # a block of on-rate samples before it
])
def test_16_off_rate_intervals_in_a_row_restart_15_do_not(late, cuts, restarts):
    steps = np.full(80, TEN_MS)
    steps[20:20 + late] = 14 * MS                   # 1.4 x nominal: off rate
    stamps = T0 + np.cumsum(steps) - steps[0]
    signal = streamed(1, stamps, np.zeros((80, 1)), cuts=cuts)
    assert signal.restarts == restarts


def test_an_on_rate_interval_at_a_blocks_start_ends_the_run_before_it():
    steps = np.full(80, TEN_MS)
    steps[20:30] = steps[31:46] = 14 * MS           # 10 off, 1 on (the block's first), 15 off
    stamps = T0 + np.cumsum(steps) - steps[0]
    assert streamed(1, stamps, np.zeros((80, 1)), cuts=[31]).restarts == 0


@pytest.mark.parametrize('step_ns, restarts', [(13_300_000, 0), (13_300_001, 1)])
def test_an_interval_up_to_1_33_times_nominal_is_on_rate(step_ns, restarts):
    steps = np.full(80, TEN_MS)
    steps[20:36] = step_ns
    stamps = T0 + np.cumsum(steps) - steps[0]
    assert streamed(1, stamps, np.zeros((80, 1))).restarts == restarts


@pytest.mark.parametrize('step_ns, restarts', [(10_000_000, 0), (9_999_999, 1)])
def test_an_interval_down_to_nominal_over_1_33_is_on_rate(step_ns, restarts):
    steps = np.full(80, 13_300_000)
    steps[20:36] = step_ns
    stamps = T0 + np.cumsum(steps) - steps[0]
    assert streamed(1, stamps, np.zeros((80, 1))).restarts == restarts


def test_a_flagged_stamp_jump_starts_a_new_segment_where_it_is_in_a_block():
    stamps = np.concatenate([regular(30), regular(50, T0 + 10 ** 12, 2 * MS)])
    values = np.zeros((80, 1))
    signal = streamed(1, stamps, values, cuts=[20], restarts=[21, 30])
    assert signal.restarts == 2
    assert signal.nominal_ns == 2 * MS and signal.pyramid is not None
    assert np.all(valid_from(signal) == stamps[30])
    times, _ = _grid(signal)
    assert signal.dt_ns == 6 * MS                   # 500 Hz decimated by 3
    np.testing.assert_array_equal(times[times >= stamps[30]], stamps[30::3])


def test_a_flag_before_anything_is_no_restart_and_one_while_learning_the_rate_is():
    stamps = regular(60)
    values = np.zeros((60, 1))
    assert streamed(1, stamps, values, restarts=[0]).restarts == 0
    signal = streamed(1, stamps, values, cuts=[5], restarts=[5])
    assert signal.restarts == 1
    assert np.all(valid_from(signal) == stamps[5])


# ---- joints missing -------------------------------------------------------------------------


def test_joints_valid_from_their_first_finite_sample_before_and_after_the_bands_exist():
    stamps = regular(60)
    values = np.ones((60, 4))
    values[:5, 1] = np.nan                          # before the pyramid exists
    values[:30, 2] = np.nan                         # after (the first 16 made it)
    values[:, 3] = np.nan                           # never
    signal = streamed(4, stamps, values, cuts=[16, 40])
    expected = [stamps[0], stamps[5], stamps[30], np.iinfo(np.int64).max]
    assert np.all(valid_from(signal) == np.array(expected))
    times, grid = _grid(signal)
    np.testing.assert_array_equal(grid[:5, 1], 0.0)         # 0 before the first
    np.testing.assert_array_equal(grid[:30, 2], 0.0)
    np.testing.assert_array_equal(grid[5:, 1], 1.0)


@pytest.mark.parametrize('cuts', [[], [50], [105], [105, 112], [103, 104]])
def test_a_joint_missing_holds_its_value_and_is_a_hole_of_its_own_length(cuts):
    # Joint 0 missing 5 samples (back 60 ms after its last), joint 1 12 (130 ms), joint 2
    # 3 (40 ms: no hole), joint 3 never.
    stamps = regular(200)
    values = np.arange(200.0)[:, None] + np.array([0.0, 1000.0, 2000.0, 3000.0])
    for joint, missing in enumerate([5, 12, 3]):
        values[100:100 + missing, joint] = np.nan
    signal = streamed(4, stamps, values, cuts=cuts)
    limits = np.array(BRIDGES_MS)
    expected = np.stack([np.where(limits < 60, stamps[105], stamps[0]),
                         np.where(limits < 130, stamps[112], stamps[0]),
                         np.full(6, stamps[0])], axis=1)
    np.testing.assert_array_equal(valid_from(signal)[:, :3], expected)
    _, grid = _grid(signal)
    held = values.copy()
    for joint, missing in enumerate([5, 12, 3]):
        held[100:100 + missing, joint] = values[99, joint]
    np.testing.assert_array_equal(grid[:, :3], held[:, :3])


@pytest.mark.parametrize('cuts', [[], [103]])
def test_a_joint_back_after_4_intervals_is_no_hole_after_5_it_is(cuts):
    # Both back at sample 103, the first block of all-finite samples when cut there.
    stamps = regular(200)
    values = np.zeros((200, 2))
    values[100:103, 0] = values[99:103, 1] = np.nan             # 40 ms and 50 ms
    signal = streamed(2, stamps, values, cuts=cuts)
    expected = np.where(np.array(BRIDGES_MS) < 50, stamps[103], stamps[0])
    np.testing.assert_array_equal(valid_from(signal), np.stack([np.full(6, stamps[0]),
                                                                expected], axis=1))
