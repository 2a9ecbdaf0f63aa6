"""sim_node + monitor_node as real processes: /stability end to end over DDS."""

import math
from pathlib import Path
import struct
import time

from conftest import most_common_step_ns, stamp_ns
from crb_stability.params import load_robot_params, read_params_file
import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros

STARTUP_TIMEOUT_S = 20.0
#: How to start monitor_node on each executor: its own LeanExecutor, rclpy's EventsExecutor.
EXECUTORS = {'lean': ('monitor_node',), 'events': ('bench.events', 'monitor_node')}
KEYS = ['grade', 'score', 'index', 'acceleration', 'deflection', 'moment_of_inertia']
LEVELS = {'high': b'\x00', 'medium': b'\x01', 'low': b'\x02'}
STALE = b'\x03'


def _params_file(tmp_path, **values):
    path = tmp_path / 'monitor.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    return str(path)


def _graded(array):
    return all(status.level != STALE for status in array.status)


def test_stability_reports_every_joint_with_all_keys(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    # A deep queue: every joint state the monitor saw must reach this listener too.
    joints = listener.subscribe(JointState, 'joint_states', qos=1000)
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    sim = start_node('sim_node')
    monitor = start_node('monitor_node')
    # Discovery is per pair of processes: wait until this listener hears the simulator too.
    assert listener.spin_until(lambda: joints and arrays and _graded(arrays[-1][1]),
                               STARTUP_TIMEOUT_S)
    # 10 Hz out of 100 Hz in: the arrays' stamps (of the newest joint state used) step by
    # ten joint states on average. Each stamp trails its tick by how late the newest joint state
    # is, so single steps vary by a joint state or two on a loaded machine; over 40 steps the
    # mean is 100 ms to within half a joint state unless those lags differ by 200 ms.
    assert listener.collect(arrays, 41)
    stamps = [stamp_ns(m) for _, m in arrays[:41]]
    assert round((stamps[-1] - stamps[0]) / 40 / 10_000_000) * 10_000_000 == 100_000_000
    robot = load_robot_params()
    joint_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in joints}
    # Stamped from the first joint state this listener heard on (it may match the simulator
    # after the monitor does).
    first = min(joint_stamps)
    graded = [m for _, m in arrays if _graded(m)
              and (m.header.stamp.sec, m.header.stamp.nanosec) >= first]
    assert len(graded) >= 10
    for array in graded:
        assert [s.name for s in array.status] == list(robot.joint_names)
        assert (array.header.stamp.sec, array.header.stamp.nanosec) in joint_stamps
        for status, inertia in zip(array.status, robot.inertia_without_payload):
            values = {kv.key: kv.value for kv in status.values}
            assert list(values) == KEYS
            assert status.hardware_id == 'ABB CRB 15000'
            assert status.level == LEVELS[values['grade']]
            assert values['grade'] in status.message
            assert 0.0 <= float(values['score']) <= 1.0
            assert float(values['moment_of_inertia']) == inertia
            assert float(values['acceleration']) >= 0 and float(values['deflection']) >= 0
    # The same statuses, named as diagnostic_updater does, and the node's input status.

    def monitor_arrays():
        return [a for _, a in diagnostics if a.status[0].name.startswith('monitor_node')]

    assert listener.spin_until(monitor_arrays, 5.0)
    names = [s.name for s in monitor_arrays()[-1].status]
    assert names == ([f'monitor_node: {j}' for j in robot.joint_names]
                     + [f'monitor_node: {j} vibration' for j in robot.joint_names]
                     + ['monitor_node: input'])
    # Clean input from the simulator: the input status is OK.
    status = monitor_arrays()[-1].status[-1]
    assert (status.level, status.message) == (b'\x00', 'all input valid'), status.values
    counts = {kv.key: kv.value for kv in status.values}
    assert all(counts[f'rejected_{r}'] == '0'
               for r in ('length_mismatch', 'non_finite', 'malformed', 'stamp_not_increasing'))
    # Ctrl-C (SIGINT): both stop cleanly, exit status 0, no traceback.
    for node in (monitor, sim):
        assert node.stop() == 0 and 'Traceback' not in node.stderr, node.stderr


