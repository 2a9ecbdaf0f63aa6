"""Derivative estimation against exact derivatives and the simulator's exact states."""

from crb_stability.model import FlexibleJointArm, voltage_profile
from crb_stability.monitor import (accept_stamps, LocalPolynomial, SampleHistory,
                                   SlidingPolynomialFit)
from crb_stability.params import load_robot_params, read_params_file
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

MS = 1_000_000                   # ns
T0 = 1_797_000_000 * 10 ** 9     # a stamp of today, where float seconds lose resolution


def _push_all(fit, stamps, values):
    for stamp, value in zip(stamps, values):
        fit.push(int(stamp), value)


def test_quadratic_signal_is_differentiated_exactly_on_irregular_stamps():
    rng = np.random.default_rng(0)
    fit = SlidingPolynomialFit(2, window=0.1, polyorder=2)
    stamps = T0 + np.cumsum(rng.integers(2 * MS, 20 * MS, 200))
    t = (stamps - T0) * 1e-9
    _push_all(fit, stamps, np.stack([3.0 * t ** 2 - t + 2.0, -0.5 * t], axis=1))
    np.testing.assert_allclose(fit.estimate(1), [6.0 * t[-1] - 1.0, -0.5], rtol=1e-9)
    np.testing.assert_allclose(fit.estimate(0), [3.0 * t[-1] ** 2 - t[-1] + 2.0, -0.5 * t[-1]],
                               rtol=1e-9)
    np.testing.assert_allclose(fit.estimate(2), [6.0, 0.0], atol=1e-6)


def test_cubic_position_gives_the_acceleration_exactly():
    # Positions only: a degree-3 fit's second derivative at the newest stamp.
    stamps = T0 + np.arange(1, 60) * 33 * MS
    t = (stamps - T0) * 1e-9
    fit = SlidingPolynomialFit(1, window=0.5, polyorder=3)
    _push_all(fit, stamps, (0.2 * t ** 3 - t ** 2)[:, None])
    assert fit.estimate(2)[0] == pytest.approx(1.2 * t[-1] - 2.0, rel=1e-9)


def test_missing_values_weigh_zero_for_that_signal_only():
    # A window of 0.25 s: the derivatives carry the window's scale (1/0.25 s, 2/0.25^2 s^2).
    fit = SlidingPolynomialFit(2, window=0.25, polyorder=2)
    for k in range(20):
        t = 0.01 * k
        fit.push(T0 + k * 10 * MS, [2.0 * t ** 2, np.nan if k % 2 else 5.0 * t ** 2])
    np.testing.assert_allclose(fit.estimate(1), [4.0 * 0.19, 10.0 * 0.19], rtol=1e-9)
    np.testing.assert_allclose(fit.estimate(2), [4.0, 10.0], rtol=1e-9)


def test_a_signal_with_exactly_polyorder_plus_two_valid_samples_is_fitted():
    # polyorder 1 needs 3 valid samples: 3 of 4 are enough, 2 are not, whatever the others.
    fit = SlidingPolynomialFit(3, window=1.0, polyorder=1)
    nan = np.nan
    for k in range(4):
        t = 0.01 * k
        fit.push(T0 + k * 10 * MS, [3.0 * t, nan if k == 0 else 7.0 * t, nan if k < 2 else t])
    np.testing.assert_allclose(fit.estimate(1), [3.0, 7.0, nan], rtol=1e-9)


@pytest.fixture
def systems_solved(monkeypatch):
    """Return f(fit, stamps, ends): the linear systems solved evaluating 4-sample windows."""
    solved = []
    solve = np.linalg.solve

    def counting_solve(a, b):
        solved.append(a.shape[0])                   # the systems solved in one call
        return solve(a, b)
    monkeypatch.setattr(np.linalg, 'solve', counting_solve)

    def count(fit, stamps, ends):
        solved.clear()
        ends = np.asarray(ends)
        estimates = fit.evaluate(stamps, np.ones((stamps.size, 1)), ends - 3, ends)
        assert estimates == pytest.approx(0.0, abs=1e-9)       # a constant: slope 0
        return sum(solved)
    return count


