"""sim_node as the twin of a URDF arm (the packaged CRB 15000), a real process over DDS."""

from pathlib import Path

from crb_stability.model import ArmDescription
from crb_stability.params import read_params_file, read_params_files
import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parent.parent / 'config'
STARTUP_TIMEOUT_S = 20.0
POSE = [0.3, 0.2, -0.5, 0.1, 0.4, 0.0]
URDF = (CONFIG / 'crb15000.urdf').read_text()


def twin_file(tmp_path, **overrides):
    """Write the CRB 15000 URDF arm's parameters, held still and noiseless, to a params file."""
    values = {'robot_description': URDF, 'rate_hz': 250.0, 'sensor_noise_std': 0.0,
              'voltage_profile': 'constant', 'voltage_amplitude': [0.0] * 6,
              'initial_position': POSE, 'diagnostics_period': 0.2}
    values.update(overrides)
    path = tmp_path / 'twin.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    return path


def start_twin(start_node, tmp_path, **overrides):
    return start_node('sim_node', '--ros-args', '--params-file', str(CONFIG / 'crb15000.yaml'),
                      '--params-file', str(CONFIG / 'crb15000_urdf.yaml'), '--params-file',
                      str(twin_file(tmp_path, **overrides)))


def input_status(diagnostics):
    found = [s for _, a in diagnostics for s in a.status if s.name == 'sim_node: input']
    return found[-1] if found else None


def counts(diagnostics):
    status = input_status(diagnostics)
    return {kv.key: int(kv.value) for kv in status.values} if status else {}


def test_the_twin_starts_at_rest_at_its_initial_position_and_holds_it(start_node, listener,
                                                                      tmp_path):
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    motors = listener.subscribe(JointState, 'motor_states')
    # the URDF on the command line, as the README gives it: rcl reads it as one YAML string
    start_node('sim_node', '--ros-args', '--params-file', str(CONFIG / 'crb15000.yaml'),
               '--params-file', str(CONFIG / 'crb15000_urdf.yaml'), '--params-file',
               str(twin_file(tmp_path, robot_description='')), '-p', f'robot_description:={URDF}')
    assert listener.spin_until(lambda: joints and motors, STARTUP_TIMEOUT_S)
    assert listener.collect(joints, 200)
    gravity = ArmDescription.from_urdf(URDF).gravity_torque(np.array(POSE))
    stiffness = np.array(read_params_file(CONFIG / 'crb15000_urdf.yaml')['joint_stiffness'])
    for _, message in joints:
        np.testing.assert_allclose(message.position, POSE, atol=1e-9)
        np.testing.assert_allclose(message.velocity, 0.0, atol=1e-9)
        # the spring's torque on the link holds it up: ros2_control's effort, g(q) at rest
        np.testing.assert_allclose(message.effort, gravity, rtol=1e-6, atol=1e-9)
    motor = motors[-1][1]
    np.testing.assert_allclose(np.array(motor.position) - POSE, gravity / stiffness, rtol=1e-6,
                               atol=1e-12)


def test_joint_commands_move_it_and_bad_ones_are_counted(start_node, listener, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    publisher = listener.node.create_publisher(JointState, 'joint_commands', 10)
    start_twin(start_node, tmp_path)
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(publisher)
    for names, positions in ((['joint_9'], [0.1]), (['joint_2'], [9.0]),
                             (['joint_2', 'joint_3'], [0.1])):
        publisher.publish(JointState(name=names, position=positions))
    # joint_3's NaN keeps its target: only joint_2 goes to 0.45
    publisher.publish(JointState(name=['joint_3', 'joint_2'], position=[float('nan'), 0.45]))
    target = np.array(POSE)
    target[1] = 0.45
    assert listener.spin_until(
        lambda: np.abs(np.array(joints[-1][1].position) - target).max() < 1e-4, 20.0)
    assert listener.spin_until(lambda: counts(diagnostics).get('accepted_joint_commands'), 5.0)
    found = counts(diagnostics)
    assert found['received_joint_commands'] == 4 and found['accepted_joint_commands'] == 1
    assert (found['rejected_joint_commands_unknown_joint'],
            found['rejected_joint_commands_outside_limits'],
            found['rejected_joint_commands_length_mismatch']) == (1, 1, 1)


def test_a_voltage_the_armature_limit_clamps_is_counted_and_warned(start_node, listener,
                                                                   tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    publisher = listener.node.create_publisher(JointState, 'joint_commands', 10)
    # 50 V holds the pose (joint_2 needs g_2 / b_2 = 42 V), not a move of a radian
    node = start_twin(start_node, tmp_path, armature_voltage_max=50.0)
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)
    assert listener.spin_until(lambda: input_status(diagnostics), 5.0)
    assert input_status(diagnostics).level == DiagnosticStatus.OK
    assert counts(diagnostics)['saturated_samples'] == 0
    assert listener.wait_for_subscribers(publisher)
    publisher.publish(JointState(name=['joint_2'], position=[1.2]))
    assert listener.spin_until(lambda: counts(diagnostics)['saturated_samples'] > 10, 10.0)
    assert listener.spin_until(lambda: input_status(diagnostics).level == DiagnosticStatus.WARN
                               and 'saturated' in input_status(diagnostics).message, 5.0)
    node.stop()
    assert 'armature voltage saturated at +/-50 V on joint_2' in node.stderr


def test_a_twin_that_cannot_hold_itself_does_not_start(start_node, tmp_path):
    import re
    node = start_node('sim_node', '--ros-args', '--params-file', str(CONFIG / 'crb15000.yaml'),
                      '--params-file', str(twin_file(tmp_path)))
    code, _, err = node.wait(timeout=30)
    assert code != 0
    assert "invalid parameter 'joint_stiffness'" in err and 'config/crb15000_urdf.yaml' in err
    assert re.search(r'joint_\d would sag -?[\d.]+ rad under gravity', err)


def test_a_urdf_without_inertials_does_not_start(start_node, tmp_path):
    import re
    bare = re.sub(r'<inertial>.*?</inertial>', '', URDF, flags=re.S)
    node = start_twin(start_node, tmp_path, robot_description=bare)
    code, _, err = node.wait(timeout=30)
    assert code != 0
    assert "invalid parameter 'robot_description'" in err and 'move no mass' in err


def test_the_twin_takes_its_urdf_from_a_topic(start_node, listener, tmp_path):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    joints = listener.subscribe(JointState, 'joint_states')
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    publisher = listener.node.create_publisher(String, '/robot_description', latched)
    publisher.publish(String(data=URDF))            # before the node: it takes the last one
    values = read_params_files([CONFIG / 'crb15000.yaml', CONFIG / 'crb15000_urdf.yaml'])
    node = start_twin(start_node, tmp_path, robot_description='',
                      robot_description_topic='/robot_description')
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)
    gravity = ArmDescription.from_urdf(URDF).gravity_torque(np.array(POSE))
    np.testing.assert_allclose(joints[-1][1].effort, gravity, rtol=1e-6, atol=1e-9)
    node.stop()
    assert 'robot_description taken from /robot_description' in node.stderr
    assert values['joint_names'] == list(joints[-1][1].name)


