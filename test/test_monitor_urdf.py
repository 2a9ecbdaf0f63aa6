"""
The monitor and the analyser with the arm's URDF (robot_description), against closed forms.

The planar 2-link arm of test_model_description (point masses, axes horizontal, gravity
acting) moves slowly; its joint torque sensors read the closed-form torque M q'' + C q' + g.
With the URDF the monitor grades M_ii(q) at each pose, and the deflection less gravity's part
g(q)/S, which it reports beside it; stability_analyze on a bag of the same stream (written by
rosbags) gives the same values.
"""

import csv
import json

from crb_stability.analyze.cli import main
from crb_stability.monitor import (batch_of, Messages, MONITOR_PARAMETERS, SampleHistory,
                                   stability_array, StabilityMonitor)
from crb_stability.monitor.urdf_arm import pose_of
from crb_stability.params import ParameterError, resolve
from crb_stability.recording import serializer, write_messages
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from test_model_description import C2, closed_form, G, L1, M1, M2, planar, TOOL

T0 = 1_700_000_000 * 10 ** 9

RATE_HZ, SECONDS = 200.0, 6.0
STIFFNESS = np.array([2000.0, 1000.0])
NAMES = ['j1', 'j2']


def motion(t):
    """Return q, dq, ddq (K, 2) of a slow motion: 0.25 and 0.4 Hz sines about a pose."""
    w = 2 * np.pi * np.array([0.25, 0.4])
    amplitude, phase, centre = np.array([0.2, 0.3]), np.array([0.0, 1.0]), np.array([0.3, 0.5])
    angle = w * t[:, None] + phase
    return (centre + amplitude * np.sin(angle), amplitude * w * np.cos(angle),
            -amplitude * w ** 2 * np.sin(angle))


def accelerating(t):
    """Return q, dq, ddq (K, 2) of a constant acceleration: what the local fits read exactly."""
    start, speed, rate = np.array([0.3, 0.5]), np.array([0.05, -0.04]), np.array([0.04, 0.03])
    t = t[:, None]
    return start + speed * t + 0.5 * rate * t ** 2, speed + rate * t, rate + 0 * t


def stream(kind=motion):
    """Return stamps [ns] and positions, velocities, efforts (K, 2) of the moving arm."""
    t = np.arange(int(RATE_HZ * SECONDS)) / RATE_HZ
    q, dq, ddq = kind(t)
    torque = np.array([closed_form(*row)[2] for row in zip(q, dq, ddq)])
    return T0 + (t * 1e9).astype(np.int64), q, dq, torque


def values(**changes):
    given = {'joint_names': NAMES, 'robot_description': planar(),
             'joint_stiffness': STIFFNESS.tolist(), 'deflection_source': 'torque_sensor',
             'stability_rate_hz': 10.0, 'vibration.enabled': False}
    return resolve(dict(given, **changes), MONITOR_PARAMETERS)


def run(monitor, stamps, q, dq, torque, velocity=True):
    messages = [(int(s), NAMES, list(p), list(v) if velocity else [], list(e))
                for s, p, v, e in zip(stamps, q, dq, torque)]
    return monitor.process(joint_states=Messages(batch_of(messages), stamps),
                           now_ns=int(stamps[-1]), assess_at=stamps[200::100])


def test_the_moment_of_inertia_is_m_ii_at_the_pose_and_gravity_is_apart():
    stamps, q, dq, torque = stream()
    monitor = StabilityMonitor.from_values(values())
    out = run(monitor, stamps, q, dq, torque)
    assert len(out) == 10 and out.valid.all()
    at = np.searchsorted(stamps, out.now_ns)      # the newest sample of each instant
    inertia, gravity = zip(*(closed_form(q[k], dq[k], 0 * dq[k])[:2] for k in at))
    np.testing.assert_allclose(out.moment_of_inertia, inertia, rtol=1e-12)
    np.testing.assert_allclose(out.gravity_torque, gravity, rtol=1e-12)
    length = np.array([L1, TOOL])        # the lever arms from the URDF's kinematics
    np.testing.assert_allclose(out.static_deflection, np.abs(np.array(gravity) / STIFFNESS)
                               * length, rtol=1e-12)
    # The graded deflection is the torque sensor's less gravity's part: the inertial torque.
    np.testing.assert_allclose(out.deflection, np.abs((torque[at] - gravity) / STIFFNESS)
                               * length, rtol=1e-9)
    whole = run(StabilityMonitor.from_values(values(deflection_includes_gravity=True)),
                stamps, q, dq, torque)
    np.testing.assert_allclose(whole.deflection, np.abs(torque[at] / STIFFNESS) * length,
                               rtol=1e-12)


