"""Identification from ringdowns: the model's stiffness and damping, episodes and their means."""

import dataclasses

from conftest import vibration_assessments
from crb_stability.model import FlexibleJointArm
from crb_stability.params import load_robot_params
from crb_stability.vibration import ESTIMATES, stiffness_and_damping
from crb_stability.vibration.identification import (combine, identify, RingdownEpisodes,
                                                    ringdowns)
import numpy as np
import pytest

RINGDOWN, RUNNING = ESTIMATES.index('ringdown'), ESTIMATES.index('running')


def mode_of(i1, i_arm, stiffness, c):
    """Return the restored subsystem's flexible mode (f [Hz], zeta) and real pole (numpy)."""
    roots = np.roots([1.0, c / i1, stiffness * (1 / i1 + 1 / i_arm), c * stiffness / (i1 * i_arm)])
    pair = roots[np.argmax(roots.imag)]
    real = roots[np.argmin(np.abs(roots.imag))].real
    omega = abs(pair)
    return omega / (2 * np.pi), -pair.real / omega, real


def other_solution(i1, i_arm, frequency, zeta, pole):
    """
    Return the other (S, c) with the mode: (lambda - p')(lambda^2 + 2 zeta w lambda + w^2).

    Its constant term must equal c S / (I1 I_arm): a quadratic in p' whose two roots
    multiply to w^2 (Vieta), so p' = w^2 / p. c and S are read off the product's
    coefficients (numpy's polymul).
    """
    omega = 2 * np.pi * frequency
    products = [np.polymul([1.0, -w ** 2 / p], [1.0, 2 * z * w, w ** 2])
                for w, z, p in zip(omega, zeta, pole)]
    return (np.array([c[2] for c in products]) / (1 / i1 + 1 / i_arm),
            i1 * np.array([c[1] for c in products]))


def stiff_robot(**changes):
    """Return the CRB 15000 with its joints' modes near 10 Hz."""
    robot = load_robot_params()
    return dataclasses.replace(robot, joint_stiffness=robot.arm_inertia * (2 * np.pi * 10) ** 2,
                               **changes)


def configured_modes(robot):
    """Return each joint's flexible mode (f [Hz], zeta) (n,) with the configured S and Ct."""
    k_e = FlexibleJointArm(robot).back_emf_damping
    modes = [mode_of(robot.motor_side_inertia[j], robot.arm_inertia[j], robot.joint_stiffness[j],
                     robot.joint_damping[j] + k_e[j]) for j in range(robot.n_joints)]
    frequency, zeta, _ = (np.array(v) for v in zip(*modes))
    return frequency, zeta


# ---- stiffness and damping from a mode ------------------------------------------------------


def test_the_stiffness_and_damping_that_give_a_mode_reproduce_it_exactly():
    robot = stiff_robot()
    frequency, zeta = configured_modes(robot)
    stiffness, damping, reasons = stiffness_and_damping(robot, frequency, zeta)
    assert reasons == ('',) * 6
    np.testing.assert_allclose(stiffness, robot.joint_stiffness, rtol=1e-9)
    np.testing.assert_allclose(damping, robot.joint_damping, rtol=1e-9)


