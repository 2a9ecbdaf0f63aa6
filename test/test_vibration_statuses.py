"""
Vibration estimates in words and as statuses (vibration.statuses), field by field.

Each message is written out as doc/vibration.md's table gives it; the CDR bytes are read back
by rclpy's own deserializer.
"""

import math
from types import SimpleNamespace

from crb_stability.model import analyze
from crb_stability.params import load_robot_params
from crb_stability.serde import ERROR, OK, STALE, WARN
from crb_stability.vibration import VibrationSettings
from crb_stability.vibration.bands import BandPlan
from crb_stability.vibration.cause import CAUSES
from crb_stability.vibration.estimate import ESTIMATES, NOTES
from crb_stability.vibration.statuses import (message_of, vibration_array,
                                              vibration_frequencies, vibration_statuses)
import numpy as np
import pytest

SETTINGS = VibrationSettings(max_frequency=20.0, amplitude_warn=1e-3, min_cycles=5.0)
NAN = math.nan


def case(**fields):
    """Return the keyword arguments as a dict (a case's fields)."""
    return fields


def row(**fields):
    """Return one joint's estimate: an oscillation at 10 Hz unless told otherwise."""
    values = case(note=NOTES.index(''), cause=CAUSES.index('mechanical'), age=0.05,
                  duration=10.0, observed_low=0.5, frequency=10.0, amplitude=5e-4,
                  damping_ratio=0.0505, level=OK, estimate=ESTIMATES.index('ringdown'),
                  cycles=9.6, above_warn=False, rate_too_low=False)
    values.update(fields)
    return SimpleNamespace(**values)


def message(**fields):
    """Return the message of :func:`row` with ``fields`` at 200 Hz, no model, no plan."""
    return message_of(row(**fields), SETTINGS, 200.0)


@pytest.mark.parametrize('fields, expected', [
    (case(), 'decaying oscillation at 10 Hz: damping ratio 0.0505 over 9.6 cycles '
             '(mechanical)'),
    (case(level=ERROR, damping_ratio=-0.02, amplitude=2.1e-3, estimate=3),
     'growing oscillation at 10 Hz: damping ratio -0.02, tip amplitude 2.1 mm (mechanical)'),
    (case(level=ERROR, damping_ratio=NAN, amplitude=NAN, estimate=3),
     'growing oscillation at 10 Hz: damping ratio –, tip amplitude – mm (mechanical)'),
    (case(level=WARN, above_warn=True, amplitude=3e-3, estimate=2, cause=3),
     'sustained oscillation at 10 Hz: tip amplitude 3 mm above vibration.amplitude_warn 1 mm '
     'for 5 cycles (unknown)'),
    (case(frequency=3.0, amplitude=4e-4, estimate=2, cause=2),
     'oscillation at 3 Hz, tip amplitude 0.4 mm below vibration.amplitude_warn (command)'),
    (case(amplitude=NAN, estimate=3),
     'oscillation at 10 Hz, tip amplitude – mm below vibration.amplitude_warn (mechanical)'),
    (case(amplitude=1e-3, estimate=3, damping_ratio=0.0173, cause=3),      # at the limit
     'transient oscillation at 10 Hz: tip amplitude 1 mm, damping ratio 0.0173 (unknown)'),
    (case(damping_ratio=7e-5, cycles=12.25),               # small numbers in exponent form
     'decaying oscillation at 10 Hz: damping ratio 7e-05 over 12.2 cycles (mechanical)'),
    (case(level=ERROR, damping_ratio=-1.5e-5, amplitude=2e-8, estimate=3),
     'growing oscillation at 10 Hz: damping ratio -1.5e-05, tip amplitude 2e-05 mm '
     '(mechanical)'),
    (case(level=WARN, above_warn=True, amplitude=2e-8, estimate=2),
     'sustained oscillation at 10 Hz: tip amplitude 2e-05 mm above vibration.amplitude_warn '
     '1 mm for 5 cycles (mechanical)'),
    (case(amplitude=2e-8, estimate=2),
     'oscillation at 10 Hz, tip amplitude 2e-05 mm below vibration.amplitude_warn '
     '(mechanical)'),
    (case(amplitude=7.99e-4, estimate=3, damping_ratio=NAN),
     'oscillation at 10 Hz, tip amplitude 0.799 mm below vibration.amplitude_warn '
     '(mechanical)'),
])
def test_an_oscillations_message(fields, expected):
    assert message(**fields) == expected