def test_the_model_source_takes_the_rigid_body_torque_without_gravity():
    # A constant acceleration: the local polynomial fits read it exactly, with velocities
    # (degree 2) and from positions (degree 3, second derivative).
    stamps, q, dq, torque = stream(accelerating)
    out = run(StabilityMonitor.from_values(values(deflection_source='model')),
              stamps, q, dq, torque)
    at = np.searchsorted(stamps, out.now_ns)
    gravity = np.array([closed_form(q[k], dq[k], 0 * dq[k])[1] for k in at])
    length = np.array([L1, TOOL])
    # M(q) q'' + C(q, q') q' over S: the coupled links' eq. 10, not I_arm alpha / S.
    expected = np.abs((torque[at] - gravity) / STIFFNESS) * length
    np.testing.assert_allclose(out.deflection, expected, rtol=1e-6)
    ddq = accelerating(np.zeros(1))[2][0]
    own = np.array([closed_form(q[k], 0 * dq[k], ddq)[0] * ddq for k in at])   # M_ii q_i''
    assert np.all(np.abs(out.deflection - own / STIFFNESS * length) > 1e-3 * expected)
    # Positions only: the velocity terms are left out (doc/model.md), M(q) q'' stays.
    only = run(StabilityMonitor.from_values(values(deflection_source='model')),
               stamps, q, dq, torque, velocity=False)
    inertial = np.array([closed_form(q[k], 0 * dq[k], ddq)[2] for k in at]) - gravity
    np.testing.assert_allclose(only.deflection, np.abs(inertial / STIFFNESS) * length,
                               rtol=1e-6)


def test_a_payload_on_the_tool_raises_the_inertia_while_attached():
    stamps, q, dq, torque = stream()
    payload = {'payload_mass': 3.0, 'payload_center_of_mass': [0.1, 0.0, 0.0]}
    carried = run(StabilityMonitor.from_values(values(payload_attached=True, **payload)),
                  stamps, q, dq, torque)
    off = run(StabilityMonitor.from_values(values(payload_attached=False, **payload)),
              stamps, q, dq, torque)
    at = np.searchsorted(stamps, carried.now_ns)
    # parallel axis: 3 kg at TOOL + 0.1 from j2, at |r| from j1
    reach = TOOL + 0.1
    r2 = L1 ** 2 + reach ** 2 + 2 * L1 * reach * np.cos(q[at, 1])
    np.testing.assert_allclose(carried.moment_of_inertia - off.moment_of_inertia,
                               np.stack([3.0 * r2, np.full(at.size, 3.0 * reach ** 2)], 1),
                               rtol=1e-10)
    # Its weight is in g (and so out of the graded deflection).
    lever = np.stack([L1 * np.cos(q[at, 0]) + reach * np.cos(q[at].sum(1)),
                      reach * np.cos(q[at].sum(1))], 1)
    np.testing.assert_allclose(carried.gravity_torque - off.gravity_torque, -3.0 * G * lever,
                               rtol=1e-10)


def test_a_joint_without_a_position_holds_its_last_one_for_the_pose():
    stamps, q, dq, torque = stream()
    q = q.copy()
    q[600:, 1] = np.nan                    # joint 2's position lost after 3 s (JSB's NaN)
    out = run(StabilityMonitor.from_values(values()), stamps, q, dq, torque)
    late = out.now_ns > stamps[600]
    held = closed_form(np.array([q[-1, 0], q[599, 1]]), dq[-1], 0 * dq[-1])[0]
    np.testing.assert_allclose(out.moment_of_inertia[late][-1], held, rtol=1e-12)
    assert np.isfinite(out.moment_of_inertia).all()


def test_the_urdfs_errors_name_the_parameter_and_it_replaces_the_constants():
    with pytest.raises(ParameterError) as raised:
        StabilityMonitor.from_values(values(robot_description='<robot name="x"><link></robot>'))
    assert str(raised.value) == ("invalid parameter 'robot_description': not XML: mismatched "
                                 'tag: line 1, column 24')
    with pytest.raises(ParameterError) as raised:
        StabilityMonitor.from_values(values(tool_frame='hand'))
    assert str(raised.value) == ("invalid parameter 'tool_frame': tool_frame 'hand' is no link "
                                 "or frame of the URDF; its links: ['base', 'l1', 'l2', 'tool']")
    with pytest.raises(ParameterError) as raised:
        StabilityMonitor.from_values(values(joint_names=['j1', 'j3']))
    assert str(raised.value) == ("invalid parameter 'joint_names': joint_names has 'j3', which "
                                 "is not a joint of the URDF; its movable joints: ['j1', 'j2']")
    with pytest.raises(ParameterError, match="^invalid parameter 'payload_center_of_mass': "
                                             'got 2 numbers; expected 3'):
        StabilityMonitor.from_values(values(payload_center_of_mass=[0.0, 0.1]))
    with pytest.raises(ParameterError, match="^invalid parameter 'payload_inertia': got 1 "
                                             'numbers; expected 6'):
        StabilityMonitor.from_values(values(payload_inertia=[0.0]))
    with pytest.raises(ParameterError, match=r"^invalid parameter 'link_length': missing; .*"
                                             r'\(or a robot_description, which gives it\)$'):
        StabilityMonitor.from_values(values(robot_description=''))
    # Given anyway, the constants are replaced by what the URDF gives.
    monitor = StabilityMonitor.from_values(values(link_length=[5.0, 5.0],
                                                  inertia_at_capacity=[9.0, 9.0]))
    np.testing.assert_array_equal(monitor.arm.link_length, [L1, TOOL])
    np.testing.assert_allclose(monitor.arm.inertia_without_payload,
                               [M1 * 0.5 ** 2 + M2 * (L1 + C2) ** 2, M2 * C2 ** 2])