def test_of_two_solutions_the_one_nearer_the_configured_damping_is_kept():
    # A motor with 1e-4 of the back-EMF: both real poles give c >= k_e.
    robot = stiff_robot()
    robot = dataclasses.replace(robot, back_emf_constant=robot.back_emf_constant * 1e-4)
    k_e = FlexibleJointArm(robot).back_emf_damping
    i1, i_arm, truth = robot.motor_side_inertia, robot.arm_inertia, robot.joint_stiffness
    c = 9.4 + k_e
    modes = [mode_of(i1[j], i_arm[j], truth[j], c[j]) for j in range(6)]
    frequency, zeta, pole = (np.array(v) for v in zip(*modes))
    other_s, other_c = other_solution(i1, i_arm, frequency, zeta, pole)
    for j in range(6):      # the other solution has the same mode (numpy's roots say so)
        np.testing.assert_allclose(mode_of(i1[j], i_arm[j], other_s[j], other_c[j])[:2],
                                   (frequency[j], zeta[j]), rtol=1e-9)
    assert np.all(other_c >= k_e) and np.all(other_c < 0.5 * c)
    near_truth = dataclasses.replace(robot, joint_damping=c - k_e + 1.0)
    stiffness, damping, _ = stiffness_and_damping(near_truth, frequency, zeta)
    np.testing.assert_allclose(stiffness, truth, rtol=1e-9)
    np.testing.assert_allclose(damping, c - k_e, rtol=1e-9)
    # Configured at the middle, c = Ct + k_e is on the larger one's side.
    middle = dataclasses.replace(robot, joint_damping=(c + other_c) / 2)
    np.testing.assert_allclose(stiffness_and_damping(middle, frequency, zeta)[0], truth,
                               rtol=1e-9)
    near_other = dataclasses.replace(robot, joint_damping=other_c - k_e)
    stiffness, damping, reasons = stiffness_and_damping(near_other, frequency, zeta)
    assert reasons == ('',) * 6
    np.testing.assert_allclose(stiffness, other_s, rtol=1e-9)
    np.testing.assert_allclose(damping, other_c - k_e, rtol=1e-9)


def test_a_solution_below_the_back_emf_is_never_kept_however_near_the_configured_one():
    # Truth c = 100 N m s/rad; the other solution's c is below k_e (9.37), and the configured
    # c (k_e alone) is nearer it.
    robot = stiff_robot()
    k_e = FlexibleJointArm(robot).back_emf_damping
    i1, i_arm, truth = robot.motor_side_inertia, robot.arm_inertia, robot.joint_stiffness
    modes = [mode_of(i1[j], i_arm[j], truth[j], 100.0) for j in range(6)]
    frequency, zeta, pole = (np.array(v) for v in zip(*modes))
    _, other_c = other_solution(i1, i_arm, frequency, zeta, pole)
    assert np.all(other_c < k_e) and np.all(k_e - other_c < 100.0 - k_e)
    configured = dataclasses.replace(robot, joint_damping=np.zeros(6))
    stiffness, damping, reasons = stiffness_and_damping(configured, frequency, zeta)
    assert reasons == ('',) * 6
    np.testing.assert_allclose(stiffness, truth, rtol=1e-9)
    np.testing.assert_allclose(damping, 100.0 - k_e, rtol=1e-9)


def test_a_mode_the_model_cannot_have_is_refused_with_the_reason():
    robot = load_robot_params()
    _, _, reasons = stiffness_and_damping(robot, np.array([10.0, 10.0, np.nan, 10, 10, 10]),
                                          np.array([0.5, -0.01, 0.02, 0.02, 0.02, 0.02]))
    assert reasons[0] == ('damping ratio 0.5 too large for I_arm / I1 = 1 (the model reaches '
                          'zeta (1 + zeta) <= 0.25)')
    assert reasons[1] == ('damping ratio -0.01 is not positive: the model (c > 0) cannot grow '
                          'or ring undamped')
    assert reasons[2] == 'no mode measured' and reasons[3:5] == ('',) * 2
    # joint_6: a 10 Hz mode at zeta 0.02 needs, with either real pole, less damping than the
    # motor's back-EMF alone gives (k_e = eta_m eta_g kt N^2 kb / Ra, 3.66 N m s/rad).
    assert reasons[5] == ('the mode needs c = Ct + k_e = 3.11 N m s/rad at most, below the '
                          "motor's k_e 3.66: Ct would be negative (are the motor constants the "
                          "arm's?)")


def test_no_mode_asked_for_gives_nothing():
    stiffness, damping, reasons = stiffness_and_damping(load_robot_params(), [], [])
    assert stiffness.shape == damping.shape == (0,) and reasons == ()
    assert stiffness.dtype == damping.dtype == float


def test_a_joint_refused_leaves_the_next_joints_identified():
    robot = load_robot_params()
    stiffness, _, reasons = stiffness_and_damping(robot, np.full(6, 10.0),
                                                  np.array([0.02] * 4 + [0.05, 0.002]))
    assert reasons[4].startswith('the mode needs c = Ct + k_e =') and reasons[5] == ''
    assert np.isnan(stiffness[4]) and np.isfinite(stiffness[5])


