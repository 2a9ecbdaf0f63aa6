"""
The decimation pyramid (vibration.pyramid) and its rows (vibration.history).

The pyramid is checked against scipy run over the whole record at once (sosfilt from rest on
the first sample, every other sample kept), against itself fed in any cut, and for its holes
and windows against stamps built by hand.
"""

from crb_stability.vibration import pyramid as pyramid_module
from crb_stability.vibration.bands import BandPlan
from crb_stability.vibration.history import TimedRows
from crb_stability.vibration.pyramid import Pyramid
from crb_stability.vibration.settings import BRIDGE_FRACTION, VibrationSettings
import numpy as np
import pytest
import scipy.signal

RATE = 100.0
#: Four octaves, 20 down to 1.25 Hz, read from levels 0, 0, 1 and 2 of a 100 Hz grid.
PLAN = BandPlan(VibrationSettings(max_frequency=20.0, min_frequency=1.25, window=10.0), RATE)
STEP_NS = int(1e9 / RATE)
pytestmark = pytest.mark.filterwarnings('error')


def record(seconds=30.0, joints=2, seed=0):
    """Return level-0 times [ns] and a random walk plus sines on ``joints`` columns."""
    rng = np.random.default_rng(seed)
    m = int(seconds * RATE)
    times = 1_000_000_000 + STEP_NS * np.arange(m, dtype=np.int64)
    t = np.arange(m) / RATE
    values = (np.cumsum(rng.normal(size=(m, joints)), axis=0) * 1e-3
              + np.sin(2 * np.pi * np.outer(t, 3.0 + np.arange(joints))))
    return times, values


def fed(times, values, cuts=()):
    """Return a pyramid fed these points in blocks cut at ``cuts`` (indices)."""
    built = Pyramid(PLAN, values[0], int(times[0]))
    edges = [0, *cuts, times.size]
    for a, b in zip(edges[:-1], edges[1:]):
        built.append(times[a:b], values[a:b])
    return built


def at_rest(sos, x):
    """Return scipy's sosfilt of ``x`` (m, n) from rest on its first row."""
    zi = scipy.signal.sosfilt_zi(sos)[:, :, None] * x[0][None, None, :]
    return scipy.signal.sosfilt(sos, x, axis=0, zi=zi)[0]


def test_the_plan_is_four_octaves_on_three_levels():
    assert [(b.low, b.high, b.level) for b in PLAN.bands] == [
        (10.0, 20.0, 0), (5.0, 10.0, 0), (2.5, 5.0, 1), (1.25, 2.5, 2)]
    assert PLAN.levels == 3


def test_each_band_is_its_level_low_passed_halved_and_high_passed_as_scipy_reads_it():
    times, values = record(seconds=12.0)
    built = fed(times, values)
    level_times, level = [times], [values]
    for _ in range(1, PLAN.levels):
        level.append(at_rest(PLAN.lowpass, level[-1])[::2])
        level_times.append(level_times[-1][::2])
    for k, band in enumerate(PLAN.bands):
        kept = len(built.levels[k])                 # its running window and a margin
        assert kept >= 0.5 * level[band.level].shape[0]
        assert np.array_equal(built.levels[k].times, level_times[band.level][-kept:])
        assert built.levels[k].values == pytest.approx(level[band.level][-kept:], abs=1e-12)
        highpassed = at_rest(band.highpass, level[band.level])[-kept:]
        assert built.signals[k].values == pytest.approx(highpassed, abs=1e-12)


@pytest.mark.parametrize('cuts', [(1,), (3, 4, 5, 6, 7, 8), (101, 202, 505),
                                  tuple(range(7, 1200, 7))])
def test_the_same_samples_come_out_however_the_stream_is_cut(cuts):
    times, values = record(seconds=12.0)
    whole, cut = fed(times, values), fed(times, values, cuts)
    for k in range(len(PLAN.bands)):
        assert np.array_equal(cut.signals[k].times, whole.signals[k].times)
        assert cut.signals[k].values == pytest.approx(whole.signals[k].values, abs=1e-12)
        assert cut.levels[k].values == pytest.approx(whole.levels[k].values, abs=1e-12)