def test_weights_are_solved_once_per_pattern_and_the_cache_is_bounded(systems_solved):
    # Steps growing by 1 ms: every window of 4 samples is a pattern of relative stamps of its
    # own.
    stamps = T0 + np.cumsum(np.arange(9, 19, dtype=np.int64)) * MS
    fit = LocalPolynomial(1000 * MS, 1, 1, cache_size=4)
    assert systems_solved(fit, stamps, [3, 4, 5, 6]) == 4   # four new patterns at once ...
    assert systems_solved(fit, stamps, [6, 3, 5, 4]) == 0   # ... and kept: the cache holds 4
    assert systems_solved(fit, stamps, [7]) == 1            # a fifth empties the full cache
    assert systems_solved(fit, stamps, [3]) == 1            # so an old one is solved again
    assert systems_solved(fit, stamps, [7, 3]) == 0
    assert systems_solved(fit, stamps, [4, 5]) == 2         # 2 + 2: full, not over: kept
    assert systems_solved(fit, stamps, [7, 3, 4, 5]) == 0


def test_the_default_cache_holds_64_patterns(systems_solved):
    stamps = T0 + np.cumsum(np.arange(9, 78, dtype=np.int64)) * MS     # 69 samples
    for patterns, again in ((64, 0), (65, 65)):        # more than fit at once: none is kept
        fit = LocalPolynomial(1000 * MS, 1, 1)
        ends = np.arange(3, 3 + patterns)
        assert systems_solved(fit, stamps, ends) == patterns
        assert systems_solved(fit, stamps, ends) == again