@pytest.mark.parametrize('fields, expected', [
    (case(note=NOTES.index('no oscillation')), 'no oscillation'),
    (case(note=NOTES.index('no fit')), 'a spectral peak that no damped oscillation fits'),
    (case(note=NOTES.index('stale'), age=math.inf), 'no valid data yet'),
    (case(note=NOTES.index('stale'), age=1.2), 'no valid data for 1.20 s'),
    (case(note=NOTES.index('collecting')), 'collecting: the joint-state rate is not known yet'),
])
def test_a_message_without_an_oscillation(fields, expected):
    assert message(**fields) == expected


def test_collecting_says_what_the_window_waits_for():
    plan = BandPlan(SETTINGS, 200.0)
    assert message_of(row(note=NOTES.index('collecting'), duration=0.05), SETTINGS, 200.0,
                      plan=plan) == ('collecting: the window holds 0.05 s, 3 cycles of 20 Hz '
                                     'need 0.15 s')
    # At 40 Hz the band reaches 10 Hz, below a min_frequency of 15: no band at all.
    empty = BandPlan(VibrationSettings(max_frequency=20.0, min_frequency=15.0), 40.0)
    assert not empty.bands
    assert message_of(row(note=NOTES.index('collecting')), SETTINGS, 200.0, plan=empty) == \
        'collecting: the joint-state rate is not known yet'


def test_what_lies_below_the_lowest_band_seen_so_far_is_said():
    lowest = SETTINGS.min_frequency
    assert message(note=NOTES.index('no oscillation'), observed_low=2.5) == (
        'no oscillation above 2.5 Hz so far (3 cycles of 0.5 Hz need 6 s)')
    assert message(note=NOTES.index('no fit'), observed_low=2.5) == (
        'a spectral peak that no damped oscillation fits above 2.5 Hz so far (3 cycles of '
        '0.5 Hz need 6 s)')
    assert message(observed_low=2.5) == (
        'decaying oscillation at 10 Hz: damping ratio 0.0505 over 9.6 cycles (mechanical); '
        'nothing below 2.5 Hz seen yet (3 cycles of 0.5 Hz need 6 s)')
    # At the lowest frequency (to a part in 1e9), or not known: nothing to say.
    for observed in (lowest, lowest * (1 + 1e-10), lowest * (1 + 1e-9), NAN):
        assert message(note=NOTES.index('no oscillation'), observed_low=observed) == \
            'no oscillation'
    assert message(note=NOTES.index('no oscillation'), observed_low=lowest * (1 + 2e-9)) \
        .startswith('no oscillation above 0.5 Hz so far')


def test_a_rate_too_low_is_said_before_the_message_and_not_when_stale():
    assert message(note=NOTES.index('no oscillation'), rate_too_low=True) == (
        'joint-state rate too low: 200 Hz gives fewer than 4 samples per cycle of 20 Hz '
        '(needs 80 Hz); no oscillation')
    assert message_of(row(note=NOTES.index('no oscillation'), rate_too_low=True), SETTINGS,
                      20.0, model_frequency=31.0).startswith(
        'joint-state rate too low: 20 Hz gives fewer than 4 samples per cycle of 31 Hz '
        '(needs 124 Hz); ')
    assert message_of(row(note=NOTES.index('no oscillation'), rate_too_low=True), SETTINGS,
                      20.0, model_frequency=NAN).startswith(
        'joint-state rate too low: 20 Hz gives fewer than 4 samples per cycle of 20 Hz')
    assert message(note=NOTES.index('stale'), age=1.0, rate_too_low=True) == \
        'no valid data for 1.00 s'


def assessments_of(rows, stamp_ns=3 * 10 ** 9 + 5):
    """Return one instant of these joints' estimates, as VibrationMonitor gives them."""
    fields = ('level', 'frequency', 'frequency_low', 'frequency_high', 'damping_ratio',
              'damping_low', 'damping_high', 'amplitude', 'amplitude_low', 'amplitude_high',
              'cycles', 'cause', 'estimate', 'message')
    return SimpleNamespace(**{f: np.array([[r[f] for r in rows]], dtype=object if f ==
                                          'message' else float) for f in fields},
                           stamp_ns=np.array([stamp_ns]))


def joint(level=OK, frequency=10.0, **fields):
    """Return one joint's fields for :func:`assessments_of`."""
    values = case(level=level, frequency=frequency, frequency_low=9.5, frequency_high=10.5,
                  damping_ratio=0.05, damping_low=0.04, damping_high=0.06, amplitude=2e-3,
                  amplitude_low=1.5e-3, amplitude_high=2.5e-3, cycles=8.0,
                  cause=CAUSES.index('mechanical'), estimate=ESTIMATES.index('ringdown'),
                  message='m')
    values.update(fields)
    return values


