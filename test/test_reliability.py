"""Faults, restarts and runtime parameter changes, with real processes over DDS."""

from conftest import stamp_ns, stamp_steps_ns
from crb_stability.params import load_robot_params, read_params_file
import numpy as np
import pytest

pytestmark = pytest.mark.ros

STARTUP_TIMEOUT_S = 20.0
STALE = b'\x03'
DEFAULTS = read_params_file(None)


def _graded(arrays):
    return bool(arrays) and all(s.level != STALE for s in arrays[-1][1].status)


def _stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _get(listener, node, *names):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    request = GetParameters.Request(names=list(names))
    response = listener.call(GetParameters, f'{node}/get_parameters', request)
    return [parameter_value_to_python(v) for v in response.values]


def test_monitor_restart_while_the_simulator_runs(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    start_node('sim_node')
    monitor = start_node('monitor_node')
    assert listener.spin_until(lambda: _graded(arrays), STARTUP_TIMEOUT_S)
    monitor.process.kill()
    monitor.process.wait()
    listener.spin_for(0.5)
    arrays.clear()
    start_node('monitor_node')                  # nothing is done on the simulator side
    assert listener.spin_until(lambda: _graded(arrays), STARTUP_TIMEOUT_S)


def test_simulator_restart_grades_within_one_window_without_a_spike(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    joints = listener.subscribe(JointState, 'joint_states')
    # The torque-sensor source needs joint_states only: with dual encoders the new motor_states
    # writer is discovered on its own schedule (measured up to 0.34 s later), which would time
    # discovery, not the estimator restart this test is about.
    start_node('monitor_node', '--ros-args', '-p', 'stability_rate_hz:=0.0',
               '-p', 'deflection_source:=torque_sensor')
    sim = start_node('sim_node')
    assert listener.spin_until(lambda: _graded(arrays), STARTUP_TIMEOUT_S)
    listener.spin_for(2.0)
    before = max(float(_values(s)['acceleration']) for _, a in arrays for s in a.status
                 if s.level != STALE)
    sim.process.kill()
    sim.process.wait()
    assert listener.spin_until(lambda: arrays and all(s.level == STALE
                                                      for s in arrays[-1][1].status),
                               DEFAULTS['stale_timeout'] + 1.0)
    last_old_stamp = max(_stamp(a) for _, a in arrays)
    joints.clear()
    arrays.clear()
    start_node('sim_node')
    assert listener.spin_until(lambda: joints and _graded(arrays), STARTUP_TIMEOUT_S)
    # At stability_rate_hz 0 every joint state the monitor takes gives an array stamped with
    # it (STALE or not), so the first new stamp it saw is known whatever discovery took.
    first_seen = min(_stamp(a) for _, a in arrays if _stamp(a) > last_old_stamp)
    first_graded = min(_stamp(a) for _, a in arrays
                       if all(s.level != STALE for s in a.status))
    # Graded again from the new samples alone, within one estimation window of stamps.
    assert first_graded - first_seen <= DEFAULTS['estimation_window']
    listener.spin_for(1.0)
    after = [float(_values(s)['acceleration']) for _, a in arrays for s in a.status
             if s.level != STALE]
    assert max(after) <= 2.0 * before              # no spike across the gap


def _deflection_from_effort_holds(arrays, joints, robot):
    """Return, per graded array with a known stamp, whether deflection = |effort| / S * L."""
    by_stamp = {stamp_ns(m): m for _, m in joints}
    out = []
    for _, array in arrays:
        joint = by_stamp.get(stamp_ns(array))
        if joint is None or any(s.level == STALE for s in array.status):
            continue
        deflection = np.array([float(_values(s)['deflection']) for s in array.status])
        expected = np.abs(joint.effort) / robot.joint_stiffness * robot.link_length
        out.append(bool(np.allclose(deflection, expected, rtol=1e-9, atol=0)))
    return out


def test_monitor_parameters_change_at_runtime_or_are_rejected(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability', qos=100)
    joints = listener.subscribe(JointState, 'joint_states', qos=1000)
    start_node('sim_node')
    start_node('monitor_node')
    assert listener.spin_until(lambda: _graded(arrays), STARTUP_TIMEOUT_S)
    result, = listener.set_parameters('/monitor_node', stability_rate_hz=25.0)
    assert result.successful
    # The newest joint state used at each 25 Hz tick: four joint states (40 ms) apart on
    # average. One step may be 30 or 50 ms (the inputs are taken in 20 ms batches, which fall
    # between the ticks as a loaded machine lets them: 50 ms was once the most common step);
    # the steps' sum is the span of the stamps, so their mean is the period (10 Hz: 100 ms).
    listener.spin_for(0.2)
    assert listener.collect(arrays, 25)
    steps = stamp_steps_ns(arrays)
    assert round(sum(steps) / len(steps) / 10_000_000) == 4, steps
    for name, value in (('stale_timeout', -1.0), ('stability_rate_hz', float('nan')),
                        ('deflection_source', 'laser'), ('estimation_polyorder', 0),
                        ('fuzzy.acceleration.universe', [5.0, 1.0])):
        result, = listener.set_parameters('/monitor_node', **{name: value})
        assert not result.successful and name in result.reason, (name, result.reason)
    assert _get(listener, '/monitor_node', 'stale_timeout', 'deflection_source',
                'fuzzy.acceleration.universe') == [DEFAULTS['stale_timeout'],
                                                   DEFAULTS['deflection_source'],
                                                   DEFAULTS['fuzzy.acceleration.universe']]
    # The torque sensor as deflection source: graded from joint_states alone, the deflection
    # now |effort| / S * L of the array's own joint state (the noisy encoders gave another).
    # (Waits for graded arrays whose joint state was heard: a slow machine may need longer.)
    robot = load_robot_params()
    assert listener.spin_until(lambda: _deflection_from_effort_holds(arrays, joints, robot),
                               STARTUP_TIMEOUT_S)
    assert not any(_deflection_from_effort_holds(arrays, joints, robot))
    result, = listener.set_parameters('/monitor_node', deflection_source='torque_sensor')
    assert result.successful
    listener.spin_for(0.5)
    joints.clear()
    assert listener.collect(arrays, 10)
    assert listener.spin_until(lambda: _deflection_from_effort_holds(arrays, joints, robot),
                               STARTUP_TIMEOUT_S)
    assert all(_deflection_from_effort_holds(arrays, joints, robot))


def test_simulator_profile_changes_at_runtime_or_is_rejected(start_node, listener):
    from sensor_msgs.msg import JointState
    motors = listener.subscribe(JointState, 'motor_states')
    start_node('sim_node', '--ros-args', '-p', 'sensor_noise_std:=0.0')
    assert listener.spin_until(lambda: motors, STARTUP_TIMEOUT_S)
    bad, = listener.set_parameters('/sim_node', voltage_profile='square')
    assert not bad.successful and 'voltage_profile' in bad.reason
    assert _get(listener, '/sim_node', 'voltage_profile') == ['sine']
    results = listener.set_parameters('/sim_node', voltage_profile='constant',
                                      voltage_amplitude=[12.0] * 6)
    assert [r.successful for r in results] == [True, True]
    listener.spin_for(1.0)
    robot = load_robot_params()
    eta_kt = robot.motor_efficiency * robot.gearbox_efficiency * robot.torque_constant
    ig = robot.gear_ratio
    steady = eta_kt * ig * 12.0 / (eta_kt * ig ** 2 * robot.back_emf_constant
                                   + robot.joint_damping * robot.armature_resistance)
    np.testing.assert_allclose(motors[-1][1].velocity, steady, rtol=0.02)


def test_malformed_input_on_every_topic_is_survived(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    motor_states = listener.node.create_publisher(JointState, 'motor_states', 10)
    voltages = listener.node.create_publisher(Float64MultiArray, 'motor_voltages', 10)
    sim = start_node('sim_node')
    monitor = start_node('monitor_node')
    assert listener.spin_until(lambda: _graded(arrays), STARTUP_TIMEOUT_S)
    assert listener.wait_for_subscribers(motor_states, voltages)
    names = list(load_robot_params().joint_names)
    bad_states = [JointState(name=names, position=[0.0] * 3),
                  JointState(name=[''] * 6, position=[0.0] * 6),
                  JointState(name=names, position=[float('nan')] * 6)]
    bad_commands = [[], [0.0] * 5, [float('nan')] * 6, [float('inf')] * 6, [0.0] * 7]
    for k in range(300):
        motor_states.publish(bad_states[k % len(bad_states)])
        voltages.publish(Float64MultiArray(data=bad_commands[k % len(bad_commands)]))
        if k % 20 == 0:
            listener.spin_for(0.01)
    arrays.clear()
    listener.spin_for(2.5)
    assert sim.alive() and monitor.alive()
    assert _graded(arrays)

    def by_name():
        return {s.name: s for _, array in diagnostics for s in array.status}

    assert listener.spin_until(lambda: {'sim_node: input', 'monitor_node: input'}
                               <= set(by_name()), 5.0)
    statuses = by_name()
    commands = _values(statuses['sim_node: input'])
    assert int(commands['rejected_length_mismatch']) > 0      # [], 5 and 7 values
    assert int(commands['rejected_non_finite']) > 0           # NaN, inf
    assert statuses['sim_node: input'].level == b'\x01'
    counts = _values(statuses['monitor_node: input'])
    assert int(counts['rejected_length_mismatch']) > 0
    assert int(counts['rejected_empty_name']) > 0
    assert float(counts['last_valid_stamp']) > 0
    # input_rate_hz: the joint states accepted between two input statuses over the time
    # between them (their arrays' stamps), exactly.
    inputs = [(array.header.stamp, _values(s)) for _, array in diagnostics for s in array.status
              if s.name == 'monitor_node: input']
    for (then, old), (now, new) in zip(inputs, inputs[1:]):
        seconds = (now.sec - then.sec) + 1e-9 * (now.nanosec - then.nanosec)
        accepted = int(new['accepted_joint_states']) - int(old['accepted_joint_states'])
        assert float(new['input_rate_hz']) == pytest.approx(accepted / seconds, rel=1e-9)
    assert float(inputs[-1][1]['input_rate_hz']) > 0


def test_both_nodes_move_into_a_namespace(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    arrays = listener.subscribe(DiagnosticArray, '/arm3/stability')
    root = listener.subscribe(DiagnosticArray, '/stability')
    diagnostics = listener.subscribe(DiagnosticArray, '/diagnostics')
    moved = listener.subscribe(DiagnosticArray, '/arm3/diagnostics')
    start_node('sim_node', '--ros-args', '-r', '__ns:=/arm3')
    start_node('monitor_node', '--ros-args', '-r', '__ns:=/arm3')
    assert listener.spin_until(lambda: _graded(arrays), STARTUP_TIMEOUT_S)
    assert not root
    # /diagnostics stays absolute; the statuses are named as diagnostic_updater names them:
    # 'node: item' (they had read 'arm3/monitor_node: input', neither of its forms), the
    # fully qualified name with diagnostic_updater.use_fqn.
    names = {'monitor_node: input', 'monitor_node: joint_1', 'sim_node: input'}
    assert listener.spin_until(
        lambda: names <= {s.name for _, a in diagnostics for s in a.status}, 10.0)
    assert not moved
    inputs = [s for _, a in diagnostics for s in a.status if s.name.endswith(': input')]
    assert {s.hardware_id for s in inputs} == {'monitor_node', 'sim_node'}
    joint = next(s for _, a in diagnostics for s in a.status if s.name.endswith('joint_1'))
    assert joint.hardware_id == load_robot_params().robot_model
    for node in ('monitor_node', 'sim_node'):
        result, = listener.set_parameters(f'/arm3/{node}', **{'diagnostic_updater.use_fqn': True})
        assert result.successful
    diagnostics.clear()
    names = {'/arm3/monitor_node: input', '/arm3/monitor_node: joint_1', '/arm3/sim_node: input'}
    assert listener.spin_until(
        lambda: names <= {s.name for _, a in diagnostics for s in a.status}, 10.0)
    result, = listener.set_parameters('/arm3/monitor_node', payload_attached=True)
    assert result.successful
