"""
Joint states as ros2_control's joint_state_broadcaster publishes them.

JSB sends velocity and effort at full length and fills the interfaces a joint lacks with NaN
(``kUninitializedValue``) in every message. Such a field is one the driver does not have: it is
absent, said once in the input status, and no rejection; a NaN among finite values still is.
"""

from crb_stability.monitor import (batch_of, input_status, Messages, MONITOR_PARAMETERS,
                                   StabilityMonitor, stale_hints)
from crb_stability.params import read_params_file, resolve
from crb_stability.serde import OK
import numpy as np

MS = 1_000_000
T0 = 1_700_000_000 * 10 ** 9
NAN = float('nan')


def run(velocity, effort, seconds=3.0, rate_hz=250.0, spoil=None):
    """Feed a moving arm's positions with the given velocity/effort fill; return the monitor."""
    values = resolve(dict(read_params_file(None), deflection_source='model'),
                     MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    names = tuple(values['joint_names'])
    count = int(seconds * rate_hz)
    stamps = T0 + np.round(np.arange(count) * 1e9 / rate_hz).astype(np.int64)
    t = (stamps - T0) * 1e-9
    messages = []
    for k in range(count):
        position = [0.1 * np.sin(t[k] + j) for j in range(6)]
        speed = [0.1 * np.cos(t[k] + j) for j in range(6)] if velocity == 'finite' else \
            [NAN] * 6
        messages.append((int(stamps[k]), names, position, speed,
                         [NAN] * 6 if effort == 'nan' else [1.0] * 6))
    if spoil is not None:
        messages[spoil] = messages[spoil][:3] + ([NAN] * 6,) + messages[spoil][4:]
    for block in range(0, count, 50):
        part = messages[block:block + 50]
        monitor.process(joint_states=Messages(batch_of(part), stamps[block:block + 50]),
                        now_ns=int(stamps[block + len(part) - 1]))
    return monitor, int(stamps[-1])


def test_a_position_only_jsb_stream_is_graded_and_its_nan_fields_said_once():
    # Before: NaN velocities were rejected as non_finite, the values replaced by NaN, and the
    # identical NaNs then read as frozen: every joint STALE "values frozen".
    monitor, end = run(velocity='nan', effort='nan')
    assert monitor.assess(end).valid.all()
    assert monitor.rejected['non_finite'] == monitor.rejected['frozen'] == 0
    level, _, message, _, _ = input_status(monitor, 'm: input', 'arm', 0.1)
    assert level == OK
    # The effort is not read with the model source (only a torque sensor's is).
    assert message == 'all input valid; velocity: not published (NaN)'


def test_positions_and_velocities_with_nan_effort_are_graded():
    monitor, end = run(velocity='finite', effort='nan')
    assert monitor.assess(end).valid.all()
    assert sum(monitor.rejected.values()) == 0
    assert monitor.unpublished_fields == []


def test_a_nan_among_finite_velocities_is_still_bad_data():
    monitor, end = run(velocity='finite', effort='finite', spoil=300)
    assert monitor.rejected['non_finite'] == 1
    assert monitor.unpublished_fields == []
    assert monitor.assess(end).valid.all()


def test_values_rejected_as_nan_are_never_called_frozen():
    # A torque sensor's effort NaN on every joint (JSB without an effort interface): a missing
    # field, no rejection (it was counted non_finite, its values replaced by NaN, and the
    # identical NaNs had then been counted as frozen too: "values frozen" for a missing field).
    values = resolve(dict(read_params_file(None), deflection_source='torque_sensor',
                          frozen_timeout=0.5), MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    names = tuple(values['joint_names'])
    stamps = T0 + np.arange(500, dtype=np.int64) * 4 * MS            # 2 s at 250 Hz
    messages = [(int(s), names, [1e-3 * k] * 6, [0.1] * 6, [NAN] * 6)
                for k, s in enumerate(stamps)]
    monitor.process(joint_states=Messages(batch_of(messages), stamps), now_ns=int(stamps[-1]))
    assert monitor.rejected['non_finite'] == 0
    assert monitor.rejected['frozen'] == 0
    assert monitor.unpublished_fields == ['effort: not published (NaN)']
    assert not monitor.assess(int(stamps[-1])).valid.any()        # no torque: no deflection


def _feed(monitor, messages, stamps):
    for block in range(0, len(messages), 50):
        part = messages[block:block + 50]
        monitor.process(joint_states=Messages(batch_of(part), stamps[block:block + len(part)]),
                        now_ns=int(stamps[block + len(part) - 1]))


def _arm_messages(names, count=500, rate_hz=250.0, effort=1.0, extra=()):
    """Return a moving arm's JSB messages (and ``extra`` joints appended), and their stamps."""
    stamps = T0 + np.round(np.arange(count) * 1e9 / rate_hz).astype(np.int64)
    t = (stamps - T0) * 1e-9
    return [(int(s), tuple(names) + tuple(extra),
             [0.1 * np.sin(t[k] + j) for j in range(6)] + [0.01] * len(extra),
             [NAN] * (6 + len(extra)), [effort] * (6 + len(extra)))
            for k, s in enumerate(stamps)], stamps


def test_a_gripper_inside_the_message_is_ignored_said_once_and_no_fault():
    # JSB with a gripper joint had logged "dropped or skipped input: unknown_joint" every 5 s
    # for good.
    values = resolve(dict(read_params_file(None), deflection_source='model'),
                     MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    messages, stamps = _arm_messages(values['joint_names'], extra=('gripper_finger_joint',))
    _feed(monitor, messages, stamps)
    assert monitor.assess(int(stamps[-1])).valid.all()
    level, _, message, _, _ = input_status(monitor, 'm: input', 'arm', 0.1)
    assert level == OK
    assert message == ('all input valid; velocity: not published (NaN); ignored (not in '
                       'joint_names): gripper_finger_joint')


def test_a_second_publisher_of_gripper_joints_only_leaves_the_input_status_ok():
    # A gripper driver of its own on /joint_states had left the input status WARN
    # ("450 messages rejected", no_known_joints) for good.
    values = resolve(dict(read_params_file(None), deflection_source='model'),
                     MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    arm, stamps = _arm_messages(values['joint_names'])
    gripper = [(s + 1000, ('left_finger', 'right_finger'), [0.01, 0.01], [0.0, 0.0], [0.0, 0.0])
               for s, *_ in arm[::5]]
    merged = sorted(arm + gripper)
    _feed(monitor, merged, np.array([m[0] for m in merged], dtype=np.int64))
    assert monitor.assess(int(stamps[-1])).valid.all()
    assert monitor.rejected['no_known_joints'] == len(gripper)       # counted all the same
    level, _, message, _, values_ = input_status(monitor, 'm: input', 'arm', 0.1)
    assert level == OK
    assert message.endswith('ignored (not in joint_names): left_finger, right_finger')
    assert ('rejected_no_known_joints', str(len(gripper))) in values_


def test_a_wrong_joint_names_still_shows_every_joint_never_named():
    values = resolve(dict(read_params_file(None), deflection_source='model'),
                     MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    messages, stamps = _arm_messages([f'arm_joint_{j}' for j in range(1, 7)])
    _feed(monitor, messages, stamps)
    assert not monitor.assess(int(stamps[-1])).valid.any()
    assert stale_hints(monitor) == ('unnamed',) * 6
    level, _, message, _, _ = input_status(monitor, 'm: input', 'arm', 0.1)
    assert 'arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4 and 2 more' in message


def test_without_motor_states_or_effort_the_stale_message_names_what_is_missing():
    # The default dual_encoder on an arm without motor_states had read "no joint state has
    # named this joint yet: check joint_names", though the names matched.
    from crb_stability.monitor import joint_statuses
    for source, hint in (('dual_encoder', 'waiting for motor_states'),
                         ('torque_sensor', 'waiting for effort')):
        values = resolve(dict(read_params_file(None), deflection_source=source),
                         MONITOR_PARAMETERS)
        monitor = StabilityMonitor.from_values(values)
        messages, stamps = _arm_messages(values['joint_names'], effort=NAN)
        _feed(monitor, messages, stamps)
        statuses = joint_statuses(monitor.assess(int(stamps[-1]) + 10 ** 9), 0,
                                  values['joint_names'], 'arm', hints=stale_hints(monitor))
        for _, _, message, _, _ in statuses:
            assert message.startswith(hint), message
            assert 'deflection_source' in message and 'joint_names' not in message


def test_effort_on_some_joints_only_grades_those_and_names_the_others():
    # A torque sensor on three joints: JSB fills the others' effort with NaN in every message.
    # Before: every message counted rejected non_finite, the input status WARN.
    values = resolve(dict(read_params_file(None), deflection_source='torque_sensor'),
                     MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    names = tuple(values['joint_names'])
    stamps = T0 + np.arange(750, dtype=np.int64) * 4 * MS
    messages = [(int(s), names, [0.1 * np.sin(k * 0.004 + j) for j in range(6)],
                 [0.1 * np.cos(k * 0.004 + j) for j in range(6)], [1.0] * 3 + [NAN] * 3)
                for k, s in enumerate(stamps)]
    for block in range(0, 750, 50):
        monitor.process(joint_states=Messages(batch_of(messages[block:block + 50]),
                                              stamps[block:block + 50]),
                        now_ns=int(stamps[block + 49]))
    assert monitor.assess(int(stamps[-1])).valid[0].tolist() == [True] * 3 + [False] * 3
    assert sum(monitor.rejected.values()) == 0
    level, _, message, _, _ = input_status(monitor, 'm: input', 'arm', 0.1)
    assert level == OK
    assert message == ('all input valid; effort: not published (NaN) on joint_4, joint_5, '
                       'joint_6')
    assert stale_hints(monitor) == ('', '', '', 'effort', 'effort', 'effort')
