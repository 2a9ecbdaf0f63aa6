"""Assessments as /stability statuses: the fields, levels and messages the README promises."""

import math

from crb_stability.model import analyze
from crb_stability.monitor import (array_stamp, Assessments, ERROR, input_status, joint_statuses,
                                   OK, stability_array, stability_scores, STALE, WARN,
                                   WindowAdvice, with_modal_analysis)
from crb_stability.monitor.statuses import stale_reason
from crb_stability.params import load_robot_params
import numpy as np
import pytest

from test_monitor import feed, make_monitor, NAMES, one, T0


@pytest.fixture(scope='module')
def classifier():
    from crb_stability.fuzzy import StabilityClassifier
    return StabilityClassifier.default()


def _assessments(valid, grade, score=0.5, frozen=math.nan, age=0.1, stamp=-1, now=7):
    n = len(valid)
    full = (lambda v: np.full((1, n), v))
    return Assessments(valid=np.array([valid]), acceleration=full(0.25), deflection=full(0.125),
                       moment_of_inertia=full(2.0), score=full(score),
                       grade=np.array([grade] * n)[None, :], index=full(3.0), age=full(age),
                       frozen_for=full(frozen), stamp_ns=np.array([stamp]),
                       now_ns=np.array([now]), requested=np.array([False]))


def _decode(data, message_type):
    from rclpy.serialization import deserialize_message
    return deserialize_message(data, message_type)


def test_graded_status_fields():
    (level, name, message, hardware, values), = joint_statuses(
        _assessments([True], 'medium', 0.5), 0, ['j'], 'arm', prefix='monitor_node: ')
    assert (level, name, hardware) == (WARN, 'monitor_node: j', 'arm')
    assert message == 'medium stability (score 0.500)'
    assert values == [('grade', 'medium'), ('score', '0.5'), ('index', '3.0'),
                      ('acceleration', '0.25'), ('deflection', '0.125'),
                      ('moment_of_inertia', '2.0')]
    (level, *_), = joint_statuses(_assessments([True], 'high', 0.9), 0, ['j'], 'arm')
    assert level == OK


def test_stale_statuses_carry_only_the_grade_and_say_why():
    (level, _, message, _, values), = joint_statuses(_assessments([False], 'low', age=1.5), 0,
                                                     ['j'], 'arm')
    assert (level, values) == (STALE, [('grade', 'stale')])
    assert message == 'no valid data for 1.50 s'
    assert stale_reason(math.inf, math.nan) == 'no valid data yet'
    assert stale_reason(math.inf, math.nan, hint='unnamed') == 'never named by a joint state'
    assert stale_reason(math.inf, math.nan, hint='motor_states').startswith(
        'waiting for motor_states: deflection_source dual_encoder reads the motor-side encoders')
    assert stale_reason(0.2, 2.04) == 'values frozen for 2.0 s while stamps advance'
    advice = WindowAdvice(5.0, 1, 5, 0.9)
    assert stale_reason(0.1, math.nan, advice, 0.1) == (
        'no acceleration estimate: estimation_window 0.1 s holds 1 sample(s) at the observed '
        '5 Hz, the fit needs 5: set estimation_window to at least 0.9 s')


def test_the_array_stamp_is_the_joint_states_or_the_assessments():
    assert array_stamp(_assessments([True], 'low', stamp=-1, now=7), 0) == 7
    assert array_stamp(_assessments([True], 'low', stamp=5, now=7), 0) == 5
    assert array_stamp(_assessments([True], 'low', stamp=0, now=7), 0) == 0   # time 0 is a time


def test_a_joint_state_stamped_zero_is_a_valid_stamp(classifier):
    # Simulated time starts at 0: the newest stamp used is then 0.0 s, not "none".
    monitor = make_monitor(classifier)
    monitor.process(motor_states=one((0, NAMES, [0.0] * 6, [], []), 5), now_ns=5)
    monitor.process(joint_states=one((0, NAMES, [0.0] * 6, [0.0] * 6, []), 5), now_ns=5)
    assert dict(input_status(monitor, 'm: input', 'arm', 0.1)[4])['last_valid_stamp'] == '0.0'


def test_without_a_prefix_the_name_is_the_joints():
    (_, name, *_), = joint_statuses(_assessments([True], 'low'), 0, ['elbow'], 'arm')
    assert name == 'elbow'


def test_a_stale_joint_with_window_advice_says_which_window_to_use():
    advice = WindowAdvice(5.0, 1, 5, 0.9)
    (level, _, message, _, _), = joint_statuses(_assessments([False], 'low'), 0, ['j'], 'arm',
                                                advice=advice, window_s=0.1)
    assert level == STALE
    assert message == stale_reason(0.1, math.nan, advice, 0.1)
    assert 'estimation_window 0.1 s' in message and 'at least 0.9 s' in message


