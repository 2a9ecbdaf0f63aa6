"""sim_node as a real process, talking over DDS."""

import time

from crb_stability.params import load_robot_params, read_params_file, select_joints
import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros

STARTUP_TIMEOUT_S = 20.0


def _by_stamp(received):
    return {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in received}


def test_publishes_joint_and_motor_states_at_rate(start_node, listener):
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    motors = listener.subscribe(JointState, 'motor_states')
    start_node('sim_node', '--ros-args', '-p', 'sensor_noise_std:=0.0')
    assert listener.spin_until(lambda: joints and motors, STARTUP_TIMEOUT_S)
    assert listener.rate(joints, 3.0) == pytest.approx(100.0, rel=0.05)

    robot = load_robot_params()
    names = list(robot.joint_names)
    motor_by_stamp = _by_stamp(motors)
    matched = 0
    for _, joint in joints:
        assert list(joint.name) == names
        assert len(joint.position) == len(joint.velocity) == len(joint.effort) == 6
        motor = motor_by_stamp.get((joint.header.stamp.sec, joint.header.stamp.nanosec))
        if motor is None:
            continue
        matched += 1
        assert list(motor.name) == names
        beta = np.array(joint.position) - np.array(motor.position)
        np.testing.assert_allclose(np.array(joint.effort), robot.joint_stiffness * beta,
                                   rtol=1e-9, atol=1e-15)
    assert matched > 0.9 * len(joints)
    # The default sine profile moves every joint.
    assert np.all(np.ptp([m.velocity for _, m in motors], axis=0) > 0)


def _two_joint_file(tmp_path, **overrides):
    two = select_joints(read_params_file(None), [0, 1], ['shoulder', 'elbow'])
    two.update(rate_hz=50)
    two.update(overrides)
    path = tmp_path / 'params.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': two}}))
    return path


def test_params_file_overrides_rate_and_joint_names(start_node, listener, tmp_path):
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    start_node('sim_node', '--ros-args', '--params-file', str(_two_joint_file(tmp_path)))
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)
    assert listener.rate(joints, 3.0) == pytest.approx(50.0, rel=0.05)
    assert all(list(m.name) == ['shoulder', 'elbow'] and len(m.position) == 2
               for _, m in joints)


@pytest.mark.parametrize('name, value', [
    ('link_mass', [4.21, -6.76]),
    ('joint_stiffness', [0.05, 0.06, 0.07]),
    ('motor_efficiency', 98.8),
    ('rate_hz', 0),
])
def test_invalid_file_value_exits_nonzero_naming_the_parameter(start_node, tmp_path, name,
                                                               value):
    node = start_node('sim_node', '--ros-args', '--params-file',
                      str(_two_joint_file(tmp_path, **{name: value})))
    returncode, _, stderr = node.wait(timeout=30)
    assert returncode != 0
    assert f"'{name}'" in stderr
    assert 'expected' in stderr
    assert 'Traceback' not in stderr


def test_runtime_parameter_changes_are_validated(start_node, listener):
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    motors = listener.subscribe(JointState, 'motor_states')
    start_node('sim_node')
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)
    ok, = listener.set_parameters('/sim_node', sensor_noise_std=0.0)
    assert ok.successful
    bad_length, = listener.set_parameters('/sim_node', voltage_amplitude=[1.0, 2.0])
    assert not bad_length.successful and 'voltage_amplitude' in bad_length.reason
    bad_rate, = listener.set_parameters('/sim_node', rate_hz=-1.0)
    assert not bad_rate.successful
    bad_efficiency, = listener.set_parameters('/sim_node', motor_efficiency=1.5)
    assert not bad_efficiency.successful
    read_only, = listener.set_parameters('/sim_node', joint_names=['a'] * 6)
    assert not read_only.successful
    # The noise is off at once: link position minus motor position equals effort / S.
    listener.spin_for(0.2)
    joints.clear()
    motors.clear()
    assert listener.spin_until(lambda: len(joints) > 20, 5.0)
    stiffness = load_robot_params().joint_stiffness
    motor_by_stamp = _by_stamp(motors)
    pairs = [(j, motor_by_stamp[k]) for k, j in _by_stamp(joints).items() if k in motor_by_stamp]
    assert len(pairs) > 10
    for joint, motor in pairs:
        np.testing.assert_allclose(np.subtract(joint.position, motor.position) * stiffness,
                                   joint.effort, rtol=1e-9, atol=1e-15)
    # A valid rate change takes effect at once.
    faster, = listener.set_parameters('/sim_node', rate_hz=200.0)
    assert faster.successful
    assert listener.rate(joints) == pytest.approx(200.0, rel=0.05)


