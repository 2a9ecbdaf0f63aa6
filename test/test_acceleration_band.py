"""The acceleration's true band (issue 29, item 10) and the fits withheld after a (re)start."""

import math

from crb_stability.monitor import acceleration_band_note, estimation, SampleHistory, true_up_to_hz
from crb_stability.monitor.assessments import round_down
from crb_stability.monitor.estimator import AccelerationEstimator
import numpy as np
import pytest

MS = 1_000_000


@pytest.fixture(autouse=True)
def computed_afresh():
    """Compute each band in the test itself, not in an earlier one (true_up_to_hz keeps them)."""
    estimation._TRUE_BANDS.clear()


def _polyfit_gain(window_s, polyorder, derivative_order, f, samples=256):
    """Return the complex gain of numpy.polyfit's derivative at the newest sample, at f Hz."""
    t = np.linspace(-window_s, 0.0, samples)
    w = 2 * np.pi * f
    got = []
    for part in (np.cos(w * t), np.sin(w * t)):      # e^{iwt}: its real and imaginary parts
        coefficients = np.polyfit(t, part, polyorder)
        got.append(np.polyder(np.poly1d(coefficients), derivative_order)(0.0))
    return complex(got[0], got[1]) / (1j * w) ** derivative_order


def _true(gain):
    return abs(abs(gain) - 1.0) <= 0.05 and abs(math.degrees(np.angle(gain))) <= 10.0


@pytest.mark.parametrize('window_s, polyorder, derivative_order',
                         [(0.1, 2, 1), (0.1, 3, 2), (0.05, 4, 1), (0.05, 5, 2), (0.2, 1, 1)])
def test_the_band_ends_where_numpy_polyfit_stops_being_true(window_s, polyorder,
                                                            derivative_order):
    top = true_up_to_hz(window_s, polyorder, derivative_order)
    for fraction in (0.1, 0.5, 0.9, 0.999):
        assert _true(_polyfit_gain(window_s, polyorder, derivative_order, fraction * top))
    # The next step of the search (0.001 / window) is no longer true.
    assert not _true(_polyfit_gain(window_s, polyorder, derivative_order,
                                   top + 0.0015 / window_s))


def test_the_band_scales_as_one_over_the_window():
    assert true_up_to_hz(0.05, 2, 1) == pytest.approx(2 * true_up_to_hz(0.1, 2, 1))
    # The default (0.1 s, velocity fit of degree 2) is true to about 1.15 Hz: above the
    # packaged arm's modes (0.26-0.43 Hz), below the stiff example's 10 Hz.
    assert 1.1 <= true_up_to_hz(0.1, 2, 1) <= 1.2


def _windows(note):
    """Return the windows a note advises [s], in its order."""
    return [float(part.split(' s')[0]) for part in note.split('at most ')[1:]]


def test_the_note_names_the_modes_above_the_band_and_the_windows_that_hold_them():
    names = ['joint_1', 'joint_2', 'joint_3']
    note = acceleration_band_note(names, [10.1, 0.3, 12.5], 0.1, 2, True)
    assert note == ('the acceleration is true (gain within 5 %, phase within 10 deg) up to 1.15 '
                    "Hz, below the model's mode of joint_1 10.1 Hz, joint_3 12.5 Hz: set "
                    'estimation_window to at most 0.0092 s (or estimation_polyorder 4 and at '
                    'most 0.048 s: less noise) (doc/model.md)')
    # Each advised fit is true at the highest mode (numpy.polyfit's response).
    degree2, degree4 = _windows(note)
    assert _true(_polyfit_gain(degree2, 2, 1, 12.5)) and _true(_polyfit_gain(degree4, 4, 1, 12.5))
    assert not _true(_polyfit_gain(degree2 * 1.1, 2, 1, 12.5))     # and not much longer
    assert acceleration_band_note(names, [1.0, 0.3, 1.1], 0.1, 2, True) is None
    assert acceleration_band_note(names, [1.0, 0.3, 1.15], 0.1, 2, True) is None   # the edge


def test_the_note_of_a_position_only_stream_is_that_of_the_position_fit():
    # The position fit (degree 5 here, second derivative) is true to 11.3 Hz over 0.05 s, the
    # velocity fit (degree 4) to 12.2 Hz: a 12 Hz mode is inside one band, not the other.
    assert acceleration_band_note(['j'], [12.0], 0.05, 4, True) is None
    note = acceleration_band_note(['j'], [12.0], 0.05, 4, False)
    assert 'up to 11.3 Hz' in note and 'estimation_polyorder' not in note
    assert _windows(note) == [0.047]
    assert _true(_polyfit_gain(0.047, 5, 2, 12.0))


def test_a_rate_too_slow_for_the_short_window_advises_the_highest_degree_or_says_so():
    # Degree 2 at 10 Hz: at most 0.0115 s -> 0.011 s; 4 samples need 3.5 intervals.
    # Degree 4: 0.61 / 10 = 0.061 s; 6 samples need 5.5 intervals.
    def note(interval_s):
        return acceleration_band_note(['j'], [10.0], 0.1, 2, True, interval_s)
    assert _windows(note(0.011 / 3.5)) == [0.011, 0.061]        # both hold their samples
    assert note(0.0111 / 3.5).endswith(
        ': set estimation_polyorder 4 and estimation_window to at most 0.061 s (at degree 2 the '
        "window would be too short to hold the fit's samples at the observed rate) "
        '(doc/model.md)')
    assert _windows(note(0.061 / 5.5)) == [0.061]
    assert note(0.0611 / 5.5).endswith(
        ": even estimation_polyorder 4 needs a window too short to hold the fit's samples at "
        'the observed rate: the joint states are too slow to show the acceleration at that '
        'mode (doc/model.md)')


