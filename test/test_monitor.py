"""StabilityMonitor (the core of monitor_node) fed with samples in-process."""

import dataclasses

from crb_stability.dynamics import FlexibleJointArm
from crb_stability.fuzzy import StabilityClassifier
from crb_stability.monitor import MonitorSettings, StabilityMonitor
from crb_stability.params import load_robot_params, read_params_file, RobotParams
import numpy as np
import pytest

NAMES = [f'joint_{i}' for i in range(1, 7)]
DT = 0.01


@pytest.fixture(scope='module')
def classifier():
    return StabilityClassifier.default()


def make_monitor(classifier, **settings):
    base = MonitorSettings.from_values(read_params_file(None))
    return StabilityMonitor(load_robot_params(), classifier,
                            dataclasses.replace(base, **settings))


def feed(monitor, steps, start=0.0, beta=0.01, accel=2.0, names=NAMES):
    """Feed consistent joint and motor states: beta [rad] constant, link accel [rad/s^2]."""
    for k in range(steps):
        t = start + k * DT
        motor = np.full(6, 0.1 * t)
        monitor.add_motor_state(t, names, motor)
        assert monitor.add_joint_state(t, names, motor + beta, np.full(6, accel * t),
                                       [], arrival=t) is None
    return start + steps * DT


def test_valid_stream_is_graded_from_estimates(classifier):
    monitor = make_monitor(classifier)
    end = feed(monitor, 50)
    assessment = monitor.assess(now=end)
    robot = load_robot_params()
    assert assessment.valid.all()
    np.testing.assert_allclose(assessment.acceleration, 2.0 * robot.link_length, rtol=1e-6)
    np.testing.assert_allclose(assessment.deflection, 0.01 * robot.link_length, rtol=1e-6)
    np.testing.assert_array_equal(assessment.moment_of_inertia, robot.inertia_without_payload)
    expected = classifier.evaluate(assessment.acceleration, assessment.moment_of_inertia,
                                   assessment.deflection)
    np.testing.assert_array_equal(assessment.grade, expected.grade)
    assert assessment.stamp == pytest.approx(end - DT)


def test_before_data_and_after_timeout_joints_are_not_valid(classifier):
    monitor = make_monitor(classifier)
    assert not monitor.assess(now=0.0).valid.any()
    end = feed(monitor, 30)
    assert monitor.assess(now=end + 0.9).valid.all()
    stale = monitor.assess(now=end + 1.1)
    assert not stale.valid.any() and np.all(stale.age > 1.0)


@pytest.mark.parametrize('names, position, velocity, reason', [
    (NAMES, [0.0] * 5, [0.0] * 6, 'length_mismatch'),
    (NAMES, [0.0] * 6, [0.0] * 7, 'length_mismatch'),
    (NAMES[:5] + ['joint_1'], [0.0] * 6, [0.0] * 6, 'duplicate_names'),
    (NAMES[:5] + [''], [0.0] * 6, [0.0] * 6, 'empty_name'),
    ([], [], [], 'empty_name'),
    (['gripper'], [0.0], [0.0], 'no_known_joints'),
])
def test_malformed_messages_are_rejected_and_counted(classifier, names, position, velocity,
                                                     reason):
    monitor = make_monitor(classifier)
    assert monitor.add_joint_state(1.0, names, position, velocity, [], arrival=1.0) == reason
    assert monitor.rejected[reason] == 1
    assert monitor.add_motor_state(1.0, names, position) in (reason, None)


def test_repeated_and_backward_stamps_are_rejected(classifier):
    monitor = make_monitor(classifier)
    end = feed(monitor, 20)
    last = end - DT
    motor = np.zeros(6)
    assert monitor.add_joint_state(last, NAMES, motor, motor, [], arrival=end) \
        == 'stamp_not_increasing'
    assert monitor.add_joint_state(last - 0.05, NAMES, motor, motor, [], arrival=end) \
        == 'stamp_not_increasing'
    assert monitor.rejected['stamp_not_increasing'] == 2


