"""The analysis's vibration report: vibration.csv, episodes, the summary, the spectrogram."""

import csv
import dataclasses

from conftest import vibration_assessments
from crb_stability.analyze.vibration_report import (SPECTROGRAM_BINS, SPECTROGRAM_COLUMNS,
                                                    VibrationReport)
from crb_stability.serde import ERROR, OK, STALE, WARN
from crb_stability.vibration import CAUSES, ESTIMATES, VibrationSettings
import numpy as np
import pytest

S = 10 ** 9
START = 1_700_000_000 * S
SETTINGS = VibrationSettings(rate_hz=2.0, window=8.0, min_frequency=0.5, max_frequency=20.0,
                             amplitude_warn=0.001, min_cycles=5.0)
RINGDOWN, RUNNING, TRANSIENT = (ESTIMATES.index(e) for e in ('ringdown', 'running', 'transient'))
MECHANICAL, COMMAND = CAUSES.index('mechanical'), CAUSES.index('command')


def assessments(now_s, **fields):
    """K instants (``now_s`` after START) of n joints: (K, n) fields, the rest empty."""
    return vibration_assessments(START + np.round(np.asarray(now_s) * S).astype(np.int64),
                                 **fields)


def report(tmp_path=None, names=('a', 'b'), end_s=100.0, settings=SETTINGS):
    return VibrationReport(tmp_path, names, START, START + int(end_s * S), settings)


# ---- counts, frequencies, the lowest damping ------------------------------------------------


def test_levels_are_counted_and_frequencies_kept_where_an_oscillation_is_not_stale():
    r = report()
    r.add(assessments([0.5, 1.0, 1.5], level=[[OK, STALE], [WARN, STALE], [ERROR, OK]],
                      frequency=[[5.0, 7.0], [np.nan, 8.0], [6.0, 9.0]]))
    r.add(assessments([], level=np.zeros((0, 2))))
    r.add(assessments([2.0], level=[[WARN, OK]], frequency=[[np.nan, np.nan]]))
    assert r.count == 4
    assert {level: c.tolist() for level, c in r.level_counts.items()} == {
        OK: [1, 2], WARN: [2, 0], ERROR: [1, 0], STALE: [0, 2]}
    assert r.frequencies == [[5.0, 6.0], [9.0]]


def damped(ratio, half):
    """Return the damping_ratio, damping_low and damping_high fields of ``ratio`` +/- ``half``."""
    ratio, half = np.asarray(ratio, dtype=float), np.asarray(half, dtype=float)
    return {'damping_ratio': ratio, 'damping_low': ratio - half, 'damping_high': ratio + half}


def test_the_lowest_damping_leaves_out_transients_unless_they_are_errors_and_vague_ones():
    r = report()
    r.add(assessments([0.5, 1.0, 1.5, 2.0, 2.5],
                      level=[[OK, OK], [OK, ERROR], [WARN, OK], [STALE, STALE], [OK, OK]],
                      frequency=[[5.0, 5.0]] * 5,
                      **damped([[0.03, 0.03], [-0.2, -0.1], [0.01, 0.02], [0.001, 0.001],
                                [0.004, 0.019]],
                               [[0.01, 0.01], [0.01, 0.02], [0.005, 0.01], [0.0, 0.0],
                                [0.0021, 0.0095]]),
                      estimate=[[RUNNING, RUNNING], [TRANSIENT, TRANSIENT],
                                [RINGDOWN, RUNNING], [RUNNING, RUNNING], [RUNNING, RUNNING]]))
    # 0.004 +/- 0.0021 is vague (its interval wider than itself); 0.019 +/- 0.0095 is not.
    np.testing.assert_array_equal(r.lowest_damping, [0.01, -0.1])
    np.testing.assert_array_equal(r.lowest_damping_now, START + np.array([1.5, 1.0]) * S)
    r.add(assessments([3.0], level=[[OK, OK]], frequency=[[5.0, np.nan]],
                      **damped([[0.005, -1.0]], [[0.001, 0.1]]), estimate=[[RUNNING, RUNNING]]))
    np.testing.assert_array_equal(r.lowest_damping, [0.005, -0.1])
    joints = r.joints()
    assert joints['a']['lowest_damping_ratio'] == 0.005
    assert joints['a']['lowest_damping_time'] == pytest.approx(3.0)
    assert joints['b']['lowest_damping_time'] == pytest.approx(1.0)


# ---- episodes -------------------------------------------------------------------------------