def test_stability_carries_gravity_and_the_static_deflection_only_with_a_urdf():
    stamps, q, dq, torque = stream()
    out = run(StabilityMonitor.from_values(values()), stamps, q, dq, torque)
    statuses = _statuses(stability_array(out, 0, NAMES, 'arm'))
    keys = [kv.key for kv in statuses[0].values]
    assert keys[-2:] == ['gravity_torque', 'static_deflection']
    values_of = {kv.key: kv.value for kv in statuses[1].values}
    assert float(values_of['gravity_torque']) == out.gravity_torque[0, 1]
    assert float(values_of['static_deflection']) == out.static_deflection[0, 1]
    # A STALE joint (the slow path, status by status) carries the same keys when graded.
    out.valid[0, 0] = False
    slow = _statuses(stability_array(out, 0, NAMES, 'arm'))
    assert [kv.key for kv in slow[1].values] == keys
    plain = values(robot_description='', link_length=[1.0, 1.0],
                   inertia_without_payload=[1.0, 1.0], inertia_at_capacity=[1.0, 1.0])
    without = run(StabilityMonitor.from_values(plain), stamps, q, dq, torque)
    assert without.gravity_torque is None
    keys = [kv.key for kv in _statuses(stability_array(without, 0, NAMES, 'arm'))[0].values]
    assert keys == ['grade', 'score', 'index', 'acceleration', 'deflection', 'moment_of_inertia']


def _statuses(data):
    return deserialize_message(bytes(data), DiagnosticArray).status


def test_stability_analyze_with_the_urdf_gives_the_monitors_values(tmp_path, capsys):
    stamps, q, dq, torque = stream()
    _, serialize = serializer('mcap')
    bag = tmp_path / 'moving'
    messages = [('/joint_states', int(s) + 10 ** 6, serialize(int(s), NAMES, p, v, e))
                for s, p, v, e in zip(stamps, q, dq, torque)]
    write_messages(bag, 'mcap', messages)
    urdf = tmp_path / 'arm.urdf'
    urdf.write_text(planar())
    params = tmp_path / 'arm.yaml'
    params.write_text('/**:\n  ros__parameters:\n    joint_names: [j1, j2]\n'
                      '    joint_stiffness: [2000.0, 1000.0]\n'
                      '    deflection_source: torque_sensor\n    vibration.enabled: false\n')
    out = tmp_path / 'out'
    assert main([str(bag), '--out', str(out), '--params-file', str(params),
                 '--robot-description', str(urdf)]) == 0
    with open(out / 'stability.csv', newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0])[-2:] == ['gravity_torque', 'static_deflection']
    graded = [row for row in rows if row['grade'] != 'stale']
    assert graded
    for row in graded[::40]:
        seconds, _, fraction = row['stamp'].partition('.')
        k = int(np.searchsorted(stamps, int(seconds) * 10 ** 9 + int(fraction.ljust(9, '0'))))
        j = NAMES.index(row['joint'])
        inertia, gravity, _ = closed_form(q[k], dq[k], 0 * dq[k])
        assert float(row['moment_of_inertia']) == pytest.approx(inertia[j], rel=1e-9)
        assert float(row['gravity_torque']) == pytest.approx(gravity[j], rel=1e-9)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['arm_description'] == {'tool_frame': 'tool', 'link_length_m': [L1, TOOL],
                                          'locked_joints': [], 'light_links': [],
                                          'payload_mass_kg': None}
    # The file is named when it cannot be read; its URDF errors name the parameter.
    assert main([str(bag), '--out', str(tmp_path / 'x'), '--params-file', str(params),
                 '--robot-description', str(tmp_path / 'none.urdf')]) == 1
    assert 'stability_analyze: --robot-description ' in capsys.readouterr().err
    urdf.write_text('<robot>')
    assert main([str(bag), '--out', str(tmp_path / 'y'), '--params-file', str(params),
                 '--robot-description', str(urdf)]) == 1
    assert "invalid parameter 'robot_description': not XML" in capsys.readouterr().err


