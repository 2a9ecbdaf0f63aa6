"""Vibration monitoring end to end: sim_node and monitor_node as real processes over DDS."""

import csv
import math

from crb_stability.model import analyze, Stream
from crb_stability.params import load_robot_params, read_params_file, RobotParams
import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros

STARTUP_TIMEOUT_S = 20.0
STALE = b'\x03'
#: A stiffer arm: a 10 Hz flexible mode per joint (S = I (2 pi 10)^2), moving and stopping.
STIFF = {'voltage_profile': 'stop_and_go', 'voltage_frequency': 0.2,
         'vibration.rate_hz': 2.0, 'vibration.window': 4.0, 'vibration.min_frequency': 1.0}


def _stiff_file(tmp_path, **extra):
    inertia = np.array(read_params_file(None)['inertia_without_payload'])
    values = dict(STIFF, joint_stiffness=[float(v) for v in inertia * (2 * math.pi * 10) ** 2],
                  **extra)
    path = tmp_path / 'stiff.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    return path, values


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def test_a_stiff_arm_rings_down_on_vibration_and_diagnostics(start_node, listener, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray
    params, values = _stiff_file(tmp_path)
    arrays = listener.subscribe(DiagnosticArray, 'vibration', qos=100)
    frequencies = listener.subscribe(Float64MultiArray, 'vibration_frequencies', qos=100)
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    start_node('sim_node', '--ros-args', '--params-file', str(params), '-p', 'rate_hz:=250.0')
    monitor = start_node('monitor_node', '--ros-args', '--params-file', str(params))
    robot = RobotParams.from_values(dict(read_params_file(None), **values))
    model = analyze(robot)
    truth = model.natural_frequency / (2 * math.pi)

    def ringdown():
        return [a for _, a in arrays
                if _values(a.status[0]).get('estimate') == 'ringdown']

    assert listener.spin_until(lambda: len(ringdown()) >= 3, STARTUP_TIMEOUT_S + 30.0)
    array = ringdown()[-1]
    assert [s.name for s in array.status] == list(robot.joint_names)
    status = array.status[0]
    found = _values(status)
    assert status.level == b'\x00' and status.message.startswith('decaying oscillation at')
    assert found['cause'] == 'mechanical'             # the applied voltage had stopped
    assert float(found['frequency']) == pytest.approx(truth[0], rel=0.01)
    assert float(found['frequency_low']) < float(found['frequency']) < \
        float(found['frequency_high'])
    assert float(found['damping_ratio']) == pytest.approx(model.damping_ratio[0], rel=0.1)
    assert float(found['cycles']) >= 3 and float(found['amplitude']) > 0
    assert float(found['model_natural_frequency']) == pytest.approx(truth[0], rel=1e-12)
    assert float(found['model_damping_ratio']) == pytest.approx(model.damping_ratio[0],
                                                                rel=1e-12)
    assert set(found) == {'cause', 'estimate', 'model_natural_frequency', 'model_damping_ratio'}\
        | {f'{key}{end}' for key in ('frequency', 'damping_ratio', 'amplitude', 'cycles')
           for end in ('', '_low', '_high')}
    # vibration_frequencies comes with each array: one frequency per joint.
    assert listener.spin_until(lambda: frequencies, 5.0)
    layout = frequencies[-1][1].layout.dim[0]
    assert (layout.label, layout.size) == ('joints', 6)
    # /diagnostics: the same statuses, named 'monitor_node: joint_1 vibration'.

    def vibration_statuses():
        for _, a in reversed(diagnostics):
            named = [s for s in a.status if s.name.endswith(' vibration')]
            if named:
                return named
        return []

    assert listener.spin_until(vibration_statuses, 5.0)
    assert [s.name for s in vibration_statuses()] == [f'monitor_node: {j} vibration'
                                                      for j in robot.joint_names]
    # The default estimation window (0.1 s) leaves the 10 Hz modes outside the band where the
    # acceleration is true (config/stiff_arm.yaml sets 0.05 s, degree 4): said once.
    assert monitor.stop() == 0
    said = [line for line in monitor.stderr.splitlines() if 'the acceleration is true' in line]
    assert len(said) == 1 and 'up to 1.15 Hz' in said[0] and 'joint_1 10' in said[0], said
    # At 250 Hz the window of degree 2 for joint_4's 10.9 Hz (0.0105 s) cannot hold 4 samples.
    assert 'set estimation_polyorder 4 and estimation_window to at most 0.055 s' in said[0]


def test_sim_node_publishes_the_voltage_it_applies_stamped_as_the_states(start_node, listener):
    """applied_voltages: effort = the voltage of the step (a constant 3 V here), same stamps."""
    from sensor_msgs.msg import JointState
    applied = listener.subscribe(JointState, 'applied_voltages', qos=100)
    joints = listener.subscribe(JointState, 'joint_states', qos=100)
    start_node('sim_node', '--ros-args', '-p', 'voltage_profile:=constant', '-p',
               'voltage_amplitude:=[3.0, 3.0, 3.0, 3.0, 3.0, 3.0]')
    assert listener.spin_until(lambda: len(applied) >= 20 and len(joints) >= 20,
                               STARTUP_TIMEOUT_S)
    message = applied[-1][1]
    assert list(message.name) == list(load_robot_params().joint_names)
    assert list(message.effort) == [3.0] * 6
    assert len(message.position) == len(message.velocity) == 0

    def stamp(m):
        return (m.header.stamp.sec, m.header.stamp.nanosec)

    assert {stamp(m) for _, m in applied[-10:]} <= {stamp(m) for _, m in joints}


def test_without_joint_states_vibration_goes_stale_as_the_grades(start_node, listener,
                                                                 tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    params, _ = _stiff_file(tmp_path)
    arrays = listener.subscribe(DiagnosticArray, 'vibration', qos=100)
    sim = start_node('sim_node', '--ros-args', '--params-file', str(params))
    start_node('monitor_node', '--ros-args', '--params-file', str(params))
    assert listener.spin_until(lambda: any(s.level != STALE for _, a in arrays
                                           for s in a.status), STARTUP_TIMEOUT_S + 10.0)
    sim.stop()
    arrays.clear()
    assert listener.spin_until(lambda: arrays and all(
        s.level == STALE and s.message.startswith('no valid data for')
        for s in arrays[-1][1].status), 10.0)
    keys = {kv.key for kv in arrays[-1][1].status[0].values}
    assert keys == {'cause', 'estimate', 'model_natural_frequency', 'model_damping_ratio'}


def test_vibration_is_switched_and_validated_at_runtime(start_node, listener, tmp_path):
    """vibration.enabled off stops vibration (grades go on), a bad band is refused, on again."""
    from diagnostic_msgs.msg import DiagnosticArray
    params, _ = _stiff_file(tmp_path)
    arrays = listener.subscribe(DiagnosticArray, 'vibration', qos=100)
    grades = listener.subscribe(DiagnosticArray, 'stability', qos=100)
    start_node('sim_node', '--ros-args', '--params-file', str(params), '-p', 'rate_hz:=250.0')
    start_node('monitor_node', '--ros-args', '--params-file', str(params))

    def mechanical():
        return arrays and _values(arrays[-1][1].status[0])['cause'] == 'mechanical'

    assert listener.spin_until(mechanical, STARTUP_TIMEOUT_S + 20.0)
    result, = listener.set_parameters('/monitor_node', **{'vibration.enabled': False})
    assert result.successful
    listener.spin_for(0.5)                    # what was on its way before the change
    arrays.clear()
    grades.clear()
    listener.spin_for(3.0)
    assert not arrays and len(grades) >= 10
    bad, = listener.set_parameters('/monitor_node', **{'vibration.window': 1.0})
    assert not bad.successful and "'vibration.window'" in bad.reason
    result, = listener.set_parameters('/monitor_node', **{'vibration.enabled': True})
    assert result.successful
    # Windows start afresh (the lowest octave waits for its 3 cycles again, and says so), and
    # the command is heard again: a ringdown after a stop is mechanical, not unknown.
    assert listener.spin_until(lambda: arrays and (
        arrays[-1][1].status[0].level == STALE
        or '(3 cycles of 1 Hz need 3 s)' in arrays[-1][1].status[0].message), 5.0)
    assert listener.spin_until(mechanical, 20.0)


def test_the_replayed_recording_gives_the_analysers_vibration(start_node, listener, tmp_path):
    """The same stream live through DDS and offline from the bag: the same estimates."""
    from crb_stability.analyze import analyze as analyze_recording
    from crb_stability.monitor import MONITOR_PARAMETERS
    from crb_stability.params import resolve
    from crb_stability.recording import write_stream
    from diagnostic_msgs.msg import DiagnosticArray
    from rosbags.highlevel import AnyReader
    from sensor_msgs.msg import JointState
    params, values = _stiff_file(tmp_path)
    stream = Stream(dict(read_params_file(None), **values), 100.0, 7.0, seed=4)
    names = list(load_robot_params().joint_names)
    bag = tmp_path / 'recording'
    write_stream(bag, 'mcap', stream, names, applied_voltages=True)
    resolved = resolve(dict(read_params_file(None), **values), MONITOR_PARAMETERS)
    analyze_recording([bag], resolved, out_dir=tmp_path, progress=False)
    with open(tmp_path / 'vibration.csv', encoding='utf-8') as handle:
        offline = {}
        for row in csv.DictReader(handle):
            offline.setdefault(row['stamp'], {})[row['joint']] = row
    assert len(offline) == 14                         # 2 Hz over 7 s
    arrays = listener.subscribe(DiagnosticArray, 'vibration', qos=100)
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    publishers = {topic: listener.node.create_publisher(JointState, topic, 100)
                  for topic in ('joint_states', 'motor_states', 'applied_voltages')}
    start_node('monitor_node', '--ros-args', '--params-file', str(params), '-p',
               'diagnostics_period:=0.2')
    assert listener.wait_for_subscribers(*publishers.values())
    # Every topic heard before the replay (the monitor may match a publisher after this side
    # does): warm-up states 100 s before the recording, whose gap then restarts the windows.
    link, motor = stream.joint_states(), stream.motor_states()

    def state(stamp_ns, position, velocity, effort):
        message = JointState(name=names, position=list(position), velocity=list(velocity),
                             effort=list(effort))
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, 10 ** 9)
        return message

    def heard_all():
        for _, array in reversed(diagnostics):
            for status in array.status:
                if status.name == 'monitor_node: input':
                    counts = _values(status)
                    return all(int(counts[f'received_{t}']) > 0
                               for t in ('joint_states', 'motor_states', 'command_states'))
        return False

    warm = int(stream.stamps_ns[0]) - 100 * 10 ** 9
    for k in range(2000):
        if heard_all():
            break
        stamp = warm + k * 10 ** 7
        moving = 1e-6 * (k + 1)                 # values that change: never frozen
        publishers['motor_states'].publish(state(stamp, motor[0][0] + moving, motor[1][0],
                                                 motor[2][0]))
        publishers['joint_states'].publish(state(stamp, link[0][0] + moving, link[1][0],
                                                 link[2][0]))
        publishers['applied_voltages'].publish(state(stamp, [], [], stream.voltages[0]))
        listener.spin_for(0.01)
    assert heard_all()
    listener.spin_for(0.3)
    arrays.clear()
    with AnyReader([bag]) as reader:
        recorded = [(c.topic.lstrip('/'), raw) for c, _, raw in reader.messages()]
    listener.replay(publishers, recorded, 0.0035)
    last = max(offline)
    listener.spin_until(lambda: last in listener.by_stamp(arrays), 10.0)
    live = listener.by_stamp(arrays)
    common = sorted(set(live) & set(offline))
    assert len(common) == 14
    compared = 0
    for stamp in common:
        for status in live[stamp].status:
            row = offline[stamp][status.name]
            found = _values(status)
            assert {b'\x00': 'ok', b'\x01': 'warn', b'\x02': 'error',
                    b'\x03': 'stale'}[status.level] == row['level']
            assert found['cause'] == row['cause']
            if row['frequency']:
                for key in ('frequency', 'damping_ratio', 'amplitude', 'cycles'):
                    if row[key]:
                        assert float(found[key]) == pytest.approx(float(row[key]), rel=1e-9)
                    else:                   # a value the data cannot support: left out
                        assert key not in found
                compared += 1
    assert compared >= 6 * 4