def test_a_released_step_rings_in_the_published_states_at_the_poses_modes(
        start_node, listener, tmp_path):
    from crb_stability.model import twin_of
    from sensor_msgs.msg import JointState
    from test_twin import esprit
    joints = listener.subscribe(JointState, 'joint_states', qos=5000)
    volts = listener.subscribe(JointState, 'applied_voltages', qos=5000)
    # 10 V on every joint from 8 s (after discovery, however slow): the arm steps to a new pose
    # and rings down there
    start_twin(start_node, tmp_path, rate_hz=250.0, voltage_profile='step', step_time=8.0,
               voltage_amplitude=[10.0] * 6, sensor_noise_std=1e-5)
    assert listener.spin_until(lambda: joints and volts, STARTUP_TIMEOUT_S)

    def seconds(message):
        return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9

    found = []                                   # the step's stamp, once seen

    def stepped():
        """Return whether the states run 3.5 s past the first sample with the step's voltage."""
        while not found and len(volts) > 1:
            _, message = volts.pop(1)
            if np.abs(np.array(message.effort) - np.array(volts[0][1].effort)).max() > 5.0:
                found.append(seconds(message))
        return bool(found) and seconds(joints[-1][1]) > found[0] + 3.5

    assert listener.spin_until(stepped, 30.0)
    start = found[0]
    rows = sorted((seconds(m), m.position) for _, m in joints
                  if start + 0.01 <= seconds(m) <= start + 3.0)
    times, after = np.array([t for t, _ in rows]), np.array([p for _, p in rows])
    assert np.allclose(np.diff(times), 4e-3, atol=1e-6)          # every sample, none lost
    values = read_params_files([CONFIG / 'crb15000.yaml', CONFIG / 'crb15000_urdf.yaml',
                                twin_file(tmp_path)])
    twin = twin_of(values, ArmDescription.from_urdf(URDF))
    frequencies, ratios = twin.modes(np.array(joints[-1][1].position))
    measured = np.abs(esprit((after - after.mean(0)) * 1e3, 4 * 6 - 2, 4e-3)) / (2 * np.pi)
    # the modes that ring for a second or more (decay rate zeta omega <= 2 1/s; a 10 Hz mode at
    # zeta 0.15 is gone in 0.3 s, under the noise): the controller's 2.2 Hz one here
    ringing = frequencies[ratios * 2 * np.pi * frequencies <= 2.0]
    assert ringing.size >= 1
    for frequency in ringing:
        assert np.abs(measured - frequency).min() <= 0.01 * frequency, (frequency, measured)