def test_the_pose_is_each_joints_last_finite_position_in_the_history_else_the_held_one():
    history = SampleHistory(2, ('velocity', 'position'), 10 ** 9)
    nan = np.nan
    history.append(np.arange(5) * 10 ** 6,
                   {'position': np.array([[0.1, 0.2], [0.3, nan], [nan, nan], [0.5, 0.6],
                                          [nan, 0.7]]),
                    'velocity': np.array([[1.0, nan], [2.0, 3.0], [nan, nan], [4.0, 5.0],
                                          [6.0, 7.0]])}, np.zeros(5, dtype=bool))
    held = np.array([9.0, 8.0])
    q, dq, kept = pose_of(history, np.array([-1, 0, 2, 4]), held)
    np.testing.assert_array_equal(q, [[9.0, 8.0], [0.1, 0.2], [0.3, 0.2], [0.5, 0.7]])
    np.testing.assert_array_equal(dq, [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [6.0, 7.0]])
    np.testing.assert_array_equal(kept, [0.5, 0.7])
    np.testing.assert_array_equal(held, [9.0, 8.0])                # not changed in place
    # An instant without a sample takes the instant before it; none at all keeps what was.
    q, _, kept = pose_of(history, np.array([3, -1, -1]), held)
    np.testing.assert_array_equal(q, [[0.5, 0.6], [0.5, 0.6], [0.5, 0.6]])
    q, dq, kept = pose_of(history, np.zeros(0, dtype=int), held)
    assert q.shape == dq.shape == (0, 2)
    np.testing.assert_array_equal(kept, held)
    # A joint with no finite position up to the instant's sample: the held one (a later
    # sample's, or the history's last row, is not its position then).
    late = SampleHistory(2, ('velocity', 'position'), 10 ** 9)
    positions = np.array([[0.1, nan], [0.2, 0.9], [0.3, 0.95]])
    late.append(np.arange(3) * 10 ** 6, {'position': positions, 'velocity': np.zeros((3, 2))},
                np.zeros(3, bool))
    q, _, kept = pose_of(late, np.array([0, 1]), held)
    np.testing.assert_array_equal(q, [[0.1, 8.0], [0.2, 0.9]])
    # A joint the history never has finite comes from the held pose at every instant.
    blind = SampleHistory(2, ('velocity', 'position'), 10 ** 9)
    blind.append(np.arange(2) * 10 ** 6, {'position': np.array([[0.1, nan], [0.2, nan]]),
                                          'velocity': np.zeros((2, 2))}, np.zeros(2, bool))
    q, _, kept = pose_of(blind, np.array([0, 1]), held)
    np.testing.assert_array_equal(q, [[0.1, 8.0], [0.2, 8.0]])
    np.testing.assert_array_equal(kept, [0.2, 8.0])


def test_dual_encoders_grade_the_deflection_less_gravity_and_need_no_stiffness():
    stamps, q, dq, torque = stream()
    beta = torque / STIFFNESS                                 # what the two encoders differ by
    # the motor ahead of the link by the torque its spring delivers: link - motor = -tau / S
    motor = [(int(s), NAMES, list(p + b), [], []) for s, p, b in zip(stamps, q, beta)]
    links = [(int(s), NAMES, list(p), list(v), []) for s, p, v in zip(stamps, q, dq)]

    def graded(**changes):
        monitor = StabilityMonitor.from_values(values(deflection_source='dual_encoder',
                                                      **changes))
        return monitor.process(joint_states=Messages(batch_of(links), stamps),
                               motor_states=Messages(batch_of(motor), stamps),
                               now_ns=int(stamps[-1]), assess_at=stamps[200::100])

    out = graded()
    at = np.searchsorted(stamps, out.now_ns)
    gravity = np.array([closed_form(q[k], dq[k], 0 * dq[k])[1] for k in at])
    length = np.array([L1, TOOL])
    np.testing.assert_allclose(out.deflection, np.abs(beta[at] - gravity / STIFFNESS) * length,
                               rtol=1e-9)
    alone = graded(joint_stiffness=None)
    np.testing.assert_allclose(alone.deflection, np.abs(beta[at]) * length, rtol=1e-12)
    assert np.isnan(alone.static_deflection).all() and alone.static_deflection.shape == (10, 2)
    np.testing.assert_allclose(alone.gravity_torque, gravity, rtol=1e-12)


def test_the_model_source_with_gravity_grades_the_whole_rigid_body_torque():
    stamps, q, dq, torque = stream(accelerating)
    out = run(StabilityMonitor.from_values(values(deflection_source='model',
                                                  deflection_includes_gravity=True)),
              stamps, q, dq, torque)
    at = np.searchsorted(stamps, out.now_ns)
    np.testing.assert_allclose(out.deflection, np.abs(torque[at] / STIFFNESS)
                               * np.array([L1, TOOL]), rtol=1e-6)