def test_too_few_samples_give_nan_not_an_exception():
    fit = SlidingPolynomialFit(3, window=0.1, polyorder=2)
    assert np.isnan(fit.estimate(1)).all()
    for k in range(3):
        fit.push(T0 + k * 10 * MS, [1.0, 2.0, 3.0])
    assert np.isnan(fit.estimate(1)).all()             # 3 < polyorder + 2
    fit.push(T0 + 30 * MS, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(fit.estimate(1), 0.0, atol=1e-9)


def test_window_is_inclusive_at_its_start_and_limited_by_capacity():
    history = SampleHistory(1, ('v',), window_ns=100 * MS, capacity=8)
    history.append(np.arange(20, dtype=np.int64) * 10 * MS, {'v': np.zeros((20, 1))},
                   np.zeros(20, dtype=bool))
    # A sample exactly one window before the end belongs to it: 11 samples, capped at 8.
    assert history.count_in_window(19) == 8
    wide = SampleHistory(1, ('v',), window_ns=100 * MS, capacity=256)
    wide.append(np.arange(20, dtype=np.int64) * 10 * MS, {'v': np.zeros((20, 1))},
                np.zeros(20, dtype=bool))
    assert wide.count_in_window(19) == 11
    assert wide.count_in_window(0) == 1


@pytest.mark.parametrize('window_ms, counts', [(5, [1] * 10),
                                               (50, [1, 2, 3, 4, 5, 6, 6, 6, 6, 6])])
def test_windows_of_a_block_whose_segments_jump_back_stay_in_their_segment(window_ms, counts):
    # One block of three segments, each starting earlier than the one before (a clock reset in
    # a recording): a window holds the samples of its own segment only (inclusive start).
    stamps = np.concatenate([1000 + 10 * np.arange(10), 500 + 10 * np.arange(10),
                             10 * np.arange(10)]).astype(np.int64) * MS
    restart = np.zeros(30, dtype=bool)
    restart[[10, 20]] = True
    history = SampleHistory(1, ('v',), window_ms * MS)
    history.append(stamps, {'v': np.zeros((30, 1))}, restart)
    ends = np.arange(30)
    assert (ends - history.windows(ends) + 1).tolist() == counts * 3
    assert [history.count_in_window(end) for end in ends] == counts * 3     # one at a time
    assert history.restarts == 2


def test_every_held_sample_keeps_its_window_across_appends():
    history = SampleHistory(1, ('v',), window_ns=1000 * MS, capacity=4)
    history.append(np.arange(6, dtype=np.int64) * 10 * MS, {'v': np.zeros((6, 1))},
                   np.zeros(6, dtype=bool))
    history.append(np.arange(6, 8, dtype=np.int64) * 10 * MS, {'v': np.zeros((2, 1))},
                   np.zeros(2, dtype=bool))
    # 3 kept (all a later window can use) + 2 new; a window of at most 4 ends at each.
    assert len(history) == 5 and history.first_new == 3
    assert [history.count_in_window(i) for i in range(5)] == [1, 2, 3, 4, 4]


@pytest.mark.parametrize('window_ns, polyorder, derivative_order', [
    (0, 2, 1), (-1, 2, 1), (100, 1, 2), (100, 0, 0)])
def test_a_local_polynomial_that_cannot_give_the_derivative_is_refused(
        window_ns, polyorder, derivative_order):
    with pytest.raises(ValueError, match='^need window_ns > 0 and polyorder >= '
                                         'max\\(1, derivative_order\\)$'):
        LocalPolynomial(window_ns, polyorder, derivative_order)
    LocalPolynomial(1, 2, 2)                            # the boundary is accepted


def test_repeated_stamp_is_ignored_and_a_gap_restarts():
    fit = SlidingPolynomialFit(1, window=0.1, polyorder=1, max_gap=0.5)
    for k in range(10):
        assert fit.push(T0 + k * 10 * MS, [1.0 * k])
    assert not fit.push(T0 + 90 * MS, [100.0])          # repeat
    assert not fit.push(T0 + 50 * MS, [100.0])          # reordered
    assert fit.estimate(1)[0] == pytest.approx(100.0)  # 1 per 10 ms
    assert fit.push(T0 + 10 * 10 ** 9, [0.0])           # gap: restart, nothing across it
    assert fit.restarts == 1
    assert np.isnan(fit.estimate(1)).all()
    assert fit.push(T0 + 2 * 10 ** 9, [0.0])            # jump back beyond max_gap: restart too
    assert fit.restarts == 2


def _stamp_rule_reference(stamps, previous, max_gap):
    """Apply the documented rule one stamp at a time."""
    accepted, restart = [], []
    for stamp in stamps:
        if previous is not None and -max_gap <= stamp - previous <= 0:
            accepted.append(False)
            restart.append(False)
            continue
        accepted.append(True)
        restart.append(previous is not None and abs(stamp - previous) > max_gap)
        previous = stamp
    return accepted, restart, previous


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(-30, 30), max_size=30), st.one_of(st.none(), st.integers(-5, 5)))
def test_block_stamp_rule_is_the_one_at_a_time_rule(steps, previous):
    stamps = np.cumsum(np.array(steps, dtype=np.int64)) + 1000
    prior = None if previous is None else 1000 + previous
    accepted, restart, newest = accept_stamps(stamps, prior, 10)
    expected = _stamp_rule_reference(stamps.tolist(), prior, 10)
    assert (accepted.tolist(), restart.tolist(), newest) == expected
    assert accepted.dtype == bool and restart.dtype == bool      # masks, also when empty


@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(1, 40), min_size=8, max_size=60),
       st.lists(st.integers(0, 59), max_size=6), st.integers(1, 3))
