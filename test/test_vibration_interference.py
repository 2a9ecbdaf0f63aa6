"""
The other lines in a band's rows (vibration.interference): removed where sustained, kept else.

Against sums of sines whose parts are known: what is left must be the band's own line, to
the noise, and what is not another sustained line must be left as it was.
"""

from crb_stability.vibration.interference import without_lines
import numpy as np
import pytest

FS = 200.0
T = np.arange(1000) / FS                                # 5 s


def sine(f, amplitude=1e-3, phase=0.4):
    return amplitude * np.sin(2 * np.pi * f * T + phase)


def test_another_sustained_line_is_removed_and_the_bands_own_stays():
    rng = np.random.default_rng(0)
    own = sine(12.0)
    rows = np.stack([own + sine(7.0, phase=1.3), own + sine(36.0, 3e-3), own + sine(2.3)])
    rows += 1e-6 * rng.normal(size=rows.shape)
    left = without_lines(rows, np.full(3, T.size), 1 / FS, np.full(3, 12.0),
                         np.array([[7.0, np.nan], [np.nan, 36.0], [2.3, np.nan]]))
    for row in left:
        # Within 1 % of the line's amplitude (a trend of degree 2 is fitted with each line).
        assert np.abs(row - own).max() < 1e-5
    assert np.abs(rows[0] - own).max() > 9e-4                 # the input is left as it was


@pytest.mark.parametrize('line', [12.0 * 1.2, 12.0 * 0.8])
def test_a_line_within_the_tolerance_of_the_candidate_is_the_candidates_own(line):
    # The same line seen from both octaves at their shared edge: never removed.
    x = (sine(12.0) + sine(line))[None, :]
    assert np.array_equal(without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]),
                                        np.array([[line]])), x)


def test_a_line_just_beyond_the_tolerance_is_removed():
    x = (sine(12.0) + sine(12.0 * 1.21))[None, :]
    left = without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]), np.array([[14.52]]))
    assert np.abs(left[0] - sine(12.0)).max() < 1e-5


def test_lines_the_levels_low_pass_removes_or_none_are_left():
    x = (sine(12.0) + sine(79.0))[None, :]
    kept = without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]),
                         np.array([[80.0, np.nan, 0.0, -7.0]]))         # 80 = 0.4 fs
    assert np.array_equal(kept, x)
    below = without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]), np.array([[79.0]]))
    assert np.abs(below[0] - sine(12.0)).max() < 1e-5
    assert np.array_equal(without_lines(x, np.array([T.size]), 1 / FS, np.array([np.nan]),
                                        np.array([[79.0]])), x)


def test_a_ringdown_that_starts_inside_the_window_is_no_line_over_it():
    # 7 Hz, zeta 0.05, from 2 s on: one damped sine over the window explains 18 % of it.
    onset = T >= 2.0
    ring = np.where(onset, np.exp(-0.05 * 2 * np.pi * 7.0 * (T - 2.0)), 0.0) * sine(7.0)
    x = (sine(12.0) + ring)[None, :]
    assert np.array_equal(without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]),
                                        np.array([[7.0]])), x)
    # A slow decay over all the window (e^-1.1 over 5 s, 1.7 times from half to half) is one
    # line there: removed.
    slow = np.exp(-0.005 * 2 * np.pi * 7.0 * T) * sine(7.0)
    left = without_lines((sine(12.0) + slow)[None, :], np.array([T.size]), 1 / FS,
                         np.array([12.0]), np.array([[7.0]]))
    assert np.abs(left[0] - sine(12.0)).max() < 1e-5


def test_only_each_rows_valid_samples_are_fitted_and_changed():
    # Row 0 valid on its last 400 samples (zeros before), row 1 on all, row 2 on 7 (too few).
    x = np.stack([sine(12.0) + sine(5.0)] * 3)
    x[0, :600] = 0.0
    lengths = np.array([400, T.size, 7])
    left = without_lines(x, lengths, 1 / FS, np.full(3, 12.0), np.full((3, 1), 5.0))
    assert np.array_equal(left[0, :600], np.zeros(600))
    assert np.abs(left[0, 600:] - sine(12.0)[600:]).max() < 1e-5
    assert np.abs(left[1] - sine(12.0)).max() < 1e-5
    assert np.array_equal(left[2], x[2])


def test_a_line_given_where_there_is_none_takes_nothing_from_the_bands_own():
    rng = np.random.default_rng(1)
    x = (sine(12.0) + 1e-6 * rng.normal(size=T.size))[None, :]
    left = without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]), np.array([[7.0]]))
    assert np.abs(left[0] - sine(12.0)).max() < 1e-5


def test_lines_too_weak_too_low_or_not_steady_are_left_and_their_fit_not_paid_for():
    rng = np.random.default_rng(2)
    own = sine(12.0)
    lengths, candidate = np.array([T.size]), np.array([12.0])

    def left(x, line):
        return without_lines(x[None, :], lengths, 1 / FS, candidate, np.array([[line]]))[0]

    # A tenth of the candidate's amplitude is the least fitted (its power a hundredth).
    weak = own + sine(7.0, 0.95e-4)
    assert np.array_equal(left(weak, 7.0), weak)
    strong_enough = own + sine(7.0, 1.05e-4)
    assert np.abs(left(strong_enough, 7.0) - own).max() < 1e-6
    # Below an eighth of the candidate: the fits' trend and the band's high-pass take it.
    low, above_eighth = own + sine(1.45), own + sine(1.55)
    assert np.array_equal(left(low, 1.45), low)
    assert np.abs(left(above_eighth, 1.55) - own).max() < 1e-5
    # A sine that explains less than half of what the candidate leaves (in noise 3 times it).
    noisy = own + sine(7.0, 3e-4) + 6e-4 * rng.normal(size=T.size)
    assert np.array_equal(left(noisy, 7.0), noisy)
    # A line over the window's second half only (its halves 0 and 1 mm): no line over it.
    late = own + np.where(T >= 2.5, sine(7.0), 0.0)
    assert np.array_equal(left(late, 7.0), late)