def test_a_joint_without_an_acceleration_counts_as_still_in_the_others_torque():
    stamps, q, dq, torque = stream(accelerating)
    q, dq = q.copy(), dq.copy()
    q[:, 1] = dq[:, 1] = np.nan        # joint 2 has neither: no acceleration estimate
    out = run(StabilityMonitor.from_values(values(deflection_source='model')),
              stamps, q, dq, torque)
    assert not out.valid[:, 1].any() and out.valid[:, 0].all()
    at = np.searchsorted(stamps, out.now_ns)
    ddq = accelerating(np.zeros(1))[2][0] * [1.0, 0.0]
    # joint 2 held at 0 (never finite), still: M_11 q1'' + C terms of joint 1 alone
    pose = np.stack([q[at, 0], np.zeros(at.size)], 1)
    speed = np.stack([dq[at, 0], np.zeros(at.size)], 1)
    inertial = np.array([closed_form(p, v, ddq)[2] - closed_form(p, v, 0 * ddq)[1]
                         for p, v in zip(pose, speed)])
    np.testing.assert_allclose(out.deflection[:, 0], np.abs(inertial[:, 0] / STIFFNESS[0]) * L1,
                               rtol=1e-6)


def test_the_payload_counts_only_while_attached_and_with_mass_and_its_inertia_too():
    def monitor(**changes):
        return StabilityMonitor.from_values(values(**changes))
    light = monitor(payload_attached=True, payload_mass=0.5,
                    payload_inertia=[0.0, 0.0, 0.0, 0.02, 0.0, 0.0])
    bare = monitor(payload_attached=True, payload_mass=0.0)
    assert bare.description.payload is None and light.description.payload.mass == 0.5
    # the parameters' inertia columns: the arm alone, and with the payload in force
    np.testing.assert_allclose(light.arm.inertia_without_payload, bare.arm.inertia_at_capacity)
    reach = TOOL                                     # the payload's centre on the tool frame
    np.testing.assert_allclose(light.arm.inertia_at_capacity - bare.arm.inertia_at_capacity,
                               [0.5 * (L1 + reach) ** 2 + 0.02, 0.5 * reach ** 2 + 0.02],
                               rtol=1e-12)
    np.testing.assert_array_equal(bare.arm.inertia_without_payload, bare.arm.inertia_at_capacity)


def test_the_arms_dynamics_take_any_batch_shape_and_integer_positions():
    arm = StabilityMonitor.from_values(values()).description
    poses = np.random.default_rng(5).uniform(-2, 2, size=(3, 4, 2))
    inertia, gravity = arm.inertia_and_gravity(poses)
    np.testing.assert_array_equal(inertia, arm.moment_of_inertia(poses))
    np.testing.assert_array_equal(gravity, arm.gravity_torque(poses))
    assert inertia.shape == gravity.shape == (3, 4, 2)
    one = arm.inertia_and_gravity(np.array([0, 1]))
    np.testing.assert_allclose(one[0], closed_form(np.array([0.0, 1.0]), (0, 0), (0, 0))[0],
                               rtol=1e-14)