def test_an_empty_block_changes_nothing():
    times, values = record(seconds=3.0)
    built = fed(times, values)
    before = [rows.values.copy() for rows in built.signals]
    built.append(times[:0], values[:0])
    assert all(np.array_equal(b, rows.values) for b, rows in zip(before, built.signals))


def test_a_constant_signal_gives_no_step_in_any_band():
    times = 1_000_000_000 + STEP_NS * np.arange(600, dtype=np.int64)
    values = np.tile([0.7, -2.0], (600, 1))
    built = fed(times, values)
    for k in range(len(PLAN.bands)):
        assert np.abs(built.signals[k].values).max() < 1e-12
        assert built.levels[k].values == pytest.approx(values[:len(built.levels[k])])


def test_each_band_keeps_its_running_window_and_a_margin():
    times, values = record(seconds=60.0)
    built = fed(times, values, cuts=range(500, 6000, 500))
    for k, band in enumerate(PLAN.bands):
        kept = built.signals[k].times
        keep_ns = int((band.run_s + pyramid_module.KEEP_MARGIN_S) * 1e9)
        assert kept[0] >= kept[-1] - keep_ns
        assert kept[0] - kept[-1] + keep_ns < 2 ** band.level * STEP_NS   # nothing more went
        assert np.array_equal(built.levels[k].times, kept)


def test_rows_older_than_the_window_and_margin_are_forgotten_to_the_nanosecond():
    band = PLAN.bands[0]                                        # level 0
    keep_ns = int((band.run_s + pyramid_module.KEEP_MARGIN_S) * 1e9)
    times, values = record(seconds=20.0)
    last = int(times[-1])
    # One row 5 ns older than the limit, one at it.
    times = times.copy()
    old = int(np.searchsorted(times, last - keep_ns))
    assert times[old] == last - keep_ns
    times[old - 1] = last - keep_ns - 5
    built = fed(times, values)
    assert int(built.signals[0].times[0]) == last - keep_ns


def test_a_hole_longer_than_the_bridge_fraction_of_a_bands_period_restarts_it():
    times, values = record(seconds=3.0)
    built = fed(times, values)
    end = int(times[-1])
    # A band's shortest period is 1 / high: 50, 100, 200, 400 ms; the bridge an eighth.
    duration = int(round(BRIDGE_FRACTION / 10.0 * 1e9))     # 12.5 ms: the 10 Hz band's limit
    built.hole(end, duration, np.array([True, False]))
    starts = [int(v[0]) for v in built.valid_from]
    assert starts[0] == end                        # 20 Hz: 12.5 ms > 6.25 ms
    assert starts[1:] == [int(times[0])] * 3       # 10 Hz: exactly at its limit, bridged
    assert all(int(v[1]) == int(times[0]) for v in built.valid_from)   # the other joint
    built.hole(end, duration + 1, np.array([True, False]))
    assert [int(v[0]) for v in built.valid_from][:2] == [end, end]
    built.hole(end - 10, 10 ** 9, np.array([True, False]))   # never back in time
    assert [int(v[0]) for v in built.valid_from] == [end] * 2 + [end - 10] * 2


def test_joints_valid_from_now_on_are_valid_from_that_stamp_in_every_band():
    times, values = record(seconds=3.0)
    built = fed(times, values)
    built.hole(int(times[-1]), 10 ** 9, np.array([True, True]))
    built.valid_from_now_on(int(times[100]), np.array([False, True]))
    assert all(v.tolist() == [int(times[-1]), int(times[100])] for v in built.valid_from)


