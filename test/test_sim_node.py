"""sim_node as a real process, talking over DDS."""

import time

from conftest import most_common_step_ns, stamp_steps_ns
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
    assert listener.collect(joints, 100)
    _assert_on_the_stamp_grid(joints, 100.0)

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


def _assert_on_the_stamp_grid(received, rate_hz):
    """Step k is stamped start + k / rate: every step a whole number of periods, most one."""
    period_ns = round(1e9 / rate_hz)
    steps = stamp_steps_ns(received)
    assert all(step > 0 and step % period_ns == 0 for step in steps), steps
    assert most_common_step_ns(received) == period_ns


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
    assert listener.collect(joints, 50)
    _assert_on_the_stamp_grid(joints, 50.0)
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
    assert returncode == 1                          # the README's promise: exit code 1
    assert f"'{name}'" in stderr
    assert 'expected' in stderr
    assert 'Traceback' not in stderr


def test_a_section_without_ros_parameters_is_one_line_naming_file_and_line(
        start_node, tmp_path):
    """Not rcl's traceback: one error line, the file and line, and exit code 1."""
    path = tmp_path / 'mine.yaml'
    path.write_text('/**:\n  ros__parameters:\n    rate_hz: 50.0\nsim_node:\n  rate_hz: 20.0\n')
    returncode, _, stderr = start_node('sim_node', '--ros-args', '--params-file',
                                       str(path)).wait(timeout=30)
    assert returncode == 1
    lines = [line for line in stderr.splitlines() if line.startswith('[')]     # log lines
    assert 'Traceback' not in stderr
    assert len(lines) == 1 and lines[0].startswith('[ERROR]') and lines[0].endswith(
        f"[sim_node]: {path}:4: section 'sim_node' has no ros__parameters mapping (expected "
        'sim_node: {ros__parameters: {name: value, ...}})')


def test_a_name_no_node_declares_is_a_warning_with_the_nearest_one(start_node, listener,
                                                                   tmp_path):
    from sensor_msgs.msg import JointState
    path = tmp_path / 'typo.yaml'
    path.write_text('/**:\n  ros__parameters:\n    rate_hz: 50.0\n    rate_hx: 20.0\n'
                    '    deflection_sorce: model\n    use_sim_time: false\n')
    received = listener.subscribe(JointState, 'joint_states')
    node = start_node('sim_node', '--ros-args', '--params-file', str(path))
    assert listener.spin_until(lambda: len(received) >= 5, 20.0)     # it runs, at 50 Hz
    assert node.stop() == 0
    stderr = node.stderr
    assert f"{path}: unknown parameter 'rate_hx' (did you mean 'rate_hz'?): ignored" in stderr
    assert (f"{path}: unknown parameter 'deflection_sorce' (did you mean "
            "'deflection_source'?): ignored") in stderr
    assert 'use_sim_time' not in stderr                          # rclpy's own: known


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
    listener.spin_for(0.2)
    assert listener.collect(joints, 100)
    assert most_common_step_ns(joints) == 5_000_000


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

    def steady(volts):
        return eta_kt * ig * volts / (eta_kt * ig ** 2 * robot.back_emf_constant
                                      + robot.joint_damping * robot.armature_resistance)

    def send(commands, seconds):
        end = time.monotonic() + seconds
        k = 0
        while time.monotonic() < end:
            publisher.publish(Float64MultiArray(data=commands[k % len(commands)]))
            k += 1
            listener.spin_for(0.05)

    send([[command] * 6], 1.5)
    # The motor pole is ~ms fast; the light link oscillation perturbs the speed by ~S beta / c.
    np.testing.assert_allclose(motors[-1][1].velocity, steady(command), rtol=0.02)
    # NaN and wrong-length commands among valid ones are never applied: the speed stays.
    send([[command] * 6, [float('nan')] * 6, [command] * 3, [command] * 6], 1.0)
    np.testing.assert_allclose(motors[-1][1].velocity, steady(command), rtol=0.02)
    assert all(np.all(np.isfinite(m.velocity)) and np.all(np.isfinite(m.position))
               for _, m in motors)
    # +/-1e308 is finite: accepted and clamped to +/-Va (24 V), so the speeds are those of Va.
    send([[1e308, -1e308, 0.0, 0.0, 0.0, 0.0]], 1.0)
    speed = np.array(motors[-1][1].velocity)
    va = robot.armature_voltage_max
    np.testing.assert_allclose(speed[:2], [steady(va)[0], -steady(va)[1]], rtol=0.02)
    assert np.all(np.abs(speed[2:]) < 0.02 * steady(va)[2:])
    assert node.alive()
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
        == (0.001, 10000.0)        # a rate of 1e-300 Hz: a period beyond any timer
    assert described['motor_efficiency'].floating_point_range[0].to_value == 1.0
    assert 'one per joint' in described['link_mass'].additional_constraints
    assert '[kg]' in described['link_mass'].description
    assert described['joint_names'].read_only
    assert 'chirp' in described['voltage_profile'].additional_constraints