def test_a_window_is_cut_short_only_by_its_segment_start_and_not_by_capacity_or_time():
    history = SampleHistory(1, ('v',), window_ns=100 * MS, capacity=8)
    stamps = np.arange(20, dtype=np.int64) * 10 * MS
    restart = np.zeros(20, dtype=bool)
    restart[12] = True
    history.append(stamps + np.where(np.arange(20) >= 12, 1000 * MS, 0), {'v': np.zeros((20, 1))},
                   restart)
    ends = np.arange(20)
    short = history.cut_short(history.windows(ends), ends, 60 * MS)
    # Spans 0, 10, ... 50 ms from each segment's start are short; 60 ms is not; from index 7
    # on the window holds its capacity of 8 samples (a span of 70 ms).
    np.testing.assert_array_equal(short, [True] * 6 + [False] * 6 + [True] * 6 + [False] * 2)
    wide = SampleHistory(1, ('v',), window_ns=30 * MS, capacity=256)
    wide.append(stamps, {'v': np.zeros((20, 1))}, np.zeros(20, dtype=bool))
    # A 30 ms window starts after the segment's start from index 4 on: never cut short.
    np.testing.assert_array_equal(wide.cut_short(wide.windows(ends), ends, 60 * MS),
                                  [True] * 4 + [False] * 16)
    few = SampleHistory(1, ('v',), window_ns=100 * MS, capacity=4)
    few.append(stamps, {'v': np.zeros((20, 1))}, np.zeros(20, dtype=bool))
    np.testing.assert_array_equal(few.cut_short(few.windows(ends), ends, 60 * MS),
                                  [True] * 3 + [False] * 17)


@pytest.mark.parametrize('has_velocity', [False, True])
def test_the_first_estimates_after_a_restart_are_no_worse_than_three_times_steady_state(
        has_velocity):
    # A still arm at 1 kHz, encoder noise 1e-5 rad (positions) or 1e-3 rad/s (velocities):
    # 1 s, a restart (a 1 s gap), 1 s more. The true acceleration is 0.
    rng = np.random.default_rng(7)
    k = 1000
    stamps = np.concatenate([np.arange(k), np.arange(k) + 2000]).astype(np.int64) * MS
    position = rng.normal(0.0, 1e-5, (2 * k, 2))
    velocity = (rng.normal(0.0, 1e-3, (2 * k, 2)) if has_velocity
                else np.full((2 * k, 2), np.nan))
    restart = np.zeros(2 * k, dtype=bool)
    restart[k] = True
    estimator = AccelerationEstimator(2, 100 * MS, 2)
    first = estimator.append(stamps, velocity, position, restart)
    alpha, estimated_at = estimator.at(first + np.arange(2 * k), stamps)
    fresh = estimated_at == stamps[:, None]               # made from this sample's window
    steady = np.abs(alpha[300:k][fresh[300:k]])
    after = np.abs(alpha[k:k + 200][fresh[k:k + 200]])
    assert after.size >= 2 * 100                          # estimates within 0.2 s
    assert np.percentile(after, 99) <= 3 * np.percentile(steady, 99)
    # Withheld until the segment spans 2/3 of the window: the 67th sample after each start.
    assert not fresh[:67].any() and fresh[67:k].all()
    assert not fresh[k:k + 67].any() and fresh[k + 67:].all()
    # Meanwhile the last estimate before the restart is held, with its own arrival.
    np.testing.assert_array_equal(alpha[k:k + 67], np.repeat(alpha[k - 1:k], 67, axis=0))
    assert (estimated_at[k:k + 67] == stamps[k - 1]).all()


@pytest.mark.parametrize('value, down', [(0.0115, 0.011), (0.0092, 0.0092), (12.99, 12.0),
                                         (1.0, 1.0), (0.0999999, 0.099), (250.0, 250.0),
                                         # float error below 1e-9 of a digit is not a digit
                                         (0.0119999999996, 0.012)])
def test_round_down_keeps_two_significant_digits(value, down):
    assert round_down(value) == down


def test_a_joint_without_velocity_takes_the_position_fit_and_the_others_keep_theirs():
    # As JSB publishes a joint without a velocity interface: NaN velocity on joint 1 only.
    # Link 0: velocity 2 t (alpha 2) and a position that says otherwise (alpha 0): the velocity
    # fit is used. Link 1: position 1.5 t^2 (alpha 3).
    t = np.arange(200) * 1e-3
    stamps = (t * 1e9).astype(np.int64)
    velocity = np.stack([2 * t, np.full(t.size, np.nan)], axis=1)
    position = np.stack([np.zeros(t.size), 1.5 * t ** 2], axis=1)
    estimator = AccelerationEstimator(2, 100 * MS, 2)
    first = estimator.append(stamps, velocity, position, np.zeros(t.size, dtype=bool))
    alpha, _ = estimator.at(first + np.arange(150, 200), stamps[150:])
    np.testing.assert_allclose(alpha, np.tile([2.0, 3.0], (50, 1)), rtol=1e-6)


def test_the_sample_interval_is_unknown_until_the_rate_is_seen():
    estimator = AccelerationEstimator(1, 100 * MS, 2)
    assert estimator.sample_interval_s == 0.0          # not known: no advice rests on it
    stamps = np.arange(20, dtype=np.int64) * 2 * MS
    estimator.append(stamps, np.zeros((20, 1)), np.zeros((20, 1)), np.zeros(20, dtype=bool))
    estimator.update_advice(True)
    assert estimator.sample_interval_s == pytest.approx(0.002, rel=1e-12)