def test_a_window_is_the_bands_last_span_and_each_joints_first_valid_sample():
    times, values = record(seconds=8.0)
    built = fed(times, values)
    built.valid_from_now_on(int(times[-300]), np.array([False, True]))
    got_times, signal, level, starts = built.window(1, 200 * STEP_NS)   # level 0
    assert np.array_equal(got_times, times[-201:])      # the sample 2 s before the newest too
    assert np.array_equal(signal, built.signals[1].values[-201:])
    assert np.array_equal(level, built.levels[1].values[-201:])
    assert starts.tolist() == [0, 0]
    built.valid_from_now_on(int(times[-150]), np.array([False, True]))
    assert built.window(1, 200 * STEP_NS)[3].tolist() == [0, 51]


def test_the_window_of_a_band_with_no_samples_yet_is_empty():
    built = Pyramid(PLAN, np.zeros(3), 0)
    got_times, signal, level, starts = built.window(3, 10 ** 9)
    assert got_times.size == 0 and signal.shape == (0, 3) and level.shape == (0, 3)
    assert starts.tolist() == [0, 0, 0] and starts.dtype == np.intp


# ---- the rows ----------------------------------------------------------------------------


def test_rows_come_back_in_the_order_appended_across_growth():
    rows = TimedRows(2)
    for a in range(0, 900, 3):
        values = np.arange(2 * a, 2 * a + 6, dtype=float).reshape(3, 2)
        rows.append(np.arange(a, a + 3, dtype=np.int64), values)
    assert len(rows) == 900
    assert rows.times.tolist() == list(range(900))
    assert rows.values.ravel().tolist() == list(map(float, range(1800)))


def test_times_are_kept_to_the_nanosecond_of_a_real_stamp():
    # 1.8e18 ns (2027) is beyond a float's 53 bits: int64 throughout, even when empty.
    assert TimedRows(1).times.dtype == np.int64
    stamps = 1_800_000_000_000_000_001 + np.arange(3, dtype=np.int64)
    rows = TimedRows(1)
    rows.append(stamps, np.zeros((3, 1)))
    assert rows.times.dtype == np.int64 and rows.times.tolist() == stamps.tolist()
    rows.replace(stamps[1:], np.zeros((2, 1)))
    assert rows.times.tolist() == stamps[1:].tolist()


def test_rows_are_forgotten_before_a_time_and_not_at_it():
    rows = TimedRows(1)
    rows.append(np.array([10, 20, 20, 30]), np.array([[1.0], [2.0], [3.0], [4.0]]))
    rows.forget_before(20)
    assert rows.times.tolist() == [20, 20, 30] and len(rows) == 3
    rows.forget_before(31)
    assert len(rows) == 0 and rows.values.shape == (0, 1)


def test_a_view_taken_earlier_stays_valid_while_rows_come_and_go():
    rows = TimedRows(1)
    rows.append(np.array([1, 2, 3]), np.array([[1.0], [2.0], [3.0]]))
    view = rows.values
    rows.forget_before(3)
    rows.append(np.arange(4, 400), np.arange(4.0, 400.0)[:, None])    # grows: a new storage
    assert view.ravel().tolist() == [1.0, 2.0, 3.0]
    assert rows.times[0] == 3 and rows.values[-1, 0] == 399.0


def test_the_storage_stays_within_twice_the_rows_kept():
    # One row at a time at 1 kHz, 10 s kept: the storage is copied only when full.
    rows = TimedRows(1)
    largest = 0
    for t in range(50_000):
        rows.append(np.array([t]), np.array([[0.0]]))
        rows.forget_before(t - 10_000)
        largest = max(largest, rows._times.size)
    assert len(rows) == 10_001
    assert largest <= 2 * (10_001 + 1)
    assert rows._values.shape == (rows._times.size, 1)


def test_rows_replaced_are_exactly_the_new_ones():
    rows = TimedRows(2)
    rows.append(np.arange(5), np.ones((5, 2)))
    rows.replace(np.array([7, 8]), np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert rows.times.tolist() == [7, 8] and rows.values.tolist() == [[1.0, 2.0], [3.0, 4.0]]
    rows.append(np.array([9]), np.array([[5.0, 6.0]]))
    assert rows.times.tolist() == [7, 8, 9]