def test_stale_before_data_then_when_the_simulator_dies_and_back_when_it_restarts(
        start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    start_node('monitor_node')
    assert listener.spin_until(lambda: arrays, STARTUP_TIMEOUT_S)
    assert all(s.level == STALE for s in arrays[-1][1].status)
    sim = start_node('sim_node')
    assert listener.spin_until(lambda: _graded(arrays[-1][1]), STARTUP_TIMEOUT_S)
    sim.process.kill()
    stale_timeout = read_params_file(None)['stale_timeout']

    def all_stale():
        return all(s.level == STALE for s in arrays[-1][1].status)

    # No wall-clock deadline (a loaded machine delays everything): the statuses turn STALE
    # and say for how long there was no data, at least stale_timeout.
    assert listener.spin_until(all_stale, 60.0)
    for status in arrays[-1][1].status:
        assert [(kv.key, kv.value) for kv in status.values] == [('grade', 'stale')]
        assert float(status.message.split('no valid data for ')[1].split(' s')[0]) \
            >= stale_timeout
    start_node('sim_node')
    assert listener.spin_until(lambda: _graded(arrays[-1][1]), STARTUP_TIMEOUT_S)


def test_rate_zero_gives_one_array_per_joint_state(start_node, listener, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=1000)
    joints = listener.subscribe(JointState, 'joint_states', qos=1000)
    start_node('sim_node')
    start_node('monitor_node', '--ros-args', '--params-file',
               _params_file(tmp_path, stability_rate_hz=0))
    assert listener.spin_until(lambda: joints and arrays and _graded(arrays[-1][1]),
                               STARTUP_TIMEOUT_S)
    joints.clear()
    assert listener.collect(arrays, 200)
    # One array per joint state: stamped with that joint state's stamp, so the stamps step
    # by one joint-state period (a watchdog array repeats the newest stamp: step 0).
    joint_stamps = {stamp_ns(m) for _, m in joints}
    graded = [(t, a) for t, a in arrays if _graded(a)]
    # From the first joint state heard after the clear on (arrays before answer earlier ones).
    heard = [a for _, a in graded[:-5] if stamp_ns(a) >= min(joint_stamps)]
    assert len(heard) >= 100 and all(stamp_ns(a) in joint_stamps for a in heard)
    assert most_common_step_ns(graded) == 10_000_000


# Latencies on a loaded 2-core machine: a slow stretch of CI (2026-12-25) read 61 ms held
# against the 25 ms expected, and 32 ms without the hold; the next run reads them again.
@pytest.mark.flaky(reruns=2)
def test_fast_joint_states_wait_input_hold_and_none_is_lost(start_node, listener, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    heard = []                          # (arrival [ns], stamp [ns]) of each /stability array

    def take(raw):                      # raw: this process must not be what delays them
        sec, nanosec = struct.unpack_from('<iI', raw, 4)
        heard.append((time.time_ns(), sec * 1_000_000_000 + nanosec))
    listener.node.create_subscription(DiagnosticArray, 'stability', take, 1000, raw=True)
    path = _params_file(tmp_path, rate_hz=500.0, stability_rate_hz=0, input_hold=0.05)
    start_node('sim_node', '--ros-args', '--params-file', path)
    start_node('monitor_node', '--ros-args', '--params-file', path)
    assert listener.spin_until(lambda: len(heard) > 100, STARTUP_TIMEOUT_S)
    listener.spin_for(2.5)              # the rate is known after two input statuses (1 s)

    def measure():
        listener.spin_for(0.5)
        heard.clear()
        assert listener.spin_until(lambda: len(heard) >= 1000, 30.0)
        stamps = np.array([stamp for _, stamp in heard])
        # None lost: stamps step by the 2 ms period (a watchdog array would repeat one).
        assert set(np.diff(stamps).tolist()) <= {0, 2_000_000}
        return np.median([arrival - stamp for arrival, stamp in heard]) * 1e-9
    held = measure()
    assert held >= 0.015                # 50 ms blocks: an array waits 25 ms on average
    assert listener.set_parameters('monitor_node', input_hold=0.0)[0].successful
    assert measure() < held / 3


def test_rate_override_through_params_file(start_node, listener, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    start_node('monitor_node', '--ros-args', '--params-file',
               _params_file(tmp_path, stability_rate_hz=25.0))
    assert listener.spin_until(lambda: len(arrays) > 5, STARTUP_TIMEOUT_S)
    # Without joint states an array is stamped with the time of its assessment: 40 ms apart
    # at 25 Hz, give or take the timer's jitter.
    assert listener.collect(arrays, 25)
    steps = sorted(stamp_ns(b) - stamp_ns(a) for (_, a), (_, b) in zip(arrays, arrays[1:]))
    assert 20_000_000 <= steps[len(steps) // 2] <= 60_000_000     # the median step


def _rss_bytes(pid):
    """Return a process's resident set size [bytes] (Linux: /proc)."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) * 1024
    raise AssertionError('no VmRSS')


@pytest.mark.parametrize('count, width', [(20_000, 10), (1_023, 1_000)])
def test_a_flood_of_distinct_large_layouts_keeps_the_monitor_within_twice_its_idle_memory(
        start_node, listener, count, width):
    # Issue 31: 274 messages of 480 KB, each a new layout, took the node from 140 MB to about
    # 1 GB, 920 MB after; 20 000 names a message, 30 s, from 149 MB to 995 MB (2026-12-25),
    # although the layouts kept were bounded in bytes. More than MAX_NAMES (1 024) is now
    # malformed before a name is read; as many long names (1 MB a message) are parsed.
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    publisher = listener.node.create_publisher(JointState, 'joint_states', 10)
    monitor = start_node('monitor_node')
    assert listener.spin_until(lambda: len(arrays) >= 3, STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(publisher)
    idle = _rss_bytes(monitor.process.pid)
    names = [f'link_{k:05d}_'.ljust(width, 'x') for k in range(count)]
    values = [0.0] * len(names)
    peak, sent, started = idle, 0, time.monotonic()
    while time.monotonic() - started < 30.0:
        # Each message another layout: its names' order turned by one.
        turn = sent % len(names)
        message = JointState(name=names[turn:] + names[:turn], position=values,
                             velocity=values, effort=values)
        message.header.stamp.sec = 1 + sent
        publisher.publish(message)
        sent += 1
        listener.spin_for(0.05)
        peak = max(peak, _rss_bytes(monitor.process.pid))
    assert sent >= 200 and monitor.alive()
    assert peak <= 2 * idle, (idle, peak)
    arrays.clear()
    assert listener.spin_until(lambda: len(arrays) >= 3, 30.0)    # still publishing
    assert _rss_bytes(monitor.process.pid) <= 2 * idle


def test_malformed_flood_leaves_the_monitor_alive_and_publishing(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    publisher = listener.node.create_publisher(JointState, 'joint_states', 10)
    started = time.monotonic()
    monitor = start_node('monitor_node')
    start_node('sim_node')
    assert listener.spin_until(lambda: arrays and _graded(arrays[-1][1]), STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(publisher)
    names = list(load_robot_params().joint_names)
    rng = np.random.default_rng(5)
    bad = [
        JointState(name=names, position=[0.0] * 5, velocity=[0.0] * 6),
        JointState(name=names[:5] + ['joint_1'], position=[0.0] * 6, velocity=[0.0] * 6),
        JointState(name=names, position=[float('nan')] * 6, velocity=[float('inf')] * 6),
        JointState(name=['nobody'], position=[1.0], velocity=[1.0]),
        JointState(),
    ]
    for k in range(500):
        msg = bad[k % len(bad)]
        msg.header.stamp.sec = int(rng.integers(0, 2 ** 31 - 1))
        publisher.publish(msg)
        if k % 25 == 0:
            listener.spin_for(0.01)
    # Still grading the simulator's joint states after the flood (not stuck STALE).
    arrays.clear()
    assert listener.spin_until(lambda: len(arrays) >= 5 and _graded(arrays[-1][1]), 30.0)
    assert monitor.alive()
    diagnostics.clear()
    assert listener.spin_until(lambda: any(s.name == 'monitor_node: input'
                                           for _, a in diagnostics for s in a.status), 30.0)
    status = [s for _, array in diagnostics for s in array.status
              if s.name == 'monitor_node: input'][-1]
    counts = {kv.key: int(kv.value) for kv in status.values
              if kv.key.startswith(('rejected_', 'received_', 'accepted_'))}
    assert counts['rejected_length_mismatch'] > 0 and counts['rejected_duplicate_names'] > 0
    assert counts['rejected_no_known_joints'] > 0 and counts['rejected_empty_name'] > 0
    assert status.level == b'\x01'
    # Hundreds of rejections, but the warning is throttled to one per 5 s.
    elapsed = time.monotonic() - started
    assert monitor.stop() == 0
    lines = monitor.stderr.count('dropped or skipped input: ')
    assert 1 <= lines <= 1 + elapsed / 5.0, lines


def test_payload_change_at_runtime_switches_the_inertia(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    start_node('sim_node')
    start_node('monitor_node')
    assert listener.spin_until(lambda: arrays and _graded(arrays[-1][1]), STARTUP_TIMEOUT_S)
    result, = listener.set_parameters('/monitor_node', payload_attached=True)
    assert result.successful
    bad, = listener.set_parameters('/monitor_node', **{'fuzzy.rules': ['low -> high']})
    assert not bad.successful and 'fuzzy.rules' in bad.reason
    arrays.clear()
    assert listener.spin_until(lambda: arrays, 2.0)
    inertia = [float({kv.key: kv.value for kv in s.values}['moment_of_inertia'])
               for s in arrays[-1][1].status]
    assert inertia == list(load_robot_params().inertia_at_capacity)


def _joint_diagnostics(diagnostics, robot):
    """Return the newest /diagnostics status of every joint, by joint name."""
    wanted = {f'monitor_node: {j}': j for j in robot.joint_names}
    latest = {}
    for _, array in diagnostics:
        for status in array.status:
            if status.name in wanted:
                latest[wanted[status.name]] = status
    return latest


def test_diagnostics_carry_the_modes_of_the_inertia_case_in_force(
        start_node, listener, tmp_path):
    from crb_stability.model import analyze
    from diagnostic_msgs.msg import DiagnosticArray
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    start_node('monitor_node', '--ros-args', '--params-file',
               _params_file(tmp_path, diagnostics_period=0.2))
    robot = load_robot_params()

    def modes_are(payload):
        expected = analyze(robot, payload_attached=payload)
        latest = _joint_diagnostics(diagnostics, robot)
        if len(latest) != robot.n_joints:
            return False
        for j, name in enumerate(robot.joint_names):
            values = {kv.key: kv.value for kv in latest[name].values}
            hz = float(expected.natural_frequency[j]) / (2 * math.pi)
            if values.get('natural_frequency_hz') != repr(hz):
                return False
            assert values['damping_ratio'] == repr(float(expected.damping_ratio[j]))
            assert values['certified_decay_rate'] == repr(
                float(expected.certified_decay_rate[j]))
        return True

    assert listener.spin_until(lambda: modes_are(False), STARTUP_TIMEOUT_S)
    result, = listener.set_parameters('/monitor_node', payload_attached=True)
    assert result.successful
    assert listener.spin_until(lambda: modes_are(True), 5.0)
    # /stability keeps its contract: no modal keys there.
    assert listener.spin_until(lambda: arrays, 5.0)
    assert all(list({kv.key: kv.value for kv in s.values}) == ['grade']
               for s in arrays[-1][1].status)


@pytest.mark.parametrize('levels', ['auto', 'grades'])
def test_grades_are_diagnostics_levels_only_with_a_design_fitted_to_the_arm(
        start_node, listener, levels):
    # The paper's design grades an arm mostly medium or low in normal motion: as WARN/ERROR on
    # /diagnostics they held a diagnostic_aggregator tree red for good. /stability keeps them.
    from diagnostic_msgs.msg import DiagnosticArray
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    robot = load_robot_params()
    start_node('sim_node')
    start_node('monitor_node', '--ros-args', '-p', 'diagnostics_period:=0.2',
               '-p', f'diagnostics_levels:={levels}')

    def compare():
        latest = _joint_diagnostics(diagnostics, robot)
        if (not arrays or len(latest) != robot.n_joints or not _graded(arrays[-1][1])
                or any(s.level == STALE for s in latest.values())):
            return None
        grades = {s.name: {kv.key: kv.value for kv in s.values}['grade']
                  for s in arrays[-1][1].status}
        if 'stale' in grades.values():
            return None
        return grades, latest

    assert listener.spin_until(lambda: compare() is not None, STARTUP_TIMEOUT_S)
    grades, latest = compare()
    for name, status in latest.items():
        values = {kv.key: kv.value for kv in status.values}
        if levels == 'auto':             # the packaged design: faults, the grade said
            assert status.level == b'\x00' and values['diagnostics_levels'] == 'faults'
            assert status.message.startswith(values['grade'] + ' stability')
        else:
            assert status.level == LEVELS[values['grade']]
            assert 'diagnostics_levels' not in values
    # /stability: its levels are the grades whatever diagnostics_levels says.
    for _, array in arrays[-5:]:
        for status in array.status:
            grade = {kv.key: kv.value for kv in status.values}['grade']
            if grade != 'stale':
                assert status.level == LEVELS[grade]


def test_an_unstable_model_is_an_error_on_diagnostics(start_node, listener, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    robot = load_robot_params()
    # Ct = -20 N m s/rad outweighs the back-EMF damping (3.7-9.4) on every joint.
    node = start_node('monitor_node', '--ros-args', '--params-file', _params_file(
        tmp_path, diagnostics_period=0.2, joint_damping=[-20.0] * robot.n_joints))
    assert listener.spin_until(
        lambda: len(_joint_diagnostics(diagnostics, robot)) == robot.n_joints,
        STARTUP_TIMEOUT_S)
    for status in _joint_diagnostics(diagnostics, robot).values():
        assert status.level == b'\x02'
        assert status.message.startswith('model not asymptotically stable')
        assert 'Ct + k_e' in status.message
    assert node.alive()


def test_invalid_fuzzy_design_in_file_exits_naming_it(start_node, tmp_path):
    node = start_node('monitor_node', '--ros-args', '--params-file',
                      _params_file(tmp_path, **{'fuzzy': {'rules': ['low low huge -> low']}}))
    returncode, _, stderr = node.wait(timeout=30)
    assert returncode == 1 and "'fuzzy.rules'" in stderr and 'unknown term' in stderr


def test_best_effort_publishers_are_heard(start_node, listener):
    from crb_stability.model import FlexibleJointArm
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    joints = listener.node.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)
    motors = listener.node.create_publisher(JointState, 'motor_states', qos_profile_sensor_data)
    start_node('monitor_node')
    assert listener.spin_until(lambda: arrays, STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(joints, motors)
    robot = load_robot_params()
    arm = FlexibleJointArm(robot)
    states = arm.simulate(np.full((400, 6), 6.0), 0.01)
    out = arm.outputs(states, 6.0)
    names = list(robot.joint_names)
    start = listener.node.get_clock().now().nanoseconds
    for k in range(400):
        stamp = start + k * 10_000_000
        for publisher, position, velocity in ((motors, out.motor_position, out.motor_velocity),
                                              (joints, out.link_position, out.link_velocity)):
            msg = JointState(name=names, position=list(position[k]), velocity=list(velocity[k]))
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10 ** 9)
            publisher.publish(msg)
        listener.spin_for(0.01)
        if _graded(arrays[-1][1]):
            break
    assert _graded(arrays[-1][1])


def test_joint_states_before_the_first_motor_state_are_no_rejection(start_node, listener):
    """At start DDS may match joint_states before motor_states: WARN while waiting, then OK."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    joints = listener.node.create_publisher(JointState, 'joint_states', 100)
    start_node('monitor_node')
    assert listener.spin_until(lambda: _input_statuses(diagnostics), STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(joints)
    names = list(load_robot_params().joint_names)
    start = listener.node.get_clock().now().nanoseconds

    def publish(publisher, k):
        msg = JointState(name=names, position=[0.001 * k] * 6, velocity=[0.1] * 6)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(start + k * 10_000_000, 10 ** 9)
        publisher.publish(msg)
        listener.spin_for(0.01)

    def settled(k):
        """Return the values of an input status that has used joint state ``k``, none waiting."""
        stamp_s = (start + k * 10_000_000) * 1e-9
        for status, values in _input_statuses(diagnostics):
            if (values['pending_joint_states'] == '0' and values['last_valid_stamp'] != 'none'
                    and abs(float(values['last_valid_stamp']) - stamp_s) < 1e-3):
                return status, values
        return None

    # Counted from the input status: the monitor may match this publisher a little after this
    # listener matched it, and miss the first messages.
    for k in range(20):
        publish(joints, k)
    assert listener.spin_until(lambda: settled(19), STARTUP_TIMEOUT_S)
    status, values = settled(19)
    assert status.level == b'\x01'
    assert status.message == 'no motor state yet: deflection not updated'
    waited = int(values['accepted_joint_states'])
    assert waited > 0 and values['rejected_no_motor_state'] == '0'
    assert values['unpaired_before_motor_states'] == str(waited)
    # Now motor states come too (each just before its joint state): no rejection, OK.
    motors = listener.node.create_publisher(JointState, 'motor_states', 100)
    assert listener.wait_for_subscribers(motors)
    for k in range(20, 50):
        publish(motors, k)
        publish(joints, k)
    assert listener.spin_until(lambda: settled(49), STARTUP_TIMEOUT_S)
    status, values = settled(49)
    assert (status.level, status.message) == (b'\x00', 'all input valid')
    assert values['rejected_no_motor_state'] == '0'
    assert int(values['accepted_motor_states']) > 0
    # The first pairs may cross on the way (then a joint state came before any motor state).
    pairs = [int(values[key]) for key in ('paired_exact', 'paired_approximate',
                                          'unpaired_before_motor_states')]
    assert sum(pairs) == int(values['accepted_joint_states']) and pairs[2] >= waited


def _input_statuses(diagnostics):
    """Return the monitor's input statuses heard so far, with their values, oldest first."""
    return [(status, {kv.key: kv.value for kv in status.values})
            for _, array in diagnostics for status in array.status
            if status.name == 'monitor_node: input']


# ---- real robots (issue 8): other arms, what drivers publish, offline = live ----------------

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def _publish_stream(listener, publisher, names, positions, velocities, efforts, period,
                    start_ns=None, stop=None):
    """Publish JointStates stamped start + k period, paced at ``period``; spin in between."""
    from sensor_msgs.msg import JointState
    start_ns = listener.node.get_clock().now().nanoseconds if start_ns is None else start_ns
    begin = time.monotonic()
    for k in range(len(positions)):
        msg = JointState(name=list(names), position=list(positions[k]),
                         velocity=list(velocities[k]), effort=list(efforts[k]))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(start_ns + round(k * period * 1e9),
                                                                10 ** 9)
        publisher.publish(msg)
        listener.spin_until(lambda: time.monotonic() - begin >= (k + 1) * period, 1.0)
        if stop is not None and stop():
            break


def _input_status(diagnostics):
    return _input_statuses(diagnostics)[-1][0]


def test_a_seven_joint_arm_with_only_monitoring_parameters(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    scores = listener.subscribe(Float64MultiArray, 'stability_scores')
    publisher = listener.node.create_publisher(JointState, 'joint_states', 10)
    start_node('monitor_node', '--ros-args', '--params-file', str(CONFIG / 'my_robot.yaml'))
    assert listener.spin_until(lambda: arrays, STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(publisher)
    values = read_params_file(CONFIG / 'my_robot.yaml')
    names = values['joint_names']
    steps = 150
    t = np.arange(steps) * 0.01
    positions = np.outer(0.5 * t ** 2, np.ones(7))
    _publish_stream(listener, publisher, names, positions, np.outer(t, np.ones(7)),
                    np.full((steps, 7), 500.0), 0.01)
    assert listener.spin_until(lambda: _graded(arrays[-1][1]), 5.0)
    array = arrays[-1][1]
    assert [s.name for s in array.status] == names
    assert all(s.hardware_id == 'my 7-joint arm' for s in array.status)
    deflection = [float({kv.key: kv.value for kv in s.values}['deflection'])
                  for s in array.status]
    np.testing.assert_allclose(deflection, 500.0 / np.array(values['joint_stiffness'])
                               * np.array(values['link_length']), rtol=1e-9)
    # stability_scores: one score per joint in joint_names order, published with each array.
    assert listener.spin_until(lambda: scores, 2.0)
    latest = scores[-1][1]
    assert latest.layout.dim[0].label == 'joints' and latest.layout.dim[0].size == 7
    assert len(latest.data) == 7


def test_a_missing_per_joint_parameter_of_another_robot_is_named(start_node, tmp_path):
    values = read_params_file(CONFIG / 'my_robot.yaml')
    del values['inertia_at_capacity']
    node = start_node('monitor_node', '--ros-args', '--params-file',
                      _params_file(tmp_path, **values))
    returncode, _, stderr = node.wait(timeout=30)
    assert returncode == 1
    assert "invalid parameter 'inertia_at_capacity': missing; expected a list of finite " \
        'numbers, one per joint' in stderr
    assert 'Traceback' not in stderr


def test_stability_scores_follow_stability(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=100)
    scores = listener.subscribe(Float64MultiArray, 'stability_scores', qos=100)
    start_node('monitor_node')
    assert listener.spin_until(lambda: arrays and scores, STARTUP_TIMEOUT_S)
    assert all(math.isnan(v) for v in scores[-1][1].data)       # STALE: no score
    start_node('sim_node')
    assert listener.spin_until(lambda: _graded(arrays[-1][1]), STARTUP_TIMEOUT_S)
    listener.spin_for(1.0)

    def expected(array):
        return [float({kv.key: kv.value for kv in s.values}.get('score', 'nan'))
                for s in array.status]

    # Published together, in order (the two subscriptions may have matched at different
    # times, so the lists start apart): the arrays' scores, in order, are the score arrays'.
    wanted = [expected(a) for _, a in arrays[-10:-2]]
    got = [list(s.data) for _, s in scores]
    starts = [i for i in range(len(got) - 7)
              if np.array_equal(got[i:i + 8], wanted, equal_nan=True)]
    assert len(starts) == 1, (wanted, got[-12:])


def test_positions_only_frozen_and_slow_streams(start_node, listener, tmp_path):
    """What real drivers publish: no velocities, republished values, 5 Hz."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    publisher = listener.node.create_publisher(JointState, 'joint_states', 10)
    start_node('monitor_node', '--ros-args', '--params-file', _params_file(
        tmp_path, deflection_source='model', frozen_timeout=0.5, diagnostics_period=0.2))
    assert listener.spin_until(lambda: arrays, STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(publisher)
    names = list(load_robot_params().joint_names)
    steps = 60
    t = np.arange(steps) * 0.02
    positions = np.outer(np.sin(t), np.ones(6))
    empty = np.zeros((steps, 0))
    _publish_stream(listener, publisher, names, positions, empty, empty, 0.02)
    assert listener.spin_until(lambda: _graded(arrays[-1][1]), 3.0)
    status = _input_status(diagnostics)
    counts = {kv.key: kv.value for kv in status.values}
    assert counts['rejected_length_mismatch'] == '0'
    assert int(counts['accepted_joint_states']) > 40
    # The source dies, a republisher keeps sending its last values with fresh stamps.
    frozen = np.repeat(positions[-1:], 50, axis=0)
    now = listener.node.get_clock().now().nanoseconds
    _publish_stream(listener, publisher, names, frozen, empty[:50], empty[:50], 0.02, now)
    assert listener.spin_until(lambda: all(s.level == STALE for s in arrays[-1][1].status),
                               2.0)
    assert 'values frozen for' in arrays[-1][1].status[0].message
    listener.spin_for(0.5)
    counts = {kv.key: kv.value for kv in _input_status(diagnostics).values}
    assert int(counts['rejected_frozen']) > 0
    # A 5 Hz stream: the window cannot hold the samples the fit needs; the input status says
    # which window would.
    now = listener.node.get_clock().now().nanoseconds + 10 ** 9
    slow = np.outer(np.arange(12) * 0.1, np.ones(6))
    _publish_stream(listener, publisher, names, slow, empty[:12], empty[:12], 0.2, now)
    listener.spin_for(0.5)
    status = _input_status(diagnostics)
    counts = {kv.key: kv.value for kv in status.values}
    assert status.level == b'\x01'
    assert 'set estimation_window to at least 0.9 s' in status.message
    assert float(counts['observed_rate_hz']) == pytest.approx(5.0)
    assert float(counts['suggested_estimation_window']) == 0.9
    assert 'no acceleration estimate' in arrays[-1][1].status[0].message


@pytest.mark.parametrize('executor', ('lean', 'events'))
def test_a_recording_replayed_over_dds_grades_as_stability_analyze(
        start_node, listener, tmp_path, executor):
    """
    The same stream, live through DDS and offline from the bag: the same scores.

    On the node's LeanExecutor, and on rclpy's EventsExecutor (one callback per message).
    """
    from crb_stability.analyze import analyze
    from crb_stability.monitor import MONITOR_PARAMETERS
    from crb_stability.params import resolve
    from crb_stability.model import Stream
    from crb_stability.recording import write_stream
    from diagnostic_msgs.msg import DiagnosticArray
    from rosbags.highlevel import AnyReader
    from sensor_msgs.msg import JointState
    import csv
    stream = Stream(read_params_file(None), 100.0, 5.0, seed=9)
    names = list(load_robot_params().joint_names)
    bag = tmp_path / 'recording'
    write_stream(bag, 'mcap', stream, names)
    values = resolve(dict(read_params_file(None), stability_rate_hz=0.0), MONITOR_PARAMETERS)
    analyze([bag], values, out_dir=tmp_path, progress=False)
    with open(tmp_path / 'stability.csv', encoding='utf-8') as handle:
        offline = {}
        for row in csv.DictReader(handle):
            offline.setdefault(row['stamp'], {})[row['joint']] = row
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=1000)
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    joints = listener.node.create_publisher(JointState, 'joint_states', 100)
    motors = listener.node.create_publisher(JointState, 'motor_states', 100)
    start_node(*EXECUTORS[executor], '--ros-args', '-p', 'stability_rate_hz:=0.0')
    assert listener.spin_until(lambda: arrays, STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(joints, motors)
    arrays.clear()
    # Replay the recorded bytes in recorded order, paced at half speed.
    publisher = {'/joint_states': joints, '/motor_states': motors}
    with AnyReader([bag]) as reader:
        recorded = [(c.topic, raw) for c, _, raw in reader.messages()]
    listener.replay(publisher, recorded, 0.01)
    listener.spin_until(lambda: len(arrays) >= 500, 5.0)
    listener.spin_for(1.5)
    counts = {kv.key: kv.value for kv in _input_status(diagnostics).values}
    assert counts['received_joint_states'] == counts['received_motor_states'] == '500'
    assert counts['paired_exact'] == '500'
    live = listener.by_stamp(arrays)
    common = sorted(set(live) & set(offline))
    assert len(common) == 500
    # Compared where both graded: a loaded machine may delay the replay by more than
    # stale_timeout (arrival times differ from the bag's), which makes joints STALE live only.
    compared = 0
    for stamp in common:
        for status in live[stamp].status:
            row = offline[stamp][status.name]
            value = {kv.key: kv.value for kv in status.values}
            if row['grade'] != 'stale' and value['grade'] != 'stale':
                assert value['grade'] == row['grade']
                for key in ('score', 'acceleration', 'deflection'):
                    assert float(value[key]) == pytest.approx(float(row[key]), rel=1e-9,
                                                              abs=1e-12)
                compared += 1
    assert compared >= 0.9 * 6 * 500


def test_held_input_on_another_executor_is_queued_and_taken_whole(start_node, listener,
                                                                  tmp_path):
    """
    On EventsExecutor with a rate, callbacks queue the messages and a timer takes them.

    Nothing is lost in the queue: every joint state is received and paired, and the array
    after the last one holds the analyser's estimate at that stamp.
    """
    from crb_stability.analyze import analyze
    from crb_stability.monitor import MONITOR_PARAMETERS
    from crb_stability.params import resolve
    from crb_stability.model import Stream
    from crb_stability.recording import write_stream
    from diagnostic_msgs.msg import DiagnosticArray
    from rosbags.highlevel import AnyReader
    from sensor_msgs.msg import JointState
    import csv
    bag = tmp_path / 'recording'
    write_stream(bag, 'mcap', Stream(read_params_file(None), 100.0, 3.0, seed=4),
                 list(load_robot_params().joint_names))
    values = resolve(dict(read_params_file(None), stability_rate_hz=0.0), MONITOR_PARAMETERS)
    analyze([bag], values, out_dir=tmp_path, progress=False)
    with open(tmp_path / 'stability.csv', encoding='utf-8') as handle:
        rows = list(csv.DictReader(handle))
    last = {row['joint']: row for row in rows if row['stamp'] == rows[-1]['stamp']}
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=100)
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    joints = listener.node.create_publisher(JointState, 'joint_states', 100)
    motors = listener.node.create_publisher(JointState, 'motor_states', 100)
    start_node(*EXECUTORS['events'], '--ros-args', '-p', 'stability_rate_hz:=20.0',
               '-p', 'stale_timeout:=30.0')
    assert listener.spin_until(lambda: arrays, STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(joints, motors)
    publisher = {'/joint_states': joints, '/motor_states': motors}
    with AnyReader([bag]) as reader:
        recorded = [(c.topic, raw) for c, _, raw in reader.messages()]
    diagnostics.clear()
    listener.replay(publisher, recorded, 0.005)
    assert listener.spin_until(
        lambda: f'{arrays[-1][1].header.stamp.sec}.{arrays[-1][1].header.stamp.nanosec:09d}'
        == last['joint_1']['stamp'], 10.0)
    # The input statuses count on until the queue's last messages are in (or one says less).
    listener.spin_until(lambda: _input_statuses(diagnostics) and _input_statuses(
        diagnostics)[-1][1]['received_joint_states'] == '300', 10.0)
    counts = _input_statuses(diagnostics)[-1][1]
    assert counts['received_joint_states'] == counts['received_motor_states'] == '300'
    assert counts['paired_exact'] == '300'
    for status in arrays[-1][1].status:
        value = {kv.key: kv.value for kv in status.values}
        row = last[status.name]
        assert value['grade'] == row['grade'] != 'stale'
        for key in ('score', 'acceleration', 'deflection'):
            assert float(value[key]) == pytest.approx(float(row[key]), rel=1e-9, abs=1e-12)


def test_live_deflection_is_that_of_the_joint_states_own_stamp(start_node, listener):
    """Dual encoders, noise off: /stability's deflection is |link - motor| L of its stamp."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=1000)
    joints = listener.subscribe(JointState, 'joint_states', qos=1000)
    motors = listener.subscribe(JointState, 'motor_states', qos=1000)
    start_node('sim_node', '--ros-args', '-p', 'sensor_noise_std:=0.0')
    # A motor state taken more than motor_state_max_age after its joint state pairs by nearest
    # stamp, by design; a loaded CI machine can stall sim_node or this monitor that long between
    # the two topics, so the wait is set to 2 s here: this test is about the exact partner.
    start_node('monitor_node', '--ros-args', '-p', 'stability_rate_hz:=0.0',
               '-p', 'motor_state_max_age:=2.0')
    assert listener.spin_until(lambda: arrays and _graded(arrays[-1][1]), STARTUP_TIMEOUT_S)
    length = load_robot_params().link_length

    def by_stamp(received):
        return {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in received}

    checked = 0

    def check_all():
        nonlocal checked
        link, motor = by_stamp(joints), by_stamp(motors)
        checked = 0
        for _, array in arrays:
            stamp = (array.header.stamp.sec, array.header.stamp.nanosec)
            if stamp not in link or stamp not in motor or not _graded(array):
                continue
            expected = np.abs(np.subtract(link[stamp].position, motor[stamp].position)) * length
            deflection = [float({kv.key: kv.value for kv in s.values}['deflection'])
                          for s in array.status]
            np.testing.assert_allclose(deflection, expected, rtol=1e-9, atol=0)
            checked += 1
        return checked

    # A count, not a rate: under load fewer arrays arrive per second, so spin until enough
    # stamps were seen on all three topics (hang guard only).
    target = 300
    end = time.monotonic() + 90.0
    while check_all() < target and time.monotonic() < end:
        listener.spin_until(lambda: False, 1.0)
    assert checked >= target


def test_a_jsb_with_a_gripper_and_a_gripper_driver_are_said_once_and_no_fault(
        start_node, listener):
    # A gripper joint inside JSB's message had logged "dropped or skipped input: unknown_joint"
    # every 5 s without end; a gripper driver on the same topic left the input status WARN.
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    publisher = listener.node.create_publisher(JointState, 'joint_states', 10)
    monitor = start_node('monitor_node', '--ros-args', '-p', 'deflection_source:=model',
                         '-p', 'diagnostics_period:=0.5')
    assert listener.wait_for_subscribers(publisher)
    names = list(load_robot_params().joint_names)
    nan = float('nan')
    started = time.monotonic()
    k = 0
    while time.monotonic() - started < 8.0:
        now = listener.node.get_clock().now().to_msg()
        arm = JointState(name=names + ['gripper_finger_joint'],
                         position=[0.1 * math.sin(0.01 * k + j) for j in range(6)] + [0.01],
                         velocity=[nan] * 7, effort=[nan] * 7)
        arm.header.stamp = now
        publisher.publish(arm)
        if k % 5 == 0:
            gripper = JointState(name=['left_finger', 'right_finger'], position=[0.0, 0.0])
            gripper.header.stamp = now
            publisher.publish(gripper)
        k += 1
        listener.spin_for(0.01)
    assert arrays and _graded(arrays[-1][1])
    status = [s for _, array in diagnostics for s in array.status
              if s.name == 'monitor_node: input'][-1]
    assert status.level == b'\x00', status.message
    # (A spectral line above the vibration band may be said after it: no fault either.) The
    # names in order of appearance: the gripper driver's may come first where the monitor
    # matched the topic after the arm's first message (CI saw it once).
    said_names = status.message.split('; ignored (not in joint_names): ')[1].split(';')[0]
    assert sorted(said_names.split(', ')) == ['gripper_finger_joint', 'left_finger',
                                              'right_finger'], status.message
    assert monitor.stop() == 0
    assert 'dropped or skipped input' not in monitor.stderr
    said = [line for line in monitor.stderr.splitlines() if 'ignored (not in joint_names)' in line]
    assert 1 <= len(said) <= 2, said                  # as the names first come, once each


def test_a_whole_number_set_where_a_float_is_declared_stays_a_float(start_node, listener,
                                                                    tmp_path):
    # dynamic_typing let "5" turn stability_rate_hz into an INTEGER parameter (and a file's
    # "1000" did the same at start).
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters
    start_node('monitor_node', '--ros-args', '--params-file',
               _params_file(tmp_path, stale_timeout=2, link_length=[1, 1, 1, 1, 1, 1]))
    result, = listener.set_parameters('/monitor_node', stability_rate_hz=5)
    assert result.successful
    request = GetParameters.Request(names=['stability_rate_hz', 'stale_timeout', 'link_length'])
    rate, stale, length = listener.call(GetParameters, '/monitor_node/get_parameters',
                                        request).values
    assert (rate.type, rate.double_value) == (ParameterType.PARAMETER_DOUBLE, 5.0)
    assert (stale.type, stale.double_value) == (ParameterType.PARAMETER_DOUBLE, 2.0)
    assert length.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert list(length.double_array_value) == [1.0] * 6


def test_a_reliable_subscription_override_takes_effect(start_node, listener):
    # No publisher or subscription passed qos_overriding_options: the override was ignored,
    # and the typo check whitelists qos_overrides.* (it said nothing).
    from rclpy.qos import ReliabilityPolicy
    start_node('monitor_node', '--ros-args', '-p',
               'qos_overrides./joint_states.subscription.reliability:=reliable',
               '-p', 'qos_overrides./stability.publisher.reliability:=best_effort')

    def endpoint(kind, topic):
        infos = (listener.node.get_subscriptions_info_by_topic(topic) if kind == 'subscription'
                 else listener.node.get_publishers_info_by_topic(topic))
        return next((info for info in infos if info.node_name == 'monitor_node'), None)

    assert listener.spin_until(lambda: endpoint('subscription', '/joint_states')
                               and endpoint('publisher', '/stability'), 20.0)
    assert (endpoint('subscription', '/joint_states').qos_profile.reliability
            == ReliabilityPolicy.RELIABLE)
    # The publisher's too (reliable by default).
    assert (endpoint('publisher', '/stability').qos_profile.reliability
            == ReliabilityPolicy.BEST_EFFORT)


def test_a_urdf_given_as_robot_description_grades_each_pose(start_node, listener, tmp_path):
    # The packaged CRB 15000 URDF in a parameters file (a YAML string, as robot_state_publisher
    # takes it). What holds at every pose, by the URDF's geometry: axis 1 is vertical and axis
    # 6 turns its coaxial tube (Table 1's link 6), so g_1 = g_6 = 0 and M_66 = 1/2 m (r1^2 +
    # r2^2) = 0.00198012 kg m^2 (Table 5); M_11 changes as the arm moves.
    from diagnostic_msgs.msg import DiagnosticArray
    urdf = (Path(__file__).resolve().parents[1] / 'config' / 'crb15000.urdf').read_text()
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=1000)
    start_node('sim_node')
    monitor = start_node('monitor_node', '--ros-args', '--params-file', _params_file(
        tmp_path, robot_description=urdf, deflection_source='torque_sensor'))
    assert listener.spin_until(lambda: arrays and _graded(arrays[-1][1]), STARTUP_TIMEOUT_S)
    assert listener.collect(arrays, 30)
    inertia_1 = set()
    for _, array in arrays:
        if not _graded(array):
            continue
        values = [{kv.key: kv.value for kv in s.values} for s in array.status]
        assert all(list(v) == KEYS + ['gravity_torque', 'static_deflection'] for v in values)
        assert abs(float(values[0]['gravity_torque'])) < 1e-9
        assert abs(float(values[5]['gravity_torque'])) < 1e-9
        assert float(values[5]['moment_of_inertia']) == pytest.approx(0.00198012, rel=1e-5)
        assert float(values[1]['static_deflection']) > 0
        inertia_1.add(values[0]['moment_of_inertia'])
    assert len(inertia_1) > 5
    assert monitor.stop() == 0
    assert ('robot_description: 6 joints, tool frame tool0, link lengths 0.47, 0.444, 0.11, '
            '0.08, 0.1288, 0.04542 m') in monitor.stderr


def test_with_a_urdf_the_mode_on_diagnostics_is_the_poses(start_node, listener, tmp_path):
    # Before: the mode of M_ii at q = 0 whatever the pose. Each joint's natural_frequency_hz
    # on /diagnostics is the reduced model's mode against the moment of inertia graded beside
    # it (the same newest sample), as pose_modes gives it.
    from crb_stability.model import pose_modes
    from crb_stability.params import ModelParams, read_params_file
    from diagnostic_msgs.msg import DiagnosticArray
    arrays = listener.subscribe(DiagnosticArray, '/diagnostics', qos=100)
    start_node('sim_node')
    monitor = start_node('monitor_node', '--ros-args', '--params-file', _params_file(
        tmp_path, robot_description=_urdf(), deflection_source='torque_sensor',
        diagnostics_period=0.2))

    def posed(array):
        joints = [s for s in array.status if s.name.endswith(tuple(f'joint_{j}'
                                                                   for j in range(1, 7)))]
        values = [{kv.key: kv.value for kv in s.values} for s in joints]
        if len(values) != 6 or any(s.level == STALE or 'natural_frequency_hz' not in v
                                   for s, v in zip(joints, values)):
            return None
        return ([float(v['moment_of_inertia']) for v in values],
                [float(v['natural_frequency_hz']) for v in values])

    assert listener.spin_until(lambda: sum(posed(a) is not None for _, a in arrays) >= 10,
                               STARTUP_TIMEOUT_S + 20.0)
    robot = ModelParams.from_values(read_params_file(None))
    seen = [posed(a) for _, a in arrays if posed(a) is not None]
    for inertia, hz in seen:
        natural, _ = pose_modes(robot, np.array(inertia))
        np.testing.assert_allclose(hz, natural / (2 * np.pi), rtol=1e-9)
    assert len({hz[0] for _, hz in seen}) > 3                # joint_1's follows the pose
    assert monitor.stop() == 0


def _urdf():
    return (Path(__file__).resolve().parents[1] / 'config' / 'crb15000.urdf').read_text()


def _with_urdf(array):
    values = {kv.key for s in array.status for kv in s.values}
    return _graded(array) and 'gravity_torque' in values


def test_the_urdf_from_a_transient_local_topic_published_before_the_node(
        start_node, listener, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String
    from crb_stability.ros.description_source import DESCRIPTION_QOS
    # As robot_state_publisher: published once, before the monitor exists.
    publisher = listener.node.create_publisher(String, 'robot_description', DESCRIPTION_QOS)
    publisher.publish(String(data=_urdf()))
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=1000)
    start_node('sim_node')
    monitor = start_node('monitor_node', '--ros-args', '--params-file', _params_file(
        tmp_path, robot_description_topic='robot_description',
        deflection_source='torque_sensor'))
    assert listener.spin_until(lambda: arrays and _with_urdf(arrays[-1][1]), STARTUP_TIMEOUT_S)
    assert monitor.stop() == 0
    assert 'robot_description taken from robot_description (' in monitor.stderr
    assert 'robot_description: 6 joints, tool frame tool0' in monitor.stderr


def test_the_urdf_from_a_late_topic_stale_until_then_and_a_changed_one_taken(
        start_node, listener, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String
    from crb_stability.ros.description_source import DESCRIPTION_QOS
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=1000)
    start_node('sim_node')
    monitor = start_node('monitor_node', '--ros-args', '--params-file', _params_file(
        tmp_path, robot_description_topic='robot_description',
        deflection_source='torque_sensor'))
    waiting = 'waiting for the robot description on robot_description'
    assert listener.spin_until(lambda: arrays and arrays[-1][1].status[0].message == waiting,
                               STARTUP_TIMEOUT_S)
    assert all(s.level == STALE and s.message == waiting for s in arrays[-1][1].status)
    from rcl_interfaces.msg import Log
    logs = listener.subscribe(Log, '/rosout', qos=DESCRIPTION_QOS)
    refused = ('robot_description from robot_description refused: invalid parameter '
               "'robot_description': not XML: no element found: line 1, column 21")
    publisher = listener.node.create_publisher(String, 'robot_description', DESCRIPTION_QOS)
    assert listener.wait_for_subscribers(publisher)
    # A URDF that cannot be the arm is refused, and the joints keep waiting. The next is sent
    # once the refusal is logged: the subscription keeps the last message only (depth 1, as
    # robot_state_publisher's), and two sent together may reach it as one.
    publisher.publish(String(data='<robot name="broken">'))
    assert listener.spin_until(lambda: any(m.msg == refused for _, m in logs), STARTUP_TIMEOUT_S)
    assert arrays[-1][1].status[0].message == waiting
    publisher.publish(String(data=_urdf()))
    assert listener.spin_until(lambda: _with_urdf(arrays[-1][1]), STARTUP_TIMEOUT_S)
    # Another description (link 6 of 2 kg, not 0.96): taken. Axis 5 turns links 5 and 6 with
    # the pose of neither changing its inertia (link 6's centre lies on axis 6, its tube is
    # symmetric about it): M_55 is a constant, and grows by the added 1.04 kg times the
    # square of its centre's distance from axis 5, 0.061^2 + 0.080^2 m^2.

    def inertia_5():
        values = {kv.key: kv.value for kv in arrays[-1][1].status[4].values}
        return float(values.get('moment_of_inertia', 'nan'))
    before = inertia_5()
    publisher.publish(String(data=_urdf().replace('<mass value="0.96"/>', '<mass value="2.0"/>')))

    def heavier_graded():
        return abs(inertia_5() - before - 1.04 * (0.061 ** 2 + 0.080 ** 2)) < 1e-9
    assert listener.spin_until(heavier_graded, STARTUP_TIMEOUT_S)
    assert monitor.stop() == 0
    assert monitor.stderr.count('robot_description taken from robot_description (') == 2
    assert refused in monitor.stderr