def test_while_the_urdf_is_awaited_on_its_topic_every_joint_is_stale_saying_so():
    from crb_stability.monitor import stale_action, stale_hints, stale_reason
    stamps, q, dq, torque = stream()
    waiting = values(robot_description='', robot_description_topic='/robot_description')
    monitor = StabilityMonitor.from_values(waiting)         # no link_length needed meanwhile
    assert monitor.awaiting_description == '/robot_description'
    np.testing.assert_array_equal(monitor.arm.link_length, [1.0, 1.0])   # unused placeholders
    with_vibration = dict(waiting, **{'vibration.enabled': True}, link_length=[2.0, 2.0])
    awaiting = StabilityMonitor.from_values(with_vibration)
    assert awaiting.vibration_settings is None
    np.testing.assert_array_equal(awaiting.arm.link_length, [1.0, 1.0])
    out = run(monitor, stamps, q, dq, torque)
    assert not out.valid.any()
    hints = stale_hints(monitor)
    assert hints == ('waiting for the robot description on /robot_description',) * 2
    message = stale_reason(0.01, np.nan, None, 0.1, hints[0])
    assert message == hints[0]
    assert stale_action(message) == ('publish the URDF there (robot_state_publisher does), or '
                                     'set robot_description')
    statuses = _statuses(stability_array(out, 0, NAMES, 'arm', hints=hints))
    assert [s.message for s in statuses] == list(hints)
    # Once it is there, the topic waits for nothing.
    taken = StabilityMonitor.from_values(dict(waiting, robot_description=planar()))
    assert taken.awaiting_description == '' and run(taken, stamps, q, dq, torque).valid.all()


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_stability_analyze_takes_the_description_the_recording_holds(tmp_path, capsys, storage):
    from crb_stability.recording import open_writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types['std_msgs/msg/String']
    stamps, q, dq, torque = stream()
    _, serialize = serializer(storage)
    bag = tmp_path / 'recorded'
    writer, add = open_writer(bag, storage)
    joints, described = add('/joint_states'), add('/robot_description', 'std_msgs/msg/String')
    # Recorded as ros2 bag record keeps a transient-local topic: first; an older one before it.
    writer.write(described, int(stamps[0]), store.serialize_cdr(String(data='<robot/>'),
                                                                'std_msgs/msg/String'))
    writer.write(described, int(stamps[0]) + 1, store.serialize_cdr(
        String(data=planar()), 'std_msgs/msg/String'))
    for s, p, v, e in zip(stamps, q, dq, torque):
        writer.write(joints, int(s) + 10 ** 6, serialize(int(s), NAMES, p, v, e))
    writer.close()
    params = tmp_path / 'arm.yaml'
    params.write_text('/**:\n  ros__parameters:\n    joint_names: [j1, j2]\n'
                      '    joint_stiffness: [2000.0, 1000.0]\n'
                      '    deflection_source: torque_sensor\n    vibration.enabled: false\n'
                      '    robot_description_topic: robot_description\n')
    out = tmp_path / 'out'
    assert main([str(bag), '--out', str(out), '--params-file', str(params)]) == 0
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['arm_description']['link_length_m'] == [L1, TOOL]
    with open(out / 'stability.csv', newline='') as handle:
        rows = [row for row in csv.DictReader(handle) if row['grade'] != 'stale']
    assert rows and all(row['gravity_torque'] for row in rows)
    # A recording without it: one error line saying what to give.
    params.write_text(params.read_text().replace('robot_description_topic: robot_description',
                                                 'robot_description_topic: /arm/description'))
    assert main([str(bag), '--out', str(tmp_path / 'none'), '--params-file', str(params)]) == 1
    assert capsys.readouterr().err.endswith(
        'stability_analyze: robot_description_topic /arm/description: the recording has no '
        'message there; give the URDF with --robot-description FILE\n')


def test_a_recorded_string_is_read_from_its_bytes_in_either_format(tmp_path):
    from crb_stability.errors import AnalysisError
    from crb_stability.recording.reader import _string, recorded_text
    header = b'\x00\x01\x00\x00'                              # CDR, little endian
    padded = header + (5).to_bytes(4, 'little') + b'abcd\x00' + b'\x00' * 3
    assert _string(padded, False, '/t') == 'abcd'
    assert _string((4).to_bytes(4, 'little') + b'abcd', True, '/t') == 'abcd'       # ROS 1
    assert _string(header + (1).to_bytes(4, 'little') + b'\x00', False, '/t') == ''
    assert _string((0).to_bytes(4, 'little'), True, '/t') == ''
    assert _string(header + (3).to_bytes(4, 'little') + b'a\xff\x00', False, '/t') == 'a\ufffd'
    with pytest.raises(AnalysisError, match='^topic /t: a message too short for a '
                                            'std_msgs/String$'):
        _string(header + b'\x05\x00\x00', False, '/t')
    with pytest.raises(AnalysisError, match='^topic /t: a std_msgs/String of 9 bytes in a '
                                            'message of 13$'):
        _string(header + (9).to_bytes(4, 'little') + b'abcde', False, '/t')
    # The topic of another type is named.
    _, serialize = serializer('mcap')
    bag = tmp_path / 'typed'
    write_messages(bag, 'mcap', [('/robot_description', 1, serialize(1, NAMES, [0, 0], [0, 0],
                                                                     [0, 0]))])
    with pytest.raises(AnalysisError, match='^topic /robot_description has type '
                                            'sensor_msgs/msg/JointState; expected '
                                            'std_msgs/msg/String$'):
        recorded_text([bag], '/robot_description')
    assert recorded_text([bag], '/other') is None
    # A ROS 1 bag's String, and a recorded message that is none, named by its topic.
    from crb_stability.recording import open_writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS1_NOETIC)
    one = tmp_path / 'one.bag'
    writer, add = open_writer(one, 'ros1')
    connection = add('/robot_description', 'std_msgs/msg/String')
    writer.write(connection, 1, store.serialize_ros1(store.types['std_msgs/msg/String'](
        data='<robot/>'), 'std_msgs/msg/String'))
    writer.close()
    assert recorded_text([one], 'robot_description') == '<robot/>'
    broken = tmp_path / 'broken'
    writer, add = open_writer(broken, 'mcap')
    writer.write(add('/robot_description', 'std_msgs/msg/String'), 1, b'\x00\x01')
    writer.close()
    with pytest.raises(AnalysisError, match='^topic /robot_description: a message too short'):
        recorded_text([broken], 'robot_description')