def test_block_evaluation_is_bit_identical_to_one_sample_at_a_time(steps, holes, polyorder):
    """Whatever the block sizes, each estimate is exactly the one-sample-at-a-time one."""
    stamps = T0 + np.cumsum(np.array(steps, dtype=np.int64)) * MS
    rng = np.random.default_rng(len(steps))
    values = rng.normal(size=(stamps.size, 3))
    for hole in holes:
        values[hole % stamps.size, hole % 3] = np.nan
    restart = np.zeros(stamps.size, dtype=bool)
    fit = LocalPolynomial(100 * MS, polyorder, 1)
    whole = SampleHistory(3, ('v',), 100 * MS, capacity=16)
    whole.append(stamps, {'v': values}, restart)
    ends = np.arange(stamps.size)
    together = fit.evaluate(whole.stamps_ns, whole.values['v'], whole.windows(ends), ends)
    single = SampleHistory(3, ('v',), 100 * MS, capacity=16)
    one_fit = LocalPolynomial(100 * MS, polyorder, 1)
    for k in range(stamps.size):
        single.append(stamps[k:k + 1], {'v': values[k:k + 1]}, restart[k:k + 1])
        end = len(single) - 1
        alone = one_fit.evaluate(single.stamps_ns, single.values['v'], single.windows([end]),
                                 [end])
        np.testing.assert_array_equal(alone[0], together[k])


def test_cached_weights_equal_a_fresh_solve():
    stamps = T0 + np.arange(30, dtype=np.int64) * 10 * MS        # periodic: one pattern
    values = np.sin(np.arange(30.0))[:, None]
    cached = LocalPolynomial(100 * MS, 2, 1)
    history = SampleHistory(1, ('v',), 100 * MS)
    history.append(stamps, {'v': values}, np.zeros(30, dtype=bool))
    ends = np.arange(10, 30)
    first = cached.evaluate(history.stamps_ns, history.values['v'], history.windows(ends), ends)
    again = cached.evaluate(history.stamps_ns, history.values['v'], history.windows(ends), ends)
    fresh = [LocalPolynomial(100 * MS, 2, 1).evaluate(history.stamps_ns, history.values['v'],
                                                      history.windows([e]), [e])[0, 0]
             for e in ends]
    np.testing.assert_array_equal(first[:, 0], fresh)
    np.testing.assert_array_equal(again, first)


def _simulated_link(dt=0.001, seconds=20.0):
    values = read_params_file(None)
    robot = load_robot_params()
    arm = FlexibleJointArm(robot)
    t = np.arange(1, int(seconds / dt) + 1) * dt
    voltages = np.array([voltage_profile('sine', ti - dt, values['voltage_amplitude'],
                                         robot.armature_voltage_max,
                                         values['voltage_frequency'], 0.0, 1.0, 0.0)
                         for ti in t])
    states = arm.simulate(voltages, dt)[1:]
    out = arm.outputs(states, voltages)
    return values, t, out, arm.link_acceleration(states)


def test_link_acceleration_from_simulated_noisy_velocity():
    """
    Estimate vs the exact -S beta / I_arm of the simulator, sine profile, default noise.

    Tolerances: after 2 s, RMS error <= 1.5 % of the RMS acceleration and largest error <= 2 %
    of the largest, per joint, with stamps 8-12 ms apart (100 Hz with jitter), 5 % of the
    samples dropped, the default window (0.1 s) and degree (2). Measured: 0.6-0.9 %.
    """
    values, t, out, exact = _simulated_link()
    rng = np.random.default_rng(1)
    picks = np.cumsum(rng.integers(8, 13, size=2000))
    picks = picks[picks < t.size]
    picks = picks[rng.random(picks.size) >= 0.05]
    fit = SlidingPolynomialFit(6, values['estimation_window'], values['estimation_polyorder'],
                               values['max_sample_gap'])
    noise = values['sensor_noise_std']
    estimates = []
    for i in picks:
        fit.push(T0 + round(t[i] * 1e9), out.link_velocity[i] + rng.normal(0.0, noise, 6))
        estimates.append(fit.estimate(1))
    settled = t[picks] > 2.0
    error = (np.array(estimates) - exact[picks])[settled]
    reference = exact[picks][settled]
    rms = np.sqrt(np.mean(error ** 2, axis=0)) / np.sqrt(np.mean(reference ** 2, axis=0))
    largest = np.max(np.abs(error), axis=0) / np.max(np.abs(reference), axis=0)
    assert np.all(rms <= 0.015), rms
    assert np.all(largest <= 0.02), largest