def test_one_bogus_future_stamp_does_not_poison_the_stream(classifier):
    monitor = make_monitor(classifier)
    end = feed(monitor, 30)
    motor = np.zeros(6)
    assert monitor.add_joint_state(end + 3 * 3600.0, NAMES, motor, motor, [],
                                   arrival=end) is None
    # The stream goes on with its real stamps: a restart, then valid estimates again.
    later = feed(monitor, 30, start=end)
    assessment = monitor.assess(now=later)
    assert assessment.valid.all()
    np.testing.assert_allclose(assessment.acceleration, 2.0 * load_robot_params().link_length,
                               rtol=1e-6)
    assert monitor.estimator_restarts == 2


def test_non_finite_joint_is_skipped_others_used(classifier):
    monitor = make_monitor(classifier)
    end = feed(monitor, 30)
    for k in range(150):                     # joint_3 sends NaN velocity for 1.5 s
        t = end + k * DT
        motor = np.full(6, 0.1 * t)
        monitor.add_motor_state(t, NAMES, motor)
        velocity = np.full(6, 2.0 * t)
        velocity[2] = np.nan
        monitor.add_joint_state(t, NAMES, motor + 0.01, velocity, [], arrival=t)
    assessment = monitor.assess(now=end + 1.5)
    assert monitor.rejected['non_finite'] == 150
    assert not assessment.valid[2]
    assert assessment.valid[[0, 1, 3, 4, 5]].all()


def test_unknown_joints_are_ignored_missing_ones_go_stale(classifier):
    monitor = make_monitor(classifier)
    names = NAMES[:5] + ['gripper']          # joint_6 missing, gripper unknown
    end = feed(monitor, 150, names=names)
    assessment = monitor.assess(now=end)
    assert assessment.valid[:5].all() and not assessment.valid[5]
    assert monitor.rejected['unknown_joint'] == 300   # joint and motor states


def test_joint_states_without_motor_states_have_no_deflection(classifier):
    monitor = make_monitor(classifier)
    for k in range(30):
        t = k * DT
        assert monitor.add_joint_state(t, NAMES, np.zeros(6), np.full(6, t), [],
                                       arrival=t) is None
    assert monitor.rejected['no_motor_state'] == 30
    assert not monitor.assess(now=0.3).valid.any()


def test_torque_sensor_deflection_is_effort_over_stiffness(classifier):
    monitor = make_monitor(classifier, deflection_source='torque_sensor')
    robot = load_robot_params()
    beta = np.linspace(0.001, 0.006, 6)
    for k in range(30):
        t = k * DT
        assert monitor.add_joint_state(t, NAMES, np.zeros(6), np.full(6, t),
                                       robot.joint_stiffness * beta, arrival=t) is None
    assessment = monitor.assess(now=0.3)
    assert assessment.valid.all()
    np.testing.assert_allclose(assessment.deflection, beta * robot.link_length, rtol=1e-12)
    # Without effort the message cannot be used.
    assert monitor.add_joint_state(0.5, NAMES, np.zeros(6), np.zeros(6), [],
                                   arrival=0.5) == 'length_mismatch'


def test_payload_switches_the_moment_of_inertia(classifier):
    monitor = make_monitor(classifier)
    end = feed(monitor, 30)
    values = read_params_file(None)
    values['payload_attached'] = True
    monitor.reconfigure(robot=RobotParams.from_values(values))
    np.testing.assert_array_equal(monitor.assess(now=end).moment_of_inertia,
                                  load_robot_params().inertia_at_capacity)


def test_simulated_joint_deflection_is_recovered_from_both_encoders(classifier):
    robot = load_robot_params()
    arm = FlexibleJointArm(robot)
    states = arm.simulate(np.full((200, 6), 5.0), DT)
    out = arm.outputs(states, np.full((201, 6), 5.0))
    monitor = make_monitor(classifier)
    for k in range(201):
        t = k * DT
        monitor.add_motor_state(t, NAMES, out.motor_position[k])
        monitor.add_joint_state(t, NAMES, out.link_position[k], out.link_velocity[k], [],
                                arrival=t)
    assessment = monitor.assess(now=2.0)
    np.testing.assert_allclose(assessment.deflection,
                               np.abs(states[-1, :, 1]) * robot.link_length, rtol=1e-9)
