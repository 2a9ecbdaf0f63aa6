"""Modes and Lyapunov certificate of the flexible-joint model against closed forms."""

import dataclasses

from crb_stability.model import (analyze, analyze_values, energy_rate, FlexibleJointArm,
                                 reduced_matrix, stored_energy, voltage_profile)
from crb_stability.model.lyapunov import flexible_poles, modes_of
from crb_stability.monitor import MONITOR_PARAMETERS
from crb_stability.params import load_robot_params, read_params_file, resolve
import numpy as np
import pytest

ROBOT = load_robot_params()


def _with(robot=ROBOT, **arrays):
    return dataclasses.replace(robot, **arrays)


def _damping(robot):
    """Return c = Ct + k_e [N m s/rad], k_e from the motor constants as eq. 11 defines it."""
    b = (robot.motor_efficiency * robot.gearbox_efficiency * robot.torque_constant
         * robot.gear_ratio / robot.armature_resistance)
    return robot.joint_damping + b * robot.gear_ratio * robot.back_emf_constant


def test_the_papers_arm_has_a_nearly_undamped_flexible_mode():
    modes = analyze(ROBOT, payload_attached=False)
    assert np.all(modes.certified)
    assert np.all((modes.natural_frequency > 1.6) & (modes.natural_frequency < 2.72))
    assert np.all((modes.damping_ratio > 0.0006) & (modes.damping_ratio < 0.0055))
    # Decay time constants of minutes: an oscillation the model barely damps.
    assert np.all(1.0 / modes.decay_rate > 100.0)
    assert modes.P.shape == (6, 3, 3) and modes.poles.shape == (6, 3)
    np.testing.assert_array_equal(modes.P, np.swapaxes(modes.P, 1, 2))
    assert modes.certified.dtype == bool and modes.reason == ('',) * 6
    np.testing.assert_allclose(modes.damping, _damping(ROBOT), rtol=1e-15)
    # The real pole first, then the pair, positive imaginary part first.
    assert np.all(modes.poles[:, 0].imag == 0) and np.all(modes.poles[:, 1].imag > 0)
    np.testing.assert_array_equal(modes.poles[:, 2], np.conj(modes.poles[:, 1]))
    np.testing.assert_array_equal(modes.rigid_pole, modes.poles[:, 0].real)


def test_payload_none_is_the_robots_own_case():
    loaded = _with(payload_attached=True)
    np.testing.assert_array_equal(analyze(loaded).natural_frequency,
                                  analyze(ROBOT, payload_attached=True).natural_frequency)
    assert not np.array_equal(analyze(ROBOT).natural_frequency,
                              analyze(loaded).natural_frequency)


def test_vanishing_damping_gives_the_undamped_frequency_and_the_first_order_decay():
    # c = Ct + k_e -> 0: omega_n -> sqrt(S (1/I1 + 1/I_arm)), zeta -> 0; to first order in c
    # the pair decays at c I_arm / (2 I1 (I1 + I_arm)) and the rigid pole is -c / (I1 + I_arm).
    c = 1e-6 * _damping(ROBOT)
    robot = _with(joint_damping=ROBOT.joint_damping - _damping(ROBOT) + c)
    np.testing.assert_allclose(_damping(robot), c, rtol=1e-6)
    modes = analyze(robot)
    i1, i_arm, s = robot.motor_side_inertia, robot.arm_inertia, robot.joint_stiffness
    np.testing.assert_allclose(modes.natural_frequency, np.sqrt(s * (1 / i1 + 1 / i_arm)),
                               rtol=1e-6)     # the first correction is O(c)
    assert np.all(modes.damping_ratio < 1e-3)
    pair_decay = -modes.poles[:, 1].real
    np.testing.assert_allclose(pair_decay, c * i_arm / (2 * i1 * (i1 + i_arm)), rtol=1e-4)
    np.testing.assert_allclose(modes.rigid_pole, -c / (i1 + i_arm), rtol=1e-4)
    assert np.all(modes.certified)


def test_a_locked_motor_leaves_the_link_on_its_spring():
    # I1 -> infinity: the motor side no longer moves; omega_n -> sqrt(S / I_arm).
    robot = _with(motor_side_inertia=np.full(6, 1e9))
    modes = analyze(robot)
    np.testing.assert_allclose(modes.natural_frequency,
                               np.sqrt(robot.joint_stiffness / robot.arm_inertia), rtol=1e-6)


def _random_arm(rng):
    i1 = 10 ** rng.uniform(-3, 1, 6)
    i_arm = 10 ** rng.uniform(-3, 2, 6)
    stiffness = 10 ** rng.uniform(-2, 3, 6)
    # Three stable and three unstable joints, in a random order: c = Ct + k_e of either sign.
    target = rng.permutation([1.0, -1.0] * 3) * 10 ** rng.uniform(-3, 1, 6)
    robot = _with(motor_side_inertia=i1, inertia_without_payload=i_arm,
                  inertia_at_capacity=2 * i_arm, joint_stiffness=stiffness)
    return _with(robot, joint_damping=robot.joint_damping - _damping(robot) + target)