def test_sliding_fit_defaults_are_the_documented_ones():
    # SlidingPolynomialFit(n, window, polyorder=2, max_gap=0.5): a quadratic is exact (degree
    # 2), a 0.4 s gap is bridged, a 0.6 s gap restarts.
    fit = SlidingPolynomialFit(1, window=0.1)
    assert (fit.window_ns, fit.max_gap_ns, fit.polyorder) == (100 * MS, 500 * MS, 2)
    assert fit.history.capacity == 256 and SampleHistory(1, ('v',), MS).capacity == 256
    assert len(fit.history) == 0 and fit.history.first_new == 0
    stamps = T0 + np.arange(20) * 5 * MS
    t = (stamps - T0) * 1e-9
    _push_all(fit, stamps, (4.0 * t ** 2)[:, None])
    assert fit.estimate()[0] == pytest.approx(8.0 * t[-1], rel=1e-9)     # order 1 by default
    assert fit.push(int(stamps[-1]) + 400 * MS, [0.0]) and fit.restarts == 0
    assert fit.push(int(stamps[-1]) + 1000 * MS, [0.0]) and fit.restarts == 1
    assert np.isnan(fit.estimate(1)).all()           # nothing across the gap: one sample


def test_sliding_fit_window_and_gap_are_exact_nanoseconds():
    # Seconds become integer ns exactly: a 2 s window holds a sample exactly 2 s old, not one
    # a nanosecond older; a gap of exactly max_gap is bridged, one ns more restarts.
    fit = SlidingPolynomialFit(1, window=2.0, polyorder=1, max_gap=3.0)
    assert (fit.window_ns, fit.max_gap_ns) == (2 * 10 ** 9, 3 * 10 ** 9)
    for stamp in (T0 - 1, T0, T0 + 10 ** 9, T0 + 2 * 10 ** 9):
        fit.push(stamp, [float(stamp - T0)])
    assert fit.history.count_in_window(len(fit.history) - 1) == 3
    assert fit.push(T0 + 5 * 10 ** 9, [0.0]) and fit.restarts == 0
    assert fit.push(T0 + 8 * 10 ** 9 + 1, [0.0]) and fit.restarts == 1


@pytest.mark.parametrize('kwargs', [{'window': 0.0}, {'window': -1.0}, {'max_gap': 0.0},
                                    {'polyorder': 0}, {'capacity': 3, 'polyorder': 2}])
def test_sliding_fit_refuses_what_cannot_fit(kwargs):
    arguments = {'window': 0.1, 'polyorder': 2, 'max_gap': 0.5, 'capacity': 256}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match='^need window > 0, max_gap > 0, polyorder >= 1, '
                                         'capacity >= polyorder \\+ 2$'):
        SlidingPolynomialFit(2, **arguments)
    # The boundary cases are accepted.
    SlidingPolynomialFit(2, window=1e-9, polyorder=1, max_gap=1e-9, capacity=3)


def test_sliding_fit_keeps_at_most_its_capacity():
    fit = SlidingPolynomialFit(1, window=10.0, polyorder=1, capacity=8)
    for k in range(20):
        fit.push(T0 + k * 10 * MS, [float(k)])
        assert len(fit.history) == min(k + 1, 8)            # memory bounded by capacity
    assert fit.history.count_in_window(len(fit.history) - 1) == 8
    assert fit.estimate(1)[0] == pytest.approx(100.0)