def test_stability_array_and_scores_decode_as_the_messages():
    advice = WindowAdvice(5.0, 1, 5, 0.9)
    assessments = _assessments([True, False], 'high', score=0.875, stamp=3 * 10 ** 9 + 5)
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray
    array = _decode(stability_array(assessments, 0, ['a', 'b'], 'arm', advice, 0.1),
                    DiagnosticArray)
    assert (array.header.stamp.sec, array.header.stamp.nanosec) == (3, 5)
    assert [s.name for s in array.status] == ['a', 'b']
    assert [s.level for s in array.status] == [bytes([OK]), bytes([STALE])]
    assert array.status[0].message == 'high stability (score 0.875)'
    assert array.status[1].message.startswith('no acceleration estimate: estimation_window 0.1')
    scores = _decode(stability_scores(assessments, 0), Float64MultiArray)
    assert scores.data[0] == 0.875 and math.isnan(scores.data[1])
    assert (scores.layout.dim[0].label, scores.layout.dim[0].size) == ('joints', 2)


def test_stability_array_of_graded_joints_is_the_statuses_as_rosbags_serializes():
    # Every joint graded: /stability is encoded column by column; its bytes are still those
    # of joint_statuses' statuses, for values of every length (every padding).
    from test_cdr import _rosbags_array
    rng = np.random.default_rng(5)
    names = ['a', 'bb', 'ccc', 'dddd', 'eeeee']
    for trial in range(40):
        size = (1, len(names))
        values = {field: rng.random(size) * 10.0 ** rng.integers(-9, 4, size)
                  for field in ('acceleration', 'deflection', 'moment_of_inertia', 'index')}
        assessments = Assessments(
            valid=np.ones(size, dtype=bool), score=rng.random(size),
            grade=rng.choice(['low', 'medium', 'high'], size), age=np.full(size, 0.1),
            frozen_for=np.full(size, math.nan), stamp_ns=np.array([T0 + trial]),
            now_ns=np.array([T0 + trial]), requested=np.array([False]), **values)
        hardware_id = 'arm' + 'x' * (trial % 4)
        assert stability_array(assessments, 0, names, hardware_id) == _rosbags_array(
            T0 + trial, joint_statuses(assessments, 0, names, hardware_id))


def test_input_status_is_ok_for_clean_input_and_warns_with_rejections(classifier):
    monitor = make_monitor(classifier)
    end, _ = feed(monitor, 20)
    level, name, message, hardware, values = input_status(monitor, 'm: input', 'arm', 0.1, 99.5)
    values = dict(values)
    assert (level, name, message, hardware) == (OK, 'm: input', 'all input valid', 'arm')
    assert values['received_joint_states'] == values['accepted_joint_states'] == '20'
    assert values['paired_exact'] == '20' and values['rejected_length_mismatch'] == '0'
    assert values['input_rate_hz'] == '99.5'
    assert values['last_valid_stamp'] == repr((end - 10 ** 7) * 1e-9)
    assert values['pending_joint_states'] == '0' and values['estimator_restarts'] == '0'
    # An ignored unknown joint does not warn; a rejected message does.
    monitor.process(joint_states=one((end, NAMES + ('extra',), [0.0] * 7, [0.0] * 7, []),
                                     end), now_ns=end)
    assert input_status(monitor, 'm: input', 'arm', 0.1)[0] == OK
    monitor.process(joint_states=one((end + 1, NAMES, [0.0] * 5, [], []), end), now_ns=end)
    level, _, message, _, values = input_status(monitor, 'm: input', 'arm', 0.1)
    assert (level, message) == (WARN, '1 message rejected; ignored (not in joint_names): extra')
    assert dict(values)['rejected_length_mismatch'] == '1'
    assert 'input_rate_hz' not in dict(values)
    monitor.process(joint_states=one((end + 2, NAMES, [0.0] * 5, [], []), end), now_ns=end)
    assert input_status(monitor, 'm: input', 'arm', 0.1)[1:3] == (
        'm: input', '2 messages rejected; ignored (not in joint_names): extra')


@pytest.mark.parametrize('source', ['dual_encoder', 'model'])
def test_input_status_warns_while_no_motor_state_has_come(classifier, source):
    monitor = make_monitor(classifier, deflection_source=source)
    # Joint states only, as at start when DDS has matched joint_states and not motor_states yet.
    for k in range(3):
        stamp = T0 + k * 10_000_000
        monitor.process(joint_states=one((stamp, NAMES, [0.0] * 6, [0.0] * 6, []), stamp),
                        now_ns=stamp + 60_000_000)
    level, _, message, _, values = input_status(monitor, 'm: input', 'arm', 0.1)
    if source == 'model':                      # no motor states needed: nothing to wait for
        assert (level, message) == (OK, 'all input valid')
        return
    assert (level, message) == (WARN, 'no motor state yet: deflection not updated')
    assert dict(values)['unpaired_before_motor_states'] == '3'
    # Once motor states come, the joint states before them were no rejections: OK again.
    feed(monitor, 20, start=T0 + 30_000_000)
    level, _, message, _, values = input_status(monitor, 'm: input', 'arm', 0.1)
    assert (level, message) == (OK, 'all input valid')
    assert dict(values)['rejected_no_motor_state'] == '0'
    assert dict(values)['unpaired_before_motor_states'] == '3'