def test_noise_is_on_positions_and_velocities_not_on_efforts(start_node, listener):
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states', qos=1000)
    start_node('sim_node', '--ros-args', '-p', 'sensor_noise_std:=0.5')
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)
    assert listener.collect(joints, 50)
    position = np.array([m.position for _, m in joints])
    velocity = np.array([m.velocity for _, m in joints])
    effort = np.array([m.effort for _, m in joints])
    # Noise of 0.5 rad moves positions and velocities by about that from step to step; the
    # effort S beta (a torque sensor's reading) moves by the physics only: noise-free, the
    # default sine moves it by at most 1.14e-3 N m per 10 ms step (joint 4 near t = 10.5 s, in
    # the first 300 s), so < 2e-3 N m per step; effort noise of 0.5 would move it ~0.5.
    # A stalled simulator skips steps: divide by the steps between stamps (100 Hz).
    steps = np.array(stamp_steps_ns(joints)) / 10_000_000
    assert np.all(steps >= 1)
    assert np.median(np.abs(np.diff(position, axis=0))) > 0.1
    assert np.median(np.abs(np.diff(velocity, axis=0))) > 0.1
    assert np.max(np.abs(np.diff(effort, axis=0)) / steps[:, None]) < 2e-3


@pytest.mark.parametrize('seed_b, same', [(7, True), (8, False)])
def test_a_noise_seed_reproduces_the_noise(start_node, listener, seed_b, same):
    from sensor_msgs.msg import JointState
    a = listener.subscribe(JointState, '/a/joint_states', qos=1000)
    b = listener.subscribe(JointState, '/b/joint_states', qos=1000)
    for namespace, seed in (('/a', 7), ('/b', seed_b)):
        start_node('sim_node', '--ros-args', '-r', f'__ns:={namespace}',
                   '-p', 'sensor_noise_std:=0.001', '-p', f'noise_seed:={seed}')
    assert listener.spin_until(lambda: len(a) > 200 and len(b) > 200, 60.0)
    # Step k of either simulator is the same state plus noise drawn k-th from its generator:
    # with one seed the two publish identical positions step for step (started apart, so the
    # stamps differ), with two seeds never.
    seen = {tuple(m.position) for _, m in a}
    common = sum(tuple(m.position) in seen for _, m in b)
    if same:
        assert common > 100
    else:
        assert common == 0


def test_status_counts_steps_limits_and_stalls(start_node, listener, tmp_path):
    import os
    import signal
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states', qos=1000)
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    # Limits a few mrad wide: the sine drives every link past them.
    path = tmp_path / 'limits.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'rate_hz': 1000.0, 'diagnostics_period': 0.2,
        'position_lower_limit': [-0.001] * 6, 'position_upper_limit': [0.001] * 6}}}))
    started = time.monotonic()
    node = start_node('sim_node', '--ros-args', '--params-file', str(path))
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)

    def status():
        found = [s for _, a in diagnostics for s in a.status if s.name == 'sim_node: input']
        return {kv.key: int(kv.value) for kv in found[-1].values} if found else None

    assert listener.spin_until(lambda: status() and status()['limit_violations'] > 500, 30.0)
    # Steps skipped before the stall depend on the machine keeping 1 kHz: counted, not assumed 0.
    skipped_before = status()['skipped_steps']
    # A stall longer than 1000 steps (1.5 s at 1 kHz, the process stopped): skipped, counted.
    os.kill(node.process.pid, signal.SIGSTOP)
    time.sleep(1.5)
    os.kill(node.process.pid, signal.SIGCONT)
    assert listener.spin_until(lambda: status()['skipped_steps'] >= skipped_before + 500, 10.0)
    counts = status()
    # Every model step is either published or skipped, never lost.
    assert counts['model_steps'] == counts['published_states'] + counts['skipped_steps']
    assert counts['published_states'] > 0
    assert counts['received_commands'] == counts['accepted_commands'] == 0
    # Thousands of violating steps, but the warning is throttled to one per 5 s.
    elapsed = time.monotonic() - started
    assert node.stop() == 0
    assert 'stalled for' in node.stderr
    warnings = node.stderr.count('link position outside the joint limits')
    assert counts['limit_violations'] > 500
    assert 1 <= warnings <= 1 + elapsed / 5.0