def test_voltage_commands_drive_the_motors_and_bad_ones_are_rejected(start_node, listener):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    motors = listener.subscribe(JointState, 'motor_states')
    publisher = listener.node.create_publisher(Float64MultiArray, 'motor_voltages', 10)
    node = start_node('sim_node', '--ros-args', '-p', 'sensor_noise_std:=0.0')
    assert listener.spin_until(lambda: motors, STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(publisher)
    robot = load_robot_params()
    eta_kt = robot.motor_efficiency * robot.gearbox_efficiency * robot.torque_constant
    ig = robot.gear_ratio
    command = 12.0
    steady = eta_kt * ig * command / (eta_kt * ig ** 2 * robot.back_emf_constant
                                      + robot.joint_damping * robot.armature_resistance)

    def send(data, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            publisher.publish(Float64MultiArray(data=data))
            listener.spin_for(0.05)

    send([command] * 6, 1.5)
    speed = np.array(motors[-1][1].velocity)
    # The motor pole is ~ms fast; the light link oscillation perturbs the speed by ~S beta / c.
    np.testing.assert_allclose(speed, steady, rtol=0.02)
    send([float('nan')] * 6, 0.5)
    send([command] * 3, 0.5)
    send([1e308, -1e308, 0.0, 0.0, 0.0, 0.0], 0.3)   # finite: clamped to +/-Va, accepted
    assert node.alive()
    assert all(np.all(np.isfinite(m.velocity)) and np.all(np.isfinite(m.position))
               for _, m in motors)
    # Stop commanding: after command_timeout the sine profile takes over again.
    motors.clear()
    listener.spin_for(1.5)
    late = np.array([m.velocity for _, m in motors[-50:]])
    assert np.ptp(late[:, 3]) > 0.01


def test_namespace_remap_moves_the_topics(start_node, listener):
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, '/arm3/joint_states')
    motors = listener.subscribe(JointState, '/arm3/motor_states')
    start_node('sim_node', '--ros-args', '-r', '__ns:=/arm3')
    assert listener.spin_until(lambda: joints and motors, STARTUP_TIMEOUT_S)


def test_stamps_follow_the_simulated_clock(start_node, listener):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    clock = listener.node.create_publisher(Clock, '/clock', 10)
    start_node('sim_node', '--ros-args', '-p', 'use_sim_time:=true')
    sim_time = 5000.0                       # far from the wall clock: 1.8e9 s

    def tick(seconds):
        nonlocal sim_time
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            sim_time += 0.002
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = int(sim_time), int(sim_time % 1 * 1e9)
            clock.publish(msg)
            listener.spin_for(0.002)

    end = time.monotonic() + STARTUP_TIMEOUT_S
    while not joints and time.monotonic() < end:
        tick(0.1)
    assert joints
    tick(1.0)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in joints]
    assert all(5000.0 <= s <= sim_time for s in stamps)
    assert np.all(np.diff(stamps) > 0)


def test_parameters_are_described_with_units_and_ranges(start_node, listener):
    from rcl_interfaces.srv import DescribeParameters
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    start_node('sim_node')
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)
    names = ['rate_hz', 'motor_efficiency', 'link_mass', 'joint_names', 'voltage_profile']
    response = listener.call(DescribeParameters, '/sim_node/describe_parameters',
                             DescribeParameters.Request(names=names))
    described = dict(zip(names, response.descriptors))
    rate = described['rate_hz']
    assert '[Hz]' in rate.description
    assert (rate.floating_point_range[0].from_value, rate.floating_point_range[0].to_value) \
        == (0.0, 10000.0)
    assert described['motor_efficiency'].floating_point_range[0].to_value == 1.0
    assert 'one per joint' in described['link_mass'].additional_constraints
    assert '[kg]' in described['link_mass'].description
    assert described['joint_names'].read_only
    assert 'chirp' in described['voltage_profile'].additional_constraints