def test_input_status_without_data_and_with_a_too_short_window(classifier):
    monitor = make_monitor(classifier)
    level, _, _, _, values = input_status(monitor, 'm: input', 'arm', 0.1)
    assert level == OK and dict(values)['last_valid_stamp'] == 'none'
    # Joint states 200 ms apart: a 0.1 s window holds one sample; the status says so.
    for k in range(12):
        stamp = T0 + k * 200_000_000
        monitor.process(joint_states=one((stamp, NAMES, [0.01 * k] * 6, [0.1] * 6, []), stamp),
                        now_ns=stamp)
    level, _, message, _, values = input_status(monitor, 'm: input', 'arm', 0.1)
    values = dict(values)
    assert level == WARN and message.startswith('estimation_window 0.1 s holds 1 sample')
    assert float(values['observed_rate_hz']) == pytest.approx(5.0)
    assert float(values['suggested_estimation_window']) == pytest.approx(0.7)  # 3.5 periods


def test_modes_are_added_to_each_status_and_an_unstable_joint_is_an_error():
    import dataclasses
    robot = load_robot_params()
    statuses = joint_statuses(_assessments([True] * 6, 'high', 0.9), 0, list(robot.joint_names),
                              'arm')
    modes = analyze(robot)
    out = with_modal_analysis(statuses, modes)
    for j, (level, name, message, _, values) in enumerate(out):
        assert (level, name, message) == statuses[j][:3]
        assert values[:6] == statuses[j][4]
        # In Hz, as every frequency published (it was rad/s beside the vibration status's Hz).
        hz = float(modes.natural_frequency[j]) / (2 * math.pi)
        assert values[6:] == [('natural_frequency_hz', repr(hz)),
                              ('damping_ratio', repr(float(modes.damping_ratio[j]))),
                              ('decay_rate', repr(float(modes.decay_rate[j]))),
                              ('certified_decay_rate',
                               repr(float(modes.certified_decay_rate[j])))]
    damping = robot.joint_damping.copy()
    damping[2] = -50.0
    unstable = analyze(dataclasses.replace(robot, joint_damping=damping))
    out = with_modal_analysis(statuses, unstable)
    assert [level for level, *_ in out] == [OK, OK, ERROR, OK, OK, OK]
    assert out[2][2] == f'model {unstable.reason[2]}; high stability (score 0.900)'
    assert out[2][2].startswith('model not asymptotically stable: damping Ct + k_e = ')


def _published_statuses(classifier):
    """Return every status monitor_node publishes on /diagnostics, built as it builds them."""
    from crb_stability.vibration import VibrationMonitor, VibrationSettings, vibration_statuses
    robot = load_robot_params()
    names = list(robot.joint_names)
    monitor = make_monitor(classifier)
    end, _ = feed(monitor, 50)
    statuses = with_modal_analysis(joint_statuses(monitor.assess(end), 0, names, 'arm',
                                                  'monitor_node: '), analyze(robot))
    # A sustained 10 Hz oscillation on every joint: a vibration status with all its keys.
    t = np.arange(12_000) / 1000.0
    x = 3e-3 * np.sin(2 * np.pi * 10.0 * t)[:, None] * np.ones(6)
    vibration = VibrationMonitor(VibrationSettings(rate_hz=1.0), np.ones(6), 'deflection')
    vibration.add(T0 + np.round(t * 1e9).astype(np.int64), x, np.zeros(t.size, dtype=bool))
    estimates = vibration.take()
    statuses += vibration_statuses(estimates, len(estimates) - 1, names, 'arm', 'monitor_node: ',
                                   ' vibration', analyze(robot))
    statuses.append(input_status(monitor, 'monitor_node: input', 'monitor_node', 0.1, 100.0))
    return statuses


