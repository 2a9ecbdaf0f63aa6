"""Acceleration estimator against exact derivatives and the simulator's exact states."""

from crb_stability.dynamics import FlexibleJointArm
from crb_stability.estimation import SlidingPolynomialFit
from crb_stability.params import load_robot_params, read_params_file
from crb_stability.profiles import voltage_profile
import numpy as np
import pytest


def test_quadratic_signal_is_differentiated_exactly_on_irregular_stamps():
    rng = np.random.default_rng(0)
    fit = SlidingPolynomialFit(2, window=0.1, polyorder=2)
    t = np.cumsum(rng.uniform(0.002, 0.02, 200))
    for ti in t:
        fit.push(ti, [3.0 * ti ** 2 - ti + 2.0, -0.5 * ti])
    np.testing.assert_allclose(fit.estimate(1), [6.0 * t[-1] - 1.0, -0.5], rtol=1e-9)
    np.testing.assert_allclose(fit.estimate(0), [3.0 * t[-1] ** 2 - t[-1] + 2.0, -0.5 * t[-1]],
                               rtol=1e-9)


def test_missing_values_weigh_zero_for_that_signal_only():
    fit = SlidingPolynomialFit(2, window=1.0, polyorder=1)
    for k in range(20):
        t = 0.01 * k
        fit.push(t, [2.0 * t, np.nan if k % 2 else 5.0 * t])
    np.testing.assert_allclose(fit.estimate(1), [2.0, 5.0], rtol=1e-9)


def test_too_few_samples_give_nan_not_an_exception():
    fit = SlidingPolynomialFit(3, window=0.1, polyorder=2)
    assert np.isnan(fit.estimate(1)).all()
    for k in range(3):
        fit.push(0.01 * k, [1.0, 2.0, 3.0])
    assert np.isnan(fit.estimate(1)).all()
    fit.push(0.03, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(fit.estimate(1), 0.0, atol=1e-9)


def test_repeated_stamp_is_ignored_and_a_gap_restarts():
    fit = SlidingPolynomialFit(1, window=0.1, polyorder=1, max_gap=0.5)
    for k in range(10):
        assert fit.push(0.01 * k, [1.0 * k])
    assert not fit.push(0.09, [100.0])           # repeat
    assert not fit.push(0.05, [100.0])           # reordered
    assert fit.estimate(1)[0] == pytest.approx(100.0)
    assert fit.push(10.0, [0.0])                 # gap: restart, nothing across the gap
    assert fit.restarts == 1
    assert np.isnan(fit.estimate(1)).all()
    assert fit.push(2.0, [0.0])                  # jump back beyond max_gap: restart too
    assert fit.restarts == 2


def test_link_acceleration_from_simulated_noisy_velocity():
    """
    Estimate vs the exact -S beta / I_arm of the simulator, sine profile, default noise.

    Tolerances: after 2 s, RMS error <= 1.5 % of the RMS acceleration and largest error <= 2 %
    of the largest, per joint, with stamps 8-12 ms apart (100 Hz with jitter), 5 % of the
    samples dropped, the default window (0.1 s) and degree (2). Measured: 0.6-0.9 %.
    """
    values = read_params_file(None)
    robot = load_robot_params()
    arm = FlexibleJointArm(robot)
    dt = 0.001
    t = np.arange(1, 20001) * dt
    voltages = np.array([voltage_profile('sine', ti - dt, values['voltage_amplitude'],
                                         robot.armature_voltage_max,
                                         values['voltage_frequency']) for ti in t])
    states = arm.simulate(voltages, dt)[1:]
    link_velocity = arm.outputs(states, voltages).link_velocity
    exact = arm.link_acceleration(states)
    rng = np.random.default_rng(1)
    picks = np.cumsum(rng.integers(8, 13, size=2000))
    picks = picks[picks < t.size]
    picks = picks[rng.random(picks.size) >= 0.05]
    fit = SlidingPolynomialFit(6, values['estimation_window'], values['estimation_polyorder'],
                               values['max_sample_gap'])
    noise = values['sensor_noise_std']
    estimates = []
    for i in picks:
        fit.push(t[i], link_velocity[i] + rng.normal(0.0, noise, 6))
        estimates.append(fit.estimate(1))
    settled = t[picks] > 2.0
    error = (np.array(estimates) - exact[picks])[settled]
    reference = exact[picks][settled]
    rms = np.sqrt(np.mean(error ** 2, axis=0)) / np.sqrt(np.mean(reference ** 2, axis=0))
    largest = np.max(np.abs(error), axis=0) / np.max(np.abs(reference), axis=0)
    assert np.all(rms <= 0.015), rms
    assert np.all(largest <= 0.02), largest