def test_an_undamped_mode_and_a_frequency_without_a_damping_are_refused():
    robot = load_robot_params()
    frequency = np.array([10.0, np.inf, 10.0, 10.0, 10.0, 10.0])
    zeta = np.array([0.0, 0.02, np.nan, np.inf, 0.02, 0.02])
    stiffness, damping, reasons = stiffness_and_damping(robot, frequency, zeta)
    assert reasons[0].startswith('damping ratio 0 is not positive')
    assert reasons[1:4] == ('no mode measured',) * 3
    assert np.isnan(stiffness[:4]).all() and np.isnan(damping[:4]).all()


# ---- episodes -------------------------------------------------------------------------------


def assessments(estimate, frequency, cycles, f_half=0.1, z_half=0.01, zeta=0.03):
    """K instants of n joints (arrays (K, n)) with only what identification reads."""
    estimate = np.asarray(estimate, dtype=np.int8)
    frequency, f_half, zeta, z_half, cycles = (
        np.broadcast_to(np.asarray(v, dtype=float), estimate.shape)
        for v in (frequency, f_half, zeta, z_half, cycles))
    return vibration_assessments(np.arange(estimate.shape[0]), estimate=estimate,
                                 frequency=frequency, frequency_low=frequency - f_half,
                                 frequency_high=frequency + f_half, damping_ratio=zeta,
                                 damping_low=zeta - z_half, damping_high=zeta + z_half,
                                 cycles=cycles)


def test_an_episode_is_a_run_of_ringdown_rows_and_keeps_the_one_on_most_cycles():
    # Joint 0: one episode (cycles rising, a tie at the top: the later kept), then a running
    # row, then another. Joint 1: the cycles fall (a new onset) without a break.
    estimate = [[RINGDOWN, RINGDOWN]] * 4 + [[RUNNING, RINGDOWN], [RINGDOWN, RINGDOWN]]
    frequency = np.array([[10.0, 5.0], [10.1, 5.1], [10.2, 5.2], [10.3, 5.3], [9.0, 5.4],
                          [9.5, 5.5]])
    cycles = np.array([[5, 5], [7, 9], [9, 3], [9, 4], [20, 6], [6, 2]])
    episodes = ringdowns(assessments(estimate, frequency, cycles))
    assert [e[0] for e in episodes[0]] == [10.3, 9.5]
    assert [e[4] for e in episodes[0]] == [9, 6]
    assert [e[0] for e in episodes[1]] == [5.1, 5.4, 5.5]
    assert episodes[0][0][1:4] == pytest.approx((0.1, 0.03, 0.01))


def test_a_ringdown_without_a_frequency_ends_the_episode_and_blocks_join_as_one_stream():
    estimate = [[RINGDOWN]] * 6
    frequency = np.array([[10.0], [10.1], [np.nan], [11.0], [11.1], [11.2]])
    cycles = np.array([[5], [6], [7], [5], [6], [7]])
    whole = ringdowns(assessments(estimate, frequency, cycles))
    assert [e[0] for e in whole[0]] == [10.1, 11.2]
    parts = RingdownEpisodes(1)
    for a, b in [(0, 1), (1, 4), (4, 6)]:
        parts.add(assessments(estimate[a:b], frequency[a:b], cycles[a:b]))
    assert parts.finish() == whole


# ---- combining and identifying ----------------------------------------------------------------


def test_ringdowns_combine_by_inverse_variance_over_those_on_enough_cycles():
    episodes = [(10.0, 0.2, 0.02, 0.004, 8.0), (10.6, 0.4, 0.05, 0.002, 12.0),
                (50.0, 0.1, 0.5, 0.01, 4.0),          # too few cycles
                (30.0, 0.0, 0.5, 0.01, 9.0)]          # no interval
    f, f_half, zeta, z_half, count, cycles = combine(episodes, min_cycles=5.0)
    # Weights 1/0.2^2 = 25 and 1/0.4^2 = 6.25; 1/0.004^2 = 62 500 and 1/0.002^2 = 250 000.
    assert f == pytest.approx((25 * 10.0 + 6.25 * 10.6) / 31.25)
    assert f_half == pytest.approx(1 / np.sqrt(31.25 / 0.2 ** 2 / 25))
    assert zeta == pytest.approx((62_500 * 0.02 + 250_000 * 0.05) / 312_500)
    assert z_half == pytest.approx(0.004 / np.sqrt(312_500 / 62_500))
    assert (count, cycles) == (2, 12.0)
    assert combine(episodes[2:], min_cycles=5.0) is None
    assert combine([(10.0, 0.2, 0.02, 0.0, 8.0)], min_cycles=5.0) is None
    assert combine(episodes[:1], min_cycles=8.0)[4] == 1


