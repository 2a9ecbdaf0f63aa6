"""Built-in voltage profiles."""

from crb_stability.model import voltage_profile
import numpy as np
import pytest

AMPLITUDE = np.array([1.0, -2.0, 30.0])


def _profile(kind, time, amplitude=AMPLITUDE, voltage_max=24.0, frequency=0.5,
             chirp_end_frequency=5.0, chirp_duration=20.0, step_time=1.0):
    return voltage_profile(kind, time, amplitude, voltage_max, frequency, chirp_end_frequency,
                           chirp_duration, step_time)


def test_constant_and_step():
    np.testing.assert_array_equal(_profile('constant', 3.0), [1.0, -2.0, 24.0])
    np.testing.assert_array_equal(_profile('step', 1.49, step_time=1.5), [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(_profile('step', 1.5, step_time=1.5), [1.0, -2.0, 24.0])
    # Integer amplitudes are volts too; the clamp is symmetric.
    np.testing.assert_array_equal(_profile('constant', 0.0, [3, -30], 24.0), [3.0, -24.0])


def test_sine_value_and_clamp():
    t = 0.3
    expected = np.clip(AMPLITUDE * np.sin(2 * np.pi * 0.5 * t), -24, 24)
    np.testing.assert_allclose(_profile('sine', t, frequency=0.5), expected)
    peak = _profile('sine', 0.5, frequency=0.5)
    assert peak[2] == 24.0
    trough = _profile('sine', 1.5, frequency=0.5)
    assert trough[2] == -24.0 and trough[1] == pytest.approx(2.0)


def test_chirp_instantaneous_frequency_sweeps_and_repeats():
    f0, f1, duration = 1.0, 9.0, 4.0
    t = np.linspace(0, 2 * duration, 200001)
    v = np.array([_profile('chirp', ti, [1.0], 24.0, f0, f1, duration)[0] for ti in t])
    up = np.nonzero((v[:-1] < 0) & (v[1:] >= 0))[0]
    crossings = t[up] - v[up] * (t[1] - t[0]) / (v[up + 1] - v[up])
    # Upward zero crossings lie where the phase f0 tau + (f1 - f0) tau^2 / (2 T) is an integer,
    # tau being the time since the sweep (re)started.
    tau = np.fmod(crossings, duration)
    cycles = f0 * tau + 0.5 * (f1 - f0) / duration * tau ** 2
    np.testing.assert_allclose(cycles, np.round(cycles), atol=1e-3)
    per_sweep = f0 * duration + 0.5 * (f1 - f0) * duration
    assert len(crossings) == pytest.approx(2 * per_sweep, abs=2)


def test_unknown_profile_raises():
    with pytest.raises(ValueError, match="'square'; expected constant, step, sine, chirp or "
                                         'stop_and_go'):
        _profile('square', 0.0)


def test_stop_and_go_moves_stops_comes_back_and_stops():
    # Per 1 / frequency: the amplitude for a quarter, 0, minus the amplitude, 0.
    quarters = [_profile('stop_and_go', t, frequency=0.25) for t in (0.5, 1.5, 2.5, 3.5, 4.5)]
    np.testing.assert_array_equal(quarters[0], [1.0, -2.0, 24.0])
    np.testing.assert_array_equal(quarters[1], [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(quarters[2], [-1.0, 2.0, -24.0])
    np.testing.assert_array_equal(quarters[3], [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(quarters[4], quarters[0])
    # The quarters switch exactly on their boundaries.
    assert _profile('stop_and_go', 0.999999, frequency=0.25)[0] == 1.0
    assert _profile('stop_and_go', 1.0, frequency=0.25)[0] == 0.0