def test_a_status_carries_every_value_with_its_interval_as_plain_decimals():
    statuses = vibration_statuses(assessments_of([joint()]), 0, ['joint_1'], 'arm',
                                  'monitor_node: ', ' vibration')
    level, name, text, hardware, values = statuses[0]
    assert (level, name, text, hardware) == (OK, 'monitor_node: joint_1 vibration', 'm', 'arm')
    assert values == [('cause', 'mechanical'), ('estimate', 'ringdown'),
                      ('frequency', '10.0'), ('frequency_low', '9.5'),
                      ('frequency_high', '10.5'), ('damping_ratio', '0.05'),
                      ('damping_ratio_low', '0.04'), ('damping_ratio_high', '0.06'),
                      ('amplitude', '0.002'), ('amplitude_low', '0.0015'),
                      ('amplitude_high', '0.0025'), ('cycles', '8.0'), ('cycles_low', '7.6'),
                      ('cycles_high', '8.4')]


def test_a_value_the_data_cannot_support_is_left_out_with_its_interval():
    values = vibration_statuses(assessments_of([joint(damping_ratio=NAN, amplitude=NAN)]), 0,
                                ['j'], 'arm')[0][4]
    keys = [k for k, _ in values]
    assert keys == ['cause', 'estimate', 'frequency', 'frequency_low', 'frequency_high',
                    'cycles', 'cycles_low', 'cycles_high']


def test_without_an_oscillation_or_when_stale_only_the_cause_and_estimate_are_given():
    rows = [joint(frequency=NAN, cause=0, estimate=0), joint(level=STALE)]
    statuses = vibration_statuses(assessments_of(rows), 0, ['a', 'b'], 'arm')
    assert [s[4] for s in statuses] == [[('cause', 'none'), ('estimate', '')],
                                        [('cause', 'mechanical'), ('estimate', 'ringdown')]]
    assert [s[1] for s in statuses] == ['a', 'b']


def test_a_joint_whose_grade_is_stale_reads_stale_with_its_reason():
    statuses = vibration_statuses(assessments_of([joint(), joint(level=ERROR)]), 0, ['a', 'b'],
                                  'arm', stale=['', 'waiting for effort'])
    assert [(s[0], s[2]) for s in statuses] == [(OK, 'm'), (STALE, 'waiting for effort')]
    assert len(statuses[0][4]) == 14 and len(statuses[1][4]) == 2


def test_the_models_mode_is_given_per_joint_in_hertz():
    robot = load_robot_params()
    model = analyze(robot)
    n = len(robot.joint_names)
    statuses = vibration_statuses(assessments_of([joint()] * n), 0, list(robot.joint_names),
                                  'arm', model=model)
    for j, (_, _, _, _, values) in enumerate(statuses):
        assert [k for k, _ in values[:3]] == ['cause', 'estimate', 'frequency']
        assert len(values) == 16
        given = dict(values)
        assert float(given['model_natural_frequency']) == pytest.approx(
            model.natural_frequency[j] / (2 * math.pi), rel=1e-15)
        assert float(given['model_damping_ratio']) == model.damping_ratio[j]


def _decode(data, message_type):
    from rclpy.serialization import deserialize_message
    return deserialize_message(data, message_type)


def test_the_array_and_the_frequencies_decode_as_the_messages():
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray
    a = assessments_of([joint(), joint(level=STALE), joint(frequency=NAN), joint(frequency=4.0)])
    array = _decode(vibration_array(a, 0, ['a', 'b', 'c', 'd'], 'arm'), DiagnosticArray)
    assert (array.header.stamp.sec, array.header.stamp.nanosec) == (3, 5)
    assert [s.name for s in array.status] == ['a', 'b', 'c', 'd']
    assert array.status[0].values[2].key == 'frequency' and array.status[0].values[2].value \
        == '10.0'
    frequencies = _decode(vibration_frequencies(a, 0), Float64MultiArray)
    assert frequencies.layout.dim[0].label == 'joints'
    got = np.array(frequencies.data)
    assert got[0] == 10.0 and np.isnan(got[1]) and np.isnan(got[2]) and got[3] == 4.0
    robot = load_robot_params()
    model = analyze(robot)
    with_model = _decode(vibration_array(a, 0, ['a', 'b', 'c', 'd'], 'arm', model=model,
                                         stale=['', '', 'waiting', '']), DiagnosticArray)
    assert with_model.status[0].values[-2].key == 'model_natural_frequency'
    assert with_model.status[2].level == bytes([STALE])
    assert with_model.status[2].message == 'waiting'
    stale = _decode(vibration_frequencies(a, 0, stale=['', '', '', 'waiting']),
                    Float64MultiArray)
    assert np.isnan(np.array(stale.data)[3]) and stale.data[0] == 10.0