def test_identify_gives_the_model_of_each_joints_ringdowns_and_why_not_elsewhere():
    robot = stiff_robot()
    frequency, zeta = configured_modes(robot)
    estimate = np.full((3, 6), RINGDOWN)
    estimate[:, 5] = RUNNING
    cycles = np.array([[6.0] * 6, [8.0] * 6, [5.0, 5.0, 5.0, 5.0, 9.0, 9.0]])
    cycles[:, 4] = 4.0                              # joint 4: too few cycles
    stream = assessments(estimate, np.tile(frequency, (3, 1)), cycles, zeta=np.tile(zeta, (3, 1)))
    for given in (stream, RingdownEpisodes(6).add(stream)):
        found = identify(robot, given, min_cycles=5.0)
        np.testing.assert_allclose(found.joint_stiffness[:4], robot.joint_stiffness[:4],
                                   rtol=1e-9)
        np.testing.assert_allclose(found.joint_damping[:4], robot.joint_damping[:4], rtol=1e-9)
        np.testing.assert_allclose(found.frequency[:4], frequency[:4], rtol=1e-12)
        np.testing.assert_allclose(found.damping_ratio[:4], zeta[:4], rtol=1e-12)
        assert found.ringdowns.tolist() == [2, 2, 2, 2, 0, 0]
        assert found.ringdowns.dtype.kind == 'i'
        np.testing.assert_array_equal(found.cycles[:4], [8.0] * 4)
        assert np.isnan(found.cycles[4:]).all() and np.isnan(found.joint_stiffness[4:]).all()
        np.testing.assert_allclose(found.frequency_half[:4], 0.1 / np.sqrt(2))
        np.testing.assert_allclose(found.damping_half[:4], 0.01 / np.sqrt(2))
        none = 'no ringdown of 5 cycles or more in the recording'
        assert found.reason == ('',) * 4 + (none, none)


# ---- each ringdown at its own pose (a URDF's M_ii(q)) -----------------------------------------


def posed_stream(robot, scales, cycles=(8.0, 6.0, 5.0), measured=lambda f, zeta: (f, zeta)):
    """
    Return assessments of three ringdown episodes per joint and their poses' I_arm (3, n).

    Episode k rings at the mode the configured S and Ct give with I_arm = scales[k] times the
    configured arm inertia (numpy's roots), as ``measured`` (f, zeta) (3, n) says it was; the
    cycles fall from row to row: a new onset each.
    """
    k_e = FlexibleJointArm(robot).back_emf_damping
    inertia = np.outer(scales, robot.arm_inertia)
    modes = np.array([[mode_of(robot.motor_side_inertia[j], inertia[k, j],
                               robot.joint_stiffness[j], robot.joint_damping[j] + k_e[j])[:2]
                       for j in range(robot.n_joints)] for k in range(len(scales))])
    estimate = np.full((len(scales), robot.n_joints), RINGDOWN)
    frequency, zeta = measured(modes[:, :, 0].copy(), modes[:, :, 1].copy())
    stream = assessments(estimate, frequency, np.array(cycles)[:, None], zeta=zeta)
    return stream, inertia, modes