@pytest.mark.parametrize('seed', range(8))
def test_p_is_positive_definite_exactly_when_the_reduced_system_is_hurwitz(seed):
    robot = _random_arm(np.random.default_rng(seed))
    modes = analyze(robot)
    hurwitz = np.array([np.linalg.eigvals(a).real.max() < 0 for a in reduced_matrix(robot)])
    assert hurwitz.any() and not hurwitz.all()
    np.testing.assert_array_equal(modes.certified, hurwitz)
    np.testing.assert_array_equal(hurwitz, _damping(robot) > 0)        # Routh: c > 0
    np.testing.assert_array_equal(modes.p_min_eigenvalue > 0, hurwitz)
    np.testing.assert_allclose(modes.p_min_eigenvalue,
                               [np.linalg.eigvalsh(p).min() for p in modes.P], rtol=1e-12)
    assert np.all(modes.residual[hurwitz] < 1e-8)
    # P solves the Lyapunov equation for Q = E (what the residual measures).
    from crb_stability.model import energy_matrix
    a_r, q = reduced_matrix(robot), energy_matrix(robot)
    for j in np.flatnonzero(hurwitz):
        np.testing.assert_allclose(a_r[j].T @ modes.P[j] + modes.P[j] @ a_r[j], -q[j],
                                   atol=1e-8 * np.abs(q[j]).max())
    # A certificate never promises more than the slowest pole gives, and where none exists
    # the reason says why.
    assert np.all(modes.certified_decay_rate[hurwitz] <= modes.decay_rate[hurwitz] * (1 + 1e-9))
    assert np.all(modes.certified_decay_rate[hurwitz] > 0)
    assert np.all(modes.certified_decay_rate[~hurwitz] == 0)
    assert all(r.startswith('not asymptotically stable') != h
               for r, h in zip(modes.reason, hurwitz))
    assert all((r == '') == h for r, h in zip(modes.reason, hurwitz))
    # The pole named is the one furthest right.
    for j in np.flatnonzero(~hurwitz):
        eigenvalues = np.linalg.eigvals(reduced_matrix(robot)[j]).astype(complex)
        assert f'pole {eigenvalues[np.argmax(eigenvalues.real)]:.4g} 1/s' in modes.reason[j]


@pytest.mark.parametrize('seed', range(4))
def test_poles_satisfy_vieta_for_the_characteristic_polynomial(seed):
    # lambda^3 + (c/I1) lambda^2 + S (1/I1 + 1/I_arm) lambda + c S / (I1 I_arm): with the real
    # pole r and the pair's omega_n, zeta:
    # r - 2 zeta omega_n = -c/I1 and -r omega_n^2 = c S / (I1 I_arm).
    robot = _random_arm(np.random.default_rng(100 + seed))
    modes = analyze(robot)
    c, i1, i_arm, s = (_damping(robot), robot.motor_side_inertia, robot.arm_inertia,
                       robot.joint_stiffness)
    wn, zeta, r = modes.natural_frequency, modes.damping_ratio, modes.rigid_pole
    np.testing.assert_allclose(r - 2 * zeta * wn, -c / i1, rtol=1e-7)
    np.testing.assert_allclose(-r * wn ** 2, c * s / (i1 * i_arm), rtol=1e-7)


def test_an_overdamped_joint_reports_a_damping_ratio_above_one():
    # I1 << I_arm and a large c: all three poles real (zeta >= 1 for the flexible pair).
    robot = _with(motor_side_inertia=np.full(6, 1e-3), inertia_without_payload=np.full(6, 1.0),
                  joint_stiffness=np.full(6, 1.0))
    robot = _with(robot, joint_damping=robot.joint_damping - _damping(robot) + 0.1)
    modes = analyze(robot)
    assert np.all(modes.poles.imag == 0)
    assert np.all(modes.damping_ratio >= 1.0)
    assert np.all(modes.certified)
    # The rigid-speed pole is the root nearest -c / (I1 + I_arm); the other two the pair.
    c, i1, i_arm, s = (_damping(robot), robot.motor_side_inertia, robot.arm_inertia,
                       robot.joint_stiffness)
    for j in range(6):
        roots = np.sort(np.roots([1.0, c[j] / i1[j], s[j] * (1 / i1[j] + 1 / i_arm[j]),
                                  c[j] * s[j] / (i1[j] * i_arm[j])]).real)
        rigid = roots[np.argmin(np.abs(roots + c[j] / (i1[j] + i_arm[j])))]
        assert modes.rigid_pole[j] == pytest.approx(rigid, rel=1e-9)
        pair = np.sort(modes.poles[j, 1:].real)
        np.testing.assert_allclose(pair, [r for r in roots if r != rigid], rtol=1e-9)
        assert modes.natural_frequency[j] == pytest.approx(np.sqrt(pair[0] * pair[1]), rel=1e-9)