def test_a_line_whose_amplitude_beats_is_no_damped_sine_over_the_window_and_stays():
    # 7 Hz at 1 + 0.9 cos(2 pi t / 2.5 s): as strong over both halves, a sine at it explains
    # 71 % of it, one damped sine's fit as much: under the 80 % asked.
    beating = (1.0 + 0.9 * np.cos(2 * np.pi * T / 2.5)) * sine(7.0)
    x = (sine(12.0) + beating)[None, :]
    assert np.array_equal(without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]),
                                        np.array([[7.0]])), x)


def test_each_column_of_lines_is_read_and_the_candidates_own_never_removed():
    own = sine(12.0)
    x = (own + sine(7.0))[None, :]
    for lines in ([[np.nan, 7.0]], [[7.0, 12.0]], [[12.0, 7.0]]):
        left = without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]), np.array(lines))
        assert np.abs(left[0] - own).max() < 1e-5, lines


def test_the_edges_of_what_is_another_line():
    # 20 % from the candidate is the candidate's own; an eighth of it is fitted; 0.4 fs is not.
    lengths = np.array([T.size])
    for candidate, line, removed in ((10.0, 12.0, False), (10.0, 8.0, False),
                                     (12.0, 1.5, True), (12.0, 80.0, False),
                                     (12.0, 79.5, True)):
        own = sine(candidate)
        x = (own + sine(line))[None, :]
        left = without_lines(x, lengths, 1 / FS, np.array([candidate]), np.array([[line]]))
        if removed:
            assert np.abs(left[0] - own).max() < 1e-5, line
        else:
            assert np.array_equal(left, x), line


def test_offsets_a_motion_and_integer_samples_change_nothing():
    # Two rows offset by +-0.1 (100 times the lines), a quadratic drift of 10 mm under them,
    # and counts of 1 um given as integers: the same lines removed, and nothing else.
    own, drift = sine(12.0), 1e-2 * (T / T[-1]) ** 2
    lengths, candidates, lines = np.full(2, T.size), np.full(2, 12.0), np.full((2, 1), 7.0)
    x = np.stack([own + sine(7.0) + 0.1, own + sine(7.0, 1.05e-4) - 0.1]) + drift
    left = without_lines(x, lengths, 1 / FS, candidates, lines)
    np.testing.assert_allclose(left - [[0.1], [-0.1]] - drift, [own, own], atol=2e-5)
    weak = np.stack([own + sine(7.0, 0.95e-4) + 0.1, own - 0.1])
    assert np.array_equal(without_lines(weak, lengths, 1 / FS, candidates, lines), weak)
    counts = np.round(1e6 * x[:1] - 1e5).astype(np.int64)
    left = without_lines(counts, lengths[:1], 1 / FS, candidates[:1], lines[:1])
    assert left.dtype == float
    assert np.abs(left[0] - np.round(1e6 * (own + drift))).max() < 30.0


def test_a_line_given_off_its_frequency_is_fitted_at_its_own():
    # A line found in another octave's coarser spectrum: 7.3 for 7 Hz (4 %).
    own = sine(12.0)
    left = without_lines((own + sine(7.0))[None, :], np.array([T.size]), 1 / FS,
                         np.array([12.0]), np.array([[7.3]]))
    assert np.abs(left[0] - own).max() < 1e-5


@pytest.mark.filterwarnings('error')
def test_a_row_of_zeros_has_no_line_and_says_nothing():
    x = np.zeros((1, T.size))
    assert np.array_equal(without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]),
                                        np.array([[7.0]])), x)


def test_a_decay_that_falls_fourfold_from_half_to_half_is_left_and_rows_without_samples_too():
    # 7 Hz, zeta 0.012 over 5 s (3.7 times from half to half; a sine at 7 Hz explains 65 % of
    # it): one damped sine would fit it, but it is no line over the window, and its fit would
    # cost what a line's does (on a moving arm, most rows' ringdowns).
    decay = np.exp(-0.012 * 2 * np.pi * 7.0 * T) * sine(7.0)
    x = (sine(12.0) + decay)[None, :]
    assert np.array_equal(without_lines(x, np.array([T.size]), 1 / FS, np.array([12.0]),
                                        np.array([[7.0]])), x)
    x = np.stack([sine(12.0) + sine(7.0)] * 2)
    x[1, :-3] = 0.0
    left = without_lines(x, np.array([0, 3]), 1 / FS, np.full(2, 12.0), np.full((2, 1), 7.0))
    assert np.array_equal(left, x)


@pytest.mark.parametrize('start, strong', [(0.0, True), (0.28, True), (0.36, False)])
def test_a_line_is_worth_fitting_while_its_halves_lie_within_three_times(start, strong):
    # A 7 Hz line from ``start`` of the window on: over the window's first half its sine's
    # amplitude is (0.5 - start) / 0.5 of that over the second, 0.44 at 0.28 (within 3
    # times), 0.28 at 0.36 (not). A split at a third would read 0.16 at 0.28.
    from crb_stability.vibration.interference import _strong
    x = (sine(12.0) + np.where(T >= start * T[-1], sine(7.0), 0.0))[None, :]
    found, at = _strong(x, np.ones_like(x), 1 / FS, np.array([12.0]), np.array([[7.0]]))
    assert found.tolist() == [[strong]]
    assert at[0, 0] == pytest.approx(7.0, abs=0.05)