def test_each_ringdown_at_its_own_pose_gives_the_stiffness_the_pose_does_not_move():
    robot = stiff_robot()
    stream, inertia, modes = posed_stream(robot, [0.5, 1.0, 2.0])
    found = identify(robot, RingdownEpisodes(6).add(stream, inertia), min_cycles=5.0)
    assert found.reason == ('',) * 6
    np.testing.assert_allclose(found.joint_stiffness, robot.joint_stiffness, rtol=1e-9)
    np.testing.assert_allclose(found.joint_damping, robot.joint_damping, rtol=1e-9)
    np.testing.assert_array_equal(found.poses, [3] * 6)
    assert found.poses.dtype.kind == 'i'                # a count, printed as one
    np.testing.assert_allclose(found.inertia_low, 0.5 * robot.arm_inertia, rtol=1e-12)
    np.testing.assert_allclose(found.inertia_high, 2.0 * robot.arm_inertia, rtol=1e-12)
    np.testing.assert_allclose(found.pose_frequency, np.stack(
        [modes[:, :, 0].min(axis=0), modes[:, :, 0].max(axis=0)], axis=1), rtol=1e-12)
    np.testing.assert_allclose(found.pose_damping_ratio, np.stack(
        [modes[:, :, 1].min(axis=0), modes[:, :, 1].max(axis=0)], axis=1), rtol=1e-12)
    # The modes really move with the pose (the heavier arm's is lower) ...
    assert np.all(modes[2, :, 0] < modes[0, :, 0])
    # ... so one inertia for them all gives another stiffness.
    constant = identify(robot, stream, min_cycles=5.0)
    off = np.abs(constant.joint_stiffness / robot.joint_stiffness - 1) > 0.05
    refused = np.isnan(constant.joint_stiffness)       # no S reproduces the pooled mode
    assert np.all(off | refused) and off.sum() >= 3
    np.testing.assert_array_equal(constant.poses, [0] * 6)
    assert np.isnan(constant.inertia_low).all() and np.isnan(constant.pose_frequency).all()


def test_the_poses_means_are_weighed_by_their_intervals():
    # Two poses, the modes at them made to give two other stiffnesses (the second mode is of
    # S2 = 1.1 S); f_half of the second ringdown 3 times the first's: S's half-width 3 times,
    # its weight 9 times lower.
    robot = stiff_robot()
    k_e = FlexibleJointArm(robot).back_emf_damping
    j, i1, c = 0, robot.motor_side_inertia[0], robot.joint_damping[0] + k_e[0]
    inertia = robot.arm_inertia[0]
    first = mode_of(i1, inertia, robot.joint_stiffness[0], c)[:2]
    second = mode_of(i1, 2 * inertia, 1.1 * robot.joint_stiffness[0], c)[:2]
    episodes = [(first[0], 0.01, first[1], 1e-9, 8.0, inertia),
                (second[0], 0.03, second[1], 1e-9, 8.0, 2 * inertia)]
    found = identify(robot, _episodes_of(robot, episodes, j), min_cycles=5.0)
    s = robot.joint_stiffness[0]
    s1, s2 = found_alone(robot, episodes[0]), found_alone(robot, episodes[1])
    assert s1[0] == pytest.approx(s, rel=1e-6) and s2[0] == pytest.approx(1.1 * s, rel=1e-6)
    w1, w2 = 1 / s1[1] ** 2, 1 / s2[1] ** 2
    assert found.joint_stiffness[0] == pytest.approx((w1 * s1[0] + w2 * s2[0]) / (w1 + w2),
                                                     rel=1e-12)
    assert found.joint_stiffness_half[0] == pytest.approx(1 / np.sqrt(w1 + w2), rel=1e-12)
    assert s2[1] == pytest.approx(3 * s1[1] * s2[0] / s1[0] * first[0] / second[0], rel=0.05)


def _episodes_of(robot, episodes, j):
    """Return a RingdownEpisodes holding ``episodes`` for joint j (none for the others)."""
    collected = RingdownEpisodes(robot.n_joints)
    collected.episodes[j] = list(episodes)
    return collected


def found_alone(robot, episode):
    """Return (S, S_half) of joint 0 from one posed episode."""
    found = identify(robot, _episodes_of(robot, [episode], 0), min_cycles=5.0)
    return found.joint_stiffness[0], found.joint_stiffness_half[0]