def _with_model(**changes):
    """Return values() with the paper's model of its first two joints (the mode's constants)."""
    from crb_stability.params import MODEL_SPECS, read_params_file
    paper = read_params_file(None)
    model = {spec.name: (paper[spec.name][:2] if spec.kind == 'joint_array' else paper[spec.name])
             for spec in MODEL_SPECS if spec.name not in (
                 'joint_names', 'joint_stiffness', 'link_length', 'inertia_without_payload',
                 'inertia_at_capacity')}
    return values(**dict(model, **{'vibration.enabled': True}, **changes))


def _modes_by_hand(v, inertia):
    """Return the natural frequency [rad/s] of lambda^3 + (c/I1) lambda^2 + ... (doc/model.md)."""
    b = (v['motor_efficiency'] * v['gearbox_efficiency'] * v['torque_constant']
         * np.array(v['gear_ratio']) / v['armature_resistance'])
    c = np.array(v['joint_damping']) + b * np.array(v['gear_ratio']) * v['back_emf_constant']
    i1, s = np.array(v['motor_side_inertia']), STIFFNESS
    natural = []
    for j in range(2):
        roots = np.roots([1.0, c[j] / i1[j], s[j] * (1 / i1[j] + 1 / inertia[j]),
                          c[j] * s[j] / (i1[j] * inertia[j])])
        natural.append(np.abs(roots[np.argmax(np.abs(roots.imag))]))
    return np.array(natural)


def test_the_models_mode_is_the_poses_for_the_vibration_and_diagnostics():
    # Before: the mode at q = 0 (M_ii(0)) whatever the pose. A motor side as heavy as the
    # arm's (the paper's 0.002-0.024 kg m^2 would make it the motor side's mode, hardly moved).
    stamps, q, dq, torque = stream()
    v = _with_model(motor_side_inertia=[5.0, 0.1])
    monitor = StabilityMonitor.from_values(v)
    assert monitor.vibration_feed.pose_modes is None         # before any position
    run(monitor, stamps[:600], q[:600], dq[:600], torque[:600])
    for end in (600, len(stamps)):
        if end > 600:
            run(monitor, stamps[600:], q[600:], dq[600:], torque[600:])
        inertia = closed_form(q[end - 1], dq[end - 1], 0 * dq[end - 1])[0]
        natural, ratio = monitor.vibration_feed.pose_modes
        np.testing.assert_allclose(natural, _modes_by_hand(v, inertia), rtol=1e-9)
        np.testing.assert_allclose(monitor.vibration.model_frequency, natural / (2 * np.pi))
    at_zero = _modes_by_hand(v, closed_form(np.zeros(2), np.zeros(2), np.zeros(2))[0])
    # joint 1's M_11 moves with q2 (M_22 of a planar arm's last link does not).
    assert abs(natural[0] / at_zero[0] - 1) > 0.005          # 0.8 % here
    # /diagnostics' analysis takes it; without a URDF (or a pose) it is the analysis as it is.
    from crb_stability.model import analyze_values, at_pose
    analysis, _ = analyze_values(dict(v, inertia_without_payload=[1.0, 1.0],
                                      inertia_at_capacity=[1.0, 1.0], link_length=[1.0, 1.0]))
    posed = at_pose(analysis, monitor.vibration_feed.pose_modes)
    np.testing.assert_array_equal(posed.natural_frequency, natural)
    np.testing.assert_array_equal(posed.damping_ratio, ratio)
    np.testing.assert_array_equal(posed.poles, analysis.poles)
    assert at_pose(analysis, None) is analysis and at_pose(None, (natural, ratio)) is None


def test_a_payload_attached_at_runtime_moves_the_poses_mode_at_once():
    stamps, q, dq, torque = stream()
    payload = {'payload_mass': 3.0, 'payload_center_of_mass': [0.1, 0.0, 0.0]}
    v = _with_model(motor_side_inertia=[5.0, 0.1], **payload)
    monitor = StabilityMonitor.from_values(v)
    run(monitor, stamps, q, dq, torque)
    carried = StabilityMonitor.from_values(dict(v, payload_attached=True)).description
    monitor.reconfigure(monitor.arm, monitor.classifier, description=carried)
    # parallel axis: 3 kg at TOOL + 0.1 from j2, at |r| from j1, at the last pose
    reach = TOOL + 0.1
    r2 = L1 ** 2 + reach ** 2 + 2 * L1 * reach * np.cos(q[-1, 1])
    inertia = closed_form(q[-1], 0 * dq[-1], 0 * dq[-1])[0] + 3.0 * np.array([r2, reach ** 2])
    natural, _ = monitor.vibration_feed.pose_modes
    np.testing.assert_allclose(natural, _modes_by_hand(v, inertia), rtol=1e-9)
    np.testing.assert_allclose(monitor.vibration.model_frequency, natural / (2 * np.pi))