def test_no_damping_at_all_is_not_asymptotically_stable():
    # c = 0 exactly: poles 0 and +/-j omega on the axis; no certificate, the reason says why.
    robot = _with(joint_damping=-FlexibleJointArm(ROBOT).back_emf_damping)
    modes = analyze(robot)
    assert np.all(modes.damping == 0.0) and not modes.certified.any()
    assert np.all(modes.certified_decay_rate == 0)
    assert all(r.startswith('not asymptotically stable: damping Ct + k_e = 0 N m s/rad (must '
                            'be > 0), pole ') for r in modes.reason)
    np.testing.assert_allclose(modes.decay_rate, 0.0, atol=1e-9)


def test_a_certificate_lost_to_rounding_is_not_called_instability():
    # c = 1e-12 k_e > 0: Hurwitz, but the poles crowd the axis and the Lyapunov residual exceeds
    # the tolerance: the joint is reported unverified, not unstable.
    ke = FlexibleJointArm(ROBOT).back_emf_damping
    modes = analyze(_with(joint_damping=-ke + 1e-12 * ke))
    assert np.all(modes.damping > 0) and not modes.certified.any()
    assert np.all(modes.residual > 1e-8)
    assert all(r.startswith('Lyapunov certificate not verified; P smallest eigenvalue ')
               for r, p in zip(modes.reason, modes.p_min_eigenvalue) if p > 0)


def test_stored_energy_rate_is_the_input_power_minus_dissipation():
    """V of the simulated states changes as -(Ct + k_e) gamma_dot^2 + b Va gamma_dot says."""
    arm = FlexibleJointArm(ROBOT)
    dt = 1e-5          # the rigid pole is near -2000 1/s: steps well below its time constant
    t = np.arange(50000) * dt
    voltages = np.array([voltage_profile('chirp', tk, np.full(6, 20.0), ROBOT.armature_voltage_max,
                                         2.0, 20.0, 0.5, 0.0) for tk in t])
    states = arm.simulate(voltages, dt)
    energy = stored_energy(ROBOT, states)
    # dV/dt over each step vs the rate averaged over it (trapezoid; the voltage is held).
    measured = np.diff(energy, axis=0) / dt
    rate_start = energy_rate(ROBOT, states[:-1], voltages)
    rate_end = energy_rate(ROBOT, states[1:], voltages)
    predicted = 0.5 * (rate_start + rate_end)
    scale = np.max(np.abs(measured), axis=0)
    assert np.all(np.max(np.abs(measured - predicted), axis=0) <= 1e-3 * scale)
    # The energy function is the quadratic form of x_r it is said to be.
    k = 1234
    x_r = states[k][:, 1:]
    from crb_stability.model import energy_matrix
    np.testing.assert_allclose(0.5 * np.einsum('ni,nij,nj->n', x_r, energy_matrix(ROBOT), x_r),
                               energy[k], rtol=1e-12)


def test_with_the_input_off_the_energy_never_rises():
    arm = FlexibleJointArm(ROBOT)
    x0 = np.random.default_rng(3).normal(size=(6, 4))
    states = arm.simulate(np.zeros((5000, 6)), 1e-3, x0)
    energy = stored_energy(ROBOT, states)
    assert np.all(np.diff(energy, axis=0) <= 1e-12 * energy[0])
    assert np.all(energy[-1] < energy[0])


def test_a_monitor_configuration_without_the_model_has_no_analysis():
    packaged = resolve(read_params_file(None), MONITOR_PARAMETERS)
    analysis, missing = analyze_values(packaged)
    np.testing.assert_array_equal(analysis.natural_frequency, analyze(ROBOT).natural_frequency)
    assert missing == ()
    mine = resolve(read_params_file(_config('my_robot.yaml')), MONITOR_PARAMETERS)
    analysis, missing = analyze_values(mine)
    assert analysis is None and 'motor_side_inertia' in missing and 'joint_damping' in missing


def _config(name):
    from pathlib import Path
    return Path(__file__).resolve().parent.parent / 'config' / name


def test_poles_are_ordered_real_pole_first_then_the_pair_positive_imaginary_part_first():
    poles = np.array([[-1 - 2j, -3, -1 + 2j],          # a complex pair: the real one first
                      [-3.0, -0.5, -1.0],               # all real: the slowest first
                      [-7.0, -2 + 1j, -2 - 1j]])
    ordered = flexible_poles(poles)
    np.testing.assert_array_equal(ordered, [[-3, -1 + 2j, -1 - 2j], [-0.5, -3, -1],
                                            [-7, -2 + 1j, -2 - 1j]])
    # Real input (numpy's eigvals of three real poles) comes back complex, batched.
    real = flexible_poles(np.array([[[-0.5, -3.0, -1.0]]]))
    assert real.dtype == complex and real.shape == (1, 1, 3)
    np.testing.assert_array_equal(real[0, 0], [-0.5, -3, -1])
    natural, ratio = modes_of(ordered)
    np.testing.assert_allclose(natural, [np.sqrt(5), np.sqrt(3), np.sqrt(5)])
    np.testing.assert_allclose(ratio, [1 / np.sqrt(5), 4 / (2 * np.sqrt(3)), 2 / np.sqrt(5)])