def test_an_episode_is_a_run_of_warn_or_error_with_its_highest_level_and_peak():
    r = report(names=('a',))
    level = [[OK], [WARN], [ERROR], [WARN], [OK], [WARN], [OK], [WARN], [WARN]]
    amplitude = [[0.0], [0.002], [np.nan], [0.004], [0.0], [0.009], [0.0], [0.001], [0.0015]]
    r.add(assessments(np.arange(9) * 0.5, level=level, amplitude=amplitude))
    assert r.episodes[0] == [(START + S // 2, START + 2 * S, ERROR),
                             (START + 5 * S // 2, START + 3 * S, WARN)]
    assert r.worst[0] == (START + S // 2, START + 3 * S // 2, ERROR, 0.004)
    r.close(keep=False)                 # the running episode ends with the report
    assert r.episodes[0][2] == (START + 7 * S // 2, START + 9 * S // 2, WARN)
    joints = r.joints()['a']
    assert joints['episodes'] == 3
    assert joints['warn_s'] == 2.5 and joints['error_s'] == 0.5
    assert joints['worst_episode'] == {'level': 'error', 'start_time': 0.5, 'end_time': 2.0,
                                       'peak_amplitude': 0.004}


@pytest.mark.parametrize('levels, amplitudes, worst, peak', [
    ([WARN, OK, WARN, WARN], [0.003, 0, 0.001, 0.001], 1, 0.001),       # longer beats higher
    ([WARN, WARN, OK, WARN, WARN], [0.001, 0.001, 0, 0.001, 0.003], 1, 0.003),  # same: peak
    ([WARN, WARN, OK, ERROR], [0.003, 0.003, 0, 0.001], 1, 0.001),      # error beats longer
    ([WARN, WARN, OK, WARN], [0.001, 0.001, 0, 0.003], 0, 0.001),       # longer, earlier
    ([WARN, OK, WARN], [0.002, 0, 0.002], 0, 0.002),                    # a tie: the first
    ([WARN, WARN, OK, WARN], [np.nan, 0.001, 0, 0.0005], 0, 0.001),     # no amplitude: 0
])
def test_the_worst_episode_is_the_highest_level_then_the_longest_then_the_peak(levels,
                                                                               amplitudes,
                                                                               worst, peak):
    # At 0.5 Hz: each estimate stands for 2 s.
    r = report(names=('a',), settings=dataclasses.replace(SETTINGS, rate_hz=0.5))
    r.add(assessments(np.arange(len(levels)) * 2.0, level=np.array(levels)[:, None],
                      amplitude=np.array(amplitudes, dtype=float)[:, None]))
    r.close(keep=False)
    start, end, _ = r.episodes[0][worst]
    assert r.worst[0] == (start, end - 2 * S, r.episodes[0][worst][2], peak)


def test_a_joint_without_estimates_has_an_empty_summary():
    r = report()
    r.close(keep=False)
    assert r.joints()['b'] == {'dominant_frequency': None, 'lowest_damping_ratio': None,
                               'lowest_damping_time': None, 'episodes': 0, 'warn_s': 0.0,
                               'error_s': 0.0, 'worst_episode': None}


def test_the_dominant_frequency_is_the_median_and_ringdowns_are_collected():
    r = report()
    r.add(assessments([0.5, 1.0, 1.5], level=[[OK, OK]] * 3,
                      frequency=[[5.0, 7.0], [6.0, 8.0], [9.0, np.nan]],
                      frequency_low=[[4.9, 6.9], [5.9, 7.9], [8.9, np.nan]],
                      frequency_high=[[5.1, 7.1], [6.1, 8.1], [9.1, np.nan]],
                      damping_ratio=[[0.02, 0.02]] * 3, damping_low=[[0.01, 0.01]] * 3,
                      damping_high=[[0.03, 0.03]] * 3, cycles=[[5, 5], [6, 6], [7, 7]],
                      estimate=[[RINGDOWN, RINGDOWN]] * 3))
    joints = r.joints()
    assert joints['a']['dominant_frequency'] == 6.0 and joints['b']['dominant_frequency'] == 7.5
    assert [e[0] for e in r.ringdowns.finish()[0]] == [9.0]


# ---- vibration.csv --------------------------------------------------------------------------


def test_vibration_csv_has_a_row_per_joint_and_instant_empty_where_nothing_is_supported(
        tmp_path):
    r = report(tmp_path, names=('a', 'b,c'))
    r.add(assessments([0.5, 1.25], level=[[WARN, STALE], [OK, OK]],
                      frequency=[[5.0, 6.0], [np.nan, 7.5]],
                      damping_ratio=[[0.02, 0.03], [0.1, np.nan]],
                      amplitude=[[0.0015, 0.001], [0.0, 0.0002]], cycles=[[10, 11], [3, 12]],
                      cause=[[MECHANICAL, COMMAND], [0, MECHANICAL]],
                      estimate=[[RUNNING, RINGDOWN], [0, TRANSIENT]]))
    assert not (tmp_path / 'vibration.csv').exists()        # written aside until kept
    r.close(keep=True)
    with open(tmp_path / 'vibration.csv', newline='') as f:
        rows = list(csv.reader(f))
    assert rows == [
        ['stamp', 'time', 'joint', 'level', 'frequency', 'damping_ratio', 'amplitude', 'cycles',
         'cause', 'estimate'],
        ['1700000000.495000000', '0.5', 'a', 'warn', '5.0', '0.02', '0.0015', '10.0',
         'mechanical', 'running'],
        ['1700000000.495000000', '0.5', 'b,c', 'stale', '', '', '', '', 'command', 'ringdown'],
        ['1700000001.245000000', '1.25', 'a', 'ok', '', '', '', '', 'none', ''],
        ['1700000001.245000000', '1.25', 'b,c', 'ok', '7.5', '', '0.0002', '12.0', 'mechanical',
         'transient']]
    with open(tmp_path / 'vibration.csv', 'rb') as f:
        assert f.read().count(b'\r\n') == 5


def test_a_report_not_kept_leaves_no_file_and_one_without_a_folder_writes_none(tmp_path):
    r = report(tmp_path)
    r.add(assessments([0.5], level=[[OK, OK]]))
    r.close(keep=False)
    assert list(tmp_path.iterdir()) == []
    quiet = report(None)
    quiet.add(assessments([0.5], level=[[OK, OK]]))
    quiet.close(keep=True)
    assert quiet.count == 1


# ---- the spectrogram ------------------------------------------------------------------------


def sine_signal(seconds, fs=100.0, f=(4.0, 12.0), amplitude=(0.002, 0.001)):
    t = np.arange(int(seconds * fs)) / fs
    times = START + np.round(t * S).astype(np.int64)
    return times, np.stack([a * np.sin(2 * np.pi * fk * t) for fk, a in zip(f, amplitude)],
                           axis=1)


def test_the_spectrogram_shows_each_joints_line_at_its_frequency_with_its_power():
    r = report(end_s=60.0)
    times, values = sine_signal(60.0)
    r.add_signal(times, values)
    edges_t, edges_f, power = r.spectrogram()
    np.testing.assert_allclose(edges_t, np.linspace(0, 60, SPECTROGRAM_COLUMNS + 1))
    np.testing.assert_allclose(edges_f, np.linspace(0, 20, SPECTROGRAM_BINS + 1))
    assert power.shape == (SPECTROGRAM_COLUMNS, SPECTROGRAM_BINS, 2)
    centres = (edges_f[:-1] + edges_f[1:]) / 2
    middle = power[SPECTROGRAM_COLUMNS // 2]
    for j, (f, a) in enumerate([(4.0, 0.002), (12.0, 0.001)]):
        assert abs(centres[np.argmax(middle[:, j])] - f) < 20 / SPECTROGRAM_BINS
        # A PSD [m^2/Hz]: over the band it sums to the sine's mean square, a^2 / 2 (Hann: a
        # line a few bins wide, all of it in the band).
        assert np.sum(middle[:, j]) * 20 / SPECTROGRAM_BINS == pytest.approx(a * a / 2, rel=0.1)


def test_the_spectrogram_of_white_noise_is_its_one_sided_density():
    # sigma^2 spread over 0-50 Hz: 2 sigma^2 / fs per Hz, scipy.signal.welch's level too.
    rng = np.random.default_rng(3)
    r = report(end_s=60.0)
    times, _ = sine_signal(60.0)
    r.add_signal(times, 0.001 * rng.normal(size=(times.size, 2)))
    level = np.nanmean(r.spectrogram()[2][:, 1:, :])
    assert level == pytest.approx(2 * 0.001 ** 2 / 100.0, rel=0.05)


def test_the_spectrogram_is_the_same_however_the_signal_comes():
    whole, parts = report(end_s=30.0), report(end_s=30.0)
    times, values = sine_signal(30.0)
    whole.add_signal(times, values)
    # Segments of 100 samples: 20 and 70 are not one yet (carried over).
    for a, b in [(0, 1), (1, 7), (7, 20), (20, 70), (70, 900), (900, 1500), (1500, 3000)]:
        parts.add_signal(times[a:b], values[a:b])
    np.testing.assert_allclose(parts.spectrogram()[2], whole.spectrogram()[2], rtol=1e-12,
                               equal_nan=True)


def test_the_spectrogram_is_empty_before_a_signal_and_columns_without_one_are_nan():
    r = report(end_s=100.0)
    _, edges_f, power = r.spectrogram()
    assert np.isnan(power).all() and edges_f[-1] == 20.0
    automatic = report(settings=dataclasses.replace(SETTINGS, max_frequency=0.0))
    assert automatic.spectrogram()[1][-1] == 100.0          # the automatic band's cap
    times, values = sine_signal(10.0)
    r.add_signal(times + 50 * S, values, top=40.0)
    _, edges_f, power = r.spectrogram()
    assert edges_f[-1] == 40.0                               # the band's top in force
    covered = ~np.isnan(power[:, 0, 0])
    columns = np.flatnonzero(covered)
    assert columns[0] == SPECTROGRAM_COLUMNS // 2 and columns[-1] == 359


def test_the_signals_offset_takes_it_to_the_receive_clock():
    r = report(end_s=100.0)
    times, values = sine_signal(10.0)
    r.add_signal(times, values, offset_ns=20 * S)
    covered = np.flatnonzero(~np.isnan(r.spectrogram()[2][:, 0, 0]))
    assert covered[0] == SPECTROGRAM_COLUMNS // 5


def welch_at_centres(x, fs, top):
    """Return scipy's one-sided Hann-windowed density of one segment at the figure's bins."""
    import scipy.signal
    f, p = scipy.signal.welch(x, fs, window=np.hanning(x.shape[0]), nperseg=x.shape[0],
                              noverlap=0, detrend='constant', scaling='density', axis=0)
    centres = (np.arange(SPECTROGRAM_BINS) + 0.5) * top / SPECTROGRAM_BINS
    return np.stack([np.interp(centres, f, p[:, j]) for j in range(x.shape[1])], axis=1)


def test_each_column_is_the_mean_of_scipys_density_of_the_segments_that_cover_it():
    # Window 2 s: segments of 0.5 s (50 samples at 100 Hz), half overlapping. 75 samples over
    # a 0.75 s report: column c covers [c, c + 1) x 1.25 ms; segment 1 spans 0-0.49 s
    # (columns 0-392), segment 2 0.25-0.74 s (200-592).
    settings = dataclasses.replace(SETTINGS, window=2.0, min_frequency=1.5)
    r = report(end_s=0.75, settings=settings)
    rng = np.random.default_rng(5)
    times, values = sine_signal(0.75, f=(6.0, 13.0))
    values = values + 0.0005 * rng.normal(size=values.shape) + 0.01     # an offset too
    r.add_signal(times, values)
    power = r.spectrogram()[2]
    first, second = (welch_at_centres(values[a:a + 50], 100.0, 20.0) for a in (0, 25))
    np.testing.assert_allclose(power[100], first, rtol=1e-9)
    np.testing.assert_allclose(power[300], (first + second) / 2, rtol=1e-9)
    np.testing.assert_allclose(power[592], second, rtol=1e-9)
    assert np.isnan(power[593:]).all() and not np.isnan(power[:593]).any()


def test_a_slow_signal_has_segments_of_16_samples_at_least():
    r = report(end_s=1.6)
    times = START + np.arange(16, dtype=np.int64) * S // 10             # 10 Hz
    values = np.random.default_rng(6).normal(size=(16, 2))
    r.add_signal(times[:15], values[:15])
    assert np.isnan(r.spectrogram()[2]).all()                          # 15: not yet a segment
    r.add_signal(times[15:], values[15:])
    np.testing.assert_allclose(r.spectrogram()[2][0], welch_at_centres(values, 10.0, 20.0),
                               rtol=1e-9)


def test_a_signal_outside_the_recordings_span_lands_in_its_first_or_last_column():
    for offset_s, column in [(-30.0, 0), (200.0, SPECTROGRAM_COLUMNS - 1)]:
        r = report(end_s=100.0)
        times, values = sine_signal(5.0)
        r.add_signal(times, values, offset_ns=int(offset_s * S))
        covered = np.flatnonzero(~np.isnan(r.spectrogram()[2][:, 0, 0]))
        assert covered.tolist() == [column]


def test_a_recording_of_one_instant_still_has_a_time_axis():
    r = report(end_s=0.0)
    times, values = sine_signal(2.0)
    r.add_signal(times, values)
    edges, _, power = r.spectrogram()
    assert edges[-1] == 1e-9 and not np.isnan(power[-1]).any()