def test_the_monitor_grades_the_twins_inertia_and_reads_its_mode(start_node, listener,
                                                                 tmp_path):
    from crb_stability.model import twin_of
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states', qos=100)
    stability = listener.subscribe(DiagnosticArray, 'stability', qos=100)
    vibration = listener.subscribe(DiagnosticArray, 'vibration', qos=100)
    volts = listener.subscribe(JointState, 'applied_voltages', qos=1000)
    # held still, then a 20 V step on joints 1 and 2 at 8 s (after discovery, however slow):
    # the arm rings down at a new pose
    changes = dict(voltage_profile='step', step_time=8.0,
                   voltage_amplitude=[20.0, 20.0] + [0.0] * 4, sensor_noise_std=1e-5,
                   stability_rate_hz=5.0,
                   **{'vibration.rate_hz': 2.0, 'vibration.window': 4.0,
                      'vibration.min_frequency': 1.0})
    start_twin(start_node, tmp_path, **changes)
    monitor = start_node('monitor_node', '--ros-args', '--params-file',
                         str(CONFIG / 'crb15000.yaml'), '--params-file',
                         str(CONFIG / 'crb15000_urdf.yaml'), '--params-file',
                         str(twin_file(tmp_path, **changes)))

    def graded():
        return [a for _, a in stability
                if all('moment_of_inertia' in {kv.key for kv in s.values} for s in a.status)]

    def as_of(array):
        """Return the joint states received with stamps up to ``array``'s."""
        stamp = (array.header.stamp.sec, array.header.stamp.nanosec)
        return [m for _, m in joints if (m.header.stamp.sec, m.header.stamp.nanosec) <= stamp]

    assert listener.spin_until(lambda: graded() and as_of(graded()[-1]),
                               STARTUP_TIMEOUT_S + 10.0)
    description = ArmDescription.from_urdf(URDF)
    # M_ii at the published pose: the newest joint state as of the array's stamp
    array = graded()[-1]
    inertia = [float({kv.key: kv.value for kv in s.values}['moment_of_inertia'])
               for s in array.status]
    # one of the newest poses before it (the monitor's newest used; the noise moves M_ii 5e-6)
    poses = np.array([m.position for m in as_of(array)[-20:]])
    error = np.abs(description.moment_of_inertia(poses) / inertia - 1).max(axis=1)
    assert error.min() < 1e-9, error

    def seconds(message):
        return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9

    steps = []                                   # the voltage's jump, once seen

    def estimated():
        """Return joint_2's estimates 2.5 s or more after the step, as {key: value}."""
        while not steps and len(volts) > 1:      # each message looked at once
            _, message = volts.pop(1)
            if abs(message.effort[1] - volts[0][1].effort[1]) > 10.0:
                steps.append(seconds(message))
        found = [{kv.key: kv.value for kv in a.status[1].values} for _, a in vibration
                 if steps and seconds(a) >= steps[0] + 2.5]
        return [f for f in found if f.get('frequency')]

    assert listener.spin_until(lambda: len(estimated()) >= 1, 40.0)
    found = estimated()[0]
    values = read_params_files([CONFIG / 'crb15000.yaml', CONFIG / 'crb15000_urdf.yaml',
                                twin_file(tmp_path, **changes)])
    twin = twin_of(values, description)
    frequencies, ratios = twin.modes(np.array(joints[-1][1].position))
    nearest = np.argmin(np.abs(frequencies - float(found['frequency'])))
    assert ratios[nearest] < 0.2
    # the mode of the pose it rings at (2.23 Hz, zeta 0.10 there); what a 90 % interval holds
    # is measured in bench/ (doc/vibration.md), not asserted on one run
    assert float(found['damping_ratio']) == pytest.approx(ratios[nearest], rel=0.1), estimated()
    assert float(found['frequency']) == pytest.approx(frequencies[nearest], rel=0.01)
    # the modal analysis (the acceleration band's advice, /diagnostics) is of the URDF's
    # inertias: joint_1's 10 Hz mode at q = 0, not the 60 Hz of Table 5's link tubes
    monitor.stop()
    said = [line for line in monitor.stderr.splitlines() if "below the model's mode" in line]
    assert said and 'joint_1 10 Hz, joint_2 10 Hz' in said[0] and '60.4' not in said[0], said


def test_a_payload_set_at_runtime_loads_the_twin_and_one_too_heavy_is_refused(
        start_node, listener, tmp_path):
    from crb_stability.model import Payload
    from sensor_msgs.msg import JointState
    joints = listener.subscribe(JointState, 'joint_states')
    start_twin(start_node, tmp_path, payload_center_of_mass=[0.0, 0.0, 0.05])
    assert listener.spin_until(lambda: joints, STARTUP_TIMEOUT_S)
    assert listener.set_parameters('sim_node', payload_attached=True)[0].successful
    refused = listener.set_parameters('sim_node', payload_mass=500.0)[0]
    assert not refused.successful
    assert "invalid parameter 'payload_mass': 500 kg on tool0 cannot be held" in refused.reason
    assert listener.set_parameters('sim_node', payload_mass=5.0)[0].successful
    # it sags, rings and settles back at its target, the spring now holding the payload too
    loaded = ArmDescription.from_urdf(URDF).with_payload(Payload(5.0, (0.0, 0.0, 0.05)))
    gravity = loaded.gravity_torque(np.array(POSE))
    assert listener.spin_until(
        lambda: np.abs(np.array(joints[-1][1].effort) - gravity).max() < 1e-6
        and np.abs(np.array(joints[-1][1].position) - POSE).max() < 1e-7, 20.0)