def test_the_analysers_poses_give_m_ii_at_each_estimates_own_stamp():
    # --identify's inertia per ringdown: M_ii(q) (closed form) at the last joint state up to
    # each estimate's stamp, each joint's position held across a NaN; before any, NaN.
    stamps, moving, dq, torque = stream()
    q = moving.copy()
    q[20:40, 1] = np.nan                             # joint 2's position lost for 20 samples
    monitor = StabilityMonitor.from_values(values(**{'vibration.enabled': True}))
    feed = monitor.vibration_feed
    assert np.isnan(feed.arm_inertia_at(stamps[:2])).all()         # not kept: NaN
    feed.keep_poses()
    run(monitor, stamps[:600], q[:600], dq[:600], torque[:600])

    def m_ii(pose):
        return closed_form(pose, np.zeros(2), np.zeros(2))[0]
    # Asked for none, then twice at the first sample: the first sample stays.
    assert feed.arm_inertia_at(np.zeros(0, dtype=np.int64)).shape == (0, 2)
    for _ in range(2):
        np.testing.assert_allclose(feed.arm_inertia_at([stamps[0]])[0], m_ii(q[0]), rtol=1e-9)
    asked = np.array([stamps[0] - 1, stamps[10], stamps[30] + 1, stamps[300] + 1])
    inertia = feed.arm_inertia_at(asked)
    assert np.isnan(inertia[0]).all()
    np.testing.assert_allclose(inertia[1], m_ii(q[10]), rtol=1e-9)
    np.testing.assert_allclose(inertia[2], m_ii([q[30, 0], q[19, 1]]), rtol=1e-9)
    np.testing.assert_allclose(inertia[3], m_ii(q[300]), rtol=1e-9)
    assert abs(m_ii([q[30, 0], q[19, 1]])[0] / m_ii(moving[30])[0] - 1) > 1e-4   # held
    # Later estimates, after more joint states: what was before the last stamp asked is
    # forgotten, the pose at it kept.
    run(monitor, stamps[600:], q[600:], dq[600:], torque[600:])
    later = feed.arm_inertia_at([stamps[300] + 2, stamps[650], stamps[-1] + 5])
    np.testing.assert_allclose(later, [m_ii(q[300]), m_ii(q[650]), m_ii(q[-1])], rtol=1e-9)
    assert feed._poses[0][0][0] == stamps[-1]
    assert np.isnan(feed.arm_inertia_at(np.zeros(0, dtype=np.int64))).shape == (0, 2)


def test_no_inertia_while_a_joint_has_had_no_position_yet():
    stamps, q, dq, torque = stream()
    q = q.copy()
    q[:10, 1] = np.nan                               # joint 2 without a position at first
    monitor = StabilityMonitor.from_values(values(**{'vibration.enabled': True}))
    feed = monitor.vibration_feed
    feed.keep_poses()
    run(monitor, stamps[:300], q[:300], dq[:300], torque[:300])
    inertia = feed.arm_inertia_at([stamps[5], stamps[100]])
    assert np.isnan(inertia[0]).all()                # M_11 needs q2 too
    np.testing.assert_allclose(inertia[1], closed_form(q[100], np.zeros(2), np.zeros(2))[0],
                               rtol=1e-9)


def test_the_poses_start_anew_where_the_stamps_go_back():
    stamps, q, dq, torque = stream()
    monitor = StabilityMonitor.from_values(values(**{'vibration.enabled': True}))
    feed = monitor.vibration_feed
    feed.keep_poses()
    run(monitor, stamps[600:900], q[600:900], dq[600:900], torque[600:900])
    # A recording's second part stamped 3 s earlier (a restart: max_sample_gap 0.5 s).
    run(monitor, stamps[:100], q[:100], dq[:100], torque[:100])
    inertia = feed.arm_inertia_at([stamps[50], stamps[300], stamps[899]])

    def m_ii(k):
        return closed_form(q[k], np.zeros(2), np.zeros(2))[0]
    # After the new part's last sample the pose is its own: the old part is gone.
    np.testing.assert_allclose(inertia, [m_ii(50), m_ii(99), m_ii(99)], rtol=1e-9)


def test_without_a_urdf_no_pose_is_kept():
    from crb_stability.params import read_params_file
    v = resolve(dict(read_params_file(None), **{'vibration.enabled': True}), MONITOR_PARAMETERS)
    feed = StabilityMonitor.from_values(v).vibration_feed
    feed.keep_poses()
    assert feed._poses is None and np.isnan(feed.arm_inertia_at([1, 2])).all()