def test_every_diagnostics_key_is_documented_with_its_unit(classifier):
    # The joint status carried natural_frequency in rad/s beside the vibration status's
    # model_natural_frequency in Hz, and no key said its unit.
    from pathlib import Path
    text = (Path(__file__).resolve().parent.parent / 'doc' / 'topics.md').read_text()
    table = text.split('**Keys and units**', 1)[1].split('\n## ', 1)[0]
    documented = set()
    for row in table.splitlines()[4:]:
        documented.update(part.strip('` ') for part in row.split('|')[1].split(','))
    keys = {key for *_, values in _published_statuses(classifier) for key, _ in values}
    keys.add('diagnostics_levels')
    assert 'natural_frequency' not in keys and 'natural_frequency_hz' in keys
    assert 'frequency_low' in keys and 'model_natural_frequency' in keys

    def covered(key):
        generic = {'received_<topic>': 'received_', 'accepted_<topic>': 'accepted_',
                   'rejected_<reason>': 'rejected_', '*_low': '_low', '*_high': '_high'}
        return key in documented or any(key.startswith(p) if p.endswith('_') else
                                        key.endswith(p) for d, p in generic.items()
                                        if d in documented)
    assert [key for key in sorted(keys) if not covered(key)] == []


def _generic_analyzer_name(analyzer, path, name):
    """
    Return the name diagnostic_aggregator's GenericAnalyzer gives ``name``, or None.

    Its rules (diagnostic_aggregator/src/generic_analyzer.cpp, status_item.hpp): a match by
    regex (std::regex_match: the whole name), expected, name, startswith or contains
    (find_and_remove_prefix both matches as startswith and is chaff); the output is the path,
    '/', the name with '/' turned into spaces, its leading chaff removed, then one ':' and
    every leading space.
    """
    import re
    starts = analyzer.get('startswith', []) + analyzer.get('find_and_remove_prefix', [])
    matched = (any(re.fullmatch(r, name) for r in analyzer.get('regex', []))
               or name in analyzer.get('expected', []) + analyzer.get('name', [])
               or any(name.startswith(s) for s in starts)
               or any(c in name for c in analyzer.get('contains', [])))
    if not matched:
        return None
    item = name.replace('/', ' ')
    for chaff in analyzer.get('remove_prefix', []) + analyzer.get('find_and_remove_prefix', []):
        chaff = chaff.replace('/', ' ')
        item = item[len(chaff):] if item.startswith(chaff) else item
        item = item[1:] if item.startswith(':') else item
        item = item.lstrip(' ')
    return f'/{path}/{analyzer["path"]}/{item}'


def test_the_example_aggregator_files_every_status_once_under_a_clean_name(classifier):
    from pathlib import Path
    import yaml
    config = yaml.safe_load((Path(__file__).resolve().parent.parent / 'config'
                             / 'diagnostic_aggregator.yaml').read_text())['analyzers']
    params = config['ros__parameters']
    analyzers = {k: v for k, v in params.items() if isinstance(v, dict)}
    assert all(a['type'] == 'diagnostic_aggregator/GenericAnalyzer' for a in analyzers.values())
    names = [name for _, name, *_ in _published_statuses(classifier)] + ['sim_node: input']
    placed = {}
    for name in names:
        found = [out for a in analyzers.values()
                 if (out := _generic_analyzer_name(a, params['path'], name))]
        assert len(found) == 1, (name, found)
        placed[name] = found[0]
    assert placed['monitor_node: joint_1'] == '/Arm/Stability/joint_1'
    assert placed['monitor_node: joint_6 vibration'] == '/Arm/Vibration/joint_6 vibration'
    assert placed['monitor_node: input'] == '/Arm/Monitor input/input'
    assert placed['sim_node: input'] == '/Arm/Simulator/input'


def test_graded_joints_are_ok_as_faults_and_the_paper_design_defaults_to_faults():
    from crb_stability.monitor import as_faults, levels_in_force
    statuses = joint_statuses(_assessments([True, True, False], 'low', 0.1), 0,
                              ['a', 'b', 'c'], 'arm')
    assert [s[0] for s in statuses] == [ERROR, ERROR, STALE]
    faults = as_faults(statuses)
    assert [s[0] for s in faults] == [OK, OK, STALE]
    assert faults[0][2] == statuses[0][2] == 'low stability (score 0.100)'
    assert ('grade', 'low') in faults[0][4] and ('diagnostics_levels', 'faults') in faults[0][4]
    assert faults[2][4] == [('grade', 'stale')]
    # A model not certified stable stays ERROR under faults (applied after as_faults).
    robot = load_robot_params()
    import dataclasses
    damping = robot.joint_damping.copy()
    damping[0] = -50.0
    unstable = analyze(dataclasses.replace(robot, joint_damping=damping))
    out = with_modal_analysis(as_faults(joint_statuses(
        _assessments([True] * 6, 'medium'), 0, list(robot.joint_names), 'arm')), unstable)
    assert out[0][0] == ERROR and [s[0] for s in out[1:]] == [OK] * 5
    assert [levels_in_force('auto', kind) for kind in ('paper', 'calibrated', 'fis', 'custom')] \
        == ['faults', 'grades', 'grades', 'grades']
    assert levels_in_force('grades', 'paper') == 'grades'
    assert levels_in_force('faults', 'calibrated') == 'faults'