@pytest.mark.parametrize('which', ['frequency', 'damping'])
def test_the_stiffness_interval_is_the_modes_carried_through_the_model(which):
    # The model at S + S_half and Ct +/- Ct_half has the mode at f + f_half (zeta's interval
    # nil), or at zeta + z_half (f's nil), to first order: numpy's roots say so.
    robot = stiff_robot()
    k_e = FlexibleJointArm(robot).back_emf_damping
    i1, inertia, c = robot.motor_side_inertia[0], 1.5 * robot.arm_inertia[0], \
        robot.joint_damping[0] + k_e[0]
    f, zeta = mode_of(i1, inertia, robot.joint_stiffness[0], c)[:2]
    f_half, z_half = (1e-3 * f, 1e-12) if which == 'frequency' else (1e-12, 1e-3 * zeta)
    found = identify(robot, _episodes_of(robot, [(f, f_half, zeta, z_half, 8.0, inertia)], 0),
                     min_cycles=5.0)
    s, ct = found.joint_stiffness[0], found.joint_damping[0]
    s_half, ct_half = found.joint_stiffness_half[0], found.joint_damping_half[0]
    assert s == pytest.approx(robot.joint_stiffness[0], rel=1e-9) and s_half > 0
    shifted = [mode_of(i1, inertia, s + ds, ct + dc + k_e[0])[:2]
               for ds in (s_half, -s_half) for dc in (ct_half, -ct_half)]
    target = (f + f_half, zeta) if which == 'frequency' else (f, zeta + z_half)
    errors = [max(abs(m[0] - target[0]) / f, abs(m[1] - target[1]) / zeta) for m in shifted]
    step = f_half / f if which == 'frequency' else z_half / zeta
    assert min(errors) < 0.02 * step


def test_a_ringdown_without_its_pose_is_left_out_where_others_have_one():
    robot = stiff_robot()

    def second_off(f, zeta):
        f[1] *= 1.3                                     # a mode no pose of the model has
        return f, zeta
    stream, inertia, _ = posed_stream(robot, [0.5, 1.0, 2.0], measured=second_off)
    inertia[1, :] = np.nan                              # the second ringdown's pose unknown
    found = identify(robot, RingdownEpisodes(6).add(stream, inertia), min_cycles=5.0)
    np.testing.assert_allclose(found.joint_stiffness, robot.joint_stiffness, rtol=1e-9)
    np.testing.assert_array_equal(found.poses, [2] * 6)
    assert found.ringdowns.tolist() == [3] * 6          # all three measured the mode


def test_a_joint_whose_posed_ringdowns_the_model_cannot_have_says_why():
    robot = stiff_robot()
    stream, inertia, _ = posed_stream(robot, [0.5, 1.0, 2.0],
                                      measured=lambda f, zeta: (f, -zeta))
    found = identify(robot, RingdownEpisodes(6).add(stream, inertia), min_cycles=5.0)
    assert np.isnan(found.joint_stiffness).all() and np.isnan(found.joint_stiffness_half).all()
    # The first ringdown's reason (each names its own damping ratio).
    first = stream.damping_ratio[0, 0]
    assert found.reason[0] == (f'damping ratio {first:.3g} is not positive: the model (c > 0) '
                               'cannot grow or ring undamped')
    assert f'{stream.damping_ratio[1, 0]:.3g}' != f'{first:.3g}'
    # A ringdown on the edge of the model's reach (zeta (1 + zeta) = I_arm / 4 I1, rho - 4
    # zeta^2 = 4 zeta): its interval cannot be carried through (a step leaves the reach).
    # There the real poles meet at -omega, so c = I1 omega (1 + 2 zeta): set to 2 k_e.
    zeta = 0.05
    i1 = robot.motor_side_inertia[0]
    edge = i1 * (4 * zeta ** 2 + 4 * zeta) * (1 + 1e-12)
    omega = 2 * FlexibleJointArm(robot).back_emf_damping[0] / (i1 * (1 + 2 * zeta))
    episode = (omega / (2 * np.pi), 0.01, zeta, 1e-4, 8.0, edge)
    found = identify(robot, _episodes_of(robot, [episode], 0), min_cycles=5.0)
    assert found.reason[0] == 'no interval from its ringdowns'
    assert np.isnan(found.joint_stiffness[0])
