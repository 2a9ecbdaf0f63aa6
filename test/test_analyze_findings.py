"""
The analysis's warnings (analyze.findings), case by case, in the words doc/analyze.md lists.

The summary is the analyser's dict; the monitor a plain record of the few facts the warnings
read (which joints were seen, the stamps, the vibration band), so that each case is built
exactly: test_analyze_warnings.py runs the same warnings end to end on recordings.
"""

from types import SimpleNamespace

from crb_stability.analyze import findings
from crb_stability.analyze.findings import find_warnings, warning, WARNING_CODES
import numpy as np
import pytest

NAMES = ['j1', 'j2', 'j3']
S = 10 ** 9
PAPER = {'kind': 'paper', 'source': "the paper's Table 6"}


def grades(low=0.0, medium=0.0, high=1.0, stale=0.0):
    """Return one joint's grade fractions."""
    return {'low': low, 'medium': medium, 'high': high, 'stale': stale}


def summary(joints=None, design=PAPER, received=100, accepted=100, not_increasing=0,
            **counts):
    """Return an analysis's summary with clean input unless told otherwise."""
    messages = {'received_joint_states': received, 'accepted_joint_states': accepted,
                'rejected_stamp_not_increasing': not_increasing, **counts}
    joints = joints or {n: grades(high=0.5, medium=0.5) for n in NAMES}
    return {'messages': messages, 'joints': joints,
            'design': design, 'window_advice': '', 'acceleration_advice': '',
            'messages_listed': 100, 'messages_unread': 0}


class Band:
    """The vibration monitor's facts a warning reads."""

    def __init__(self, min_frequency=0.5, note=None):
        self.settings = SimpleNamespace(min_frequency=min_frequency)
        self.note = note

    def above_note(self, joint_names):
        """Return the note (and check it is asked with the arm's joint names)."""
        assert joint_names == NAMES
        return self.note


def monitor(seen=(True, True, True), first=5 * S, newest=65 * S, vibration=None, others=(),
            light_links=None):
    """Return the monitor's facts: joints seen, first and newest stamps [ns], the band."""
    description = None if light_links is None else SimpleNamespace(light_links=light_links)
    return SimpleNamespace(layouts=SimpleNamespace(seen=list(seen), other_names=list(others)),
                           first_stamp_ns=first, newest_stamp_ns=newest, vibration=vibration,
                           arm=SimpleNamespace(joint_names=NAMES), description=description)


def codes(found):
    """Return the warnings' codes."""
    return [w['code'] for w in found]


def test_clean_input_has_no_warning():
    assert find_warnings(summary(), monitor()) == []
    assert find_warnings(summary(), monitor(vibration=Band())) == []


def test_a_warning_is_a_code_a_sentence_and_its_joints():
    made = warning('one_grade', 'm', ('a', 'b'))
    assert made == {'code': 'one_grade', 'message': 'm', 'joints': ['a', 'b']}
    assert warning('cut_off', 'm') == {'code': 'cut_off', 'message': 'm', 'joints': []}


def test_notes_from_the_reading_come_first_then_unread_messages():
    s = summary()
    s['messages_unread'] = 3
    note = warning('cut_off', 'cut off')
    found = find_warnings(s, monitor(), [note])
    assert found == [note, warning('messages_unread', '3 of the 100 messages the recording '
                                   'lists on the topics read could not be read (a damaged '
                                   'file?)')]


def test_joints_never_seen_are_named_with_the_names_seen_instead():
    found = find_warnings(summary(), monitor(seen=(True, False, True), others=('a', 'b')))
    assert found == [warning('missing_joints', 'j2 never appears in the recording, which names '
                             'instead: a, b; set joint_names to the names the driver '
                             'publishes', ['j2'])]
    two = find_warnings(summary(), monitor(seen=(False, False, True)))
    assert two[0]['message'].startswith('j1, j2 never appear in the recording, which names '
                                        'instead: no other names;')
    assert two[0]['joints'] == ['j1', 'j2']


def test_a_urdfs_links_without_mass_are_named_after_the_joints_never_seen():
    assert find_warnings(summary(), monitor(light_links=())) == []
    found = find_warnings(summary(), monitor(seen=(True, False, True), light_links=('l2', 'l3')))
    assert codes(found) == ['missing_joints', 'light_links']
    assert found[1] == warning('light_links', "the URDF's l2, l3 in the moving chain have no "
                               '<inertial>, or less than 1 g: their share of the moment of '
                               'inertia is nil; give them their masses and inertias')


@pytest.mark.parametrize('first, said', [(0, 'all zero'), (5 * S + 1, 'all 5.000000001 s')])
def test_stamps_that_never_advance_are_said_once(first, said):
    s = summary(received=100, accepted=1, not_increasing=99)
    found = find_warnings(s, monitor(first=first, newest=first))
    assert found == [warning('stamps_not_advancing', "the joint states' header stamps never "
                             f'advance ({said}): 99 of 100 were rejected as '
                             'stamp_not_increasing; the driver must stamp each message with '
                             'the time of its measurement')]


def test_two_messages_on_one_stamp_are_enough_to_say_it():
    found = find_warnings(summary(received=2, accepted=1, not_increasing=1),
                          monitor(newest=5 * S))
    assert codes(found) == ['stamps_not_advancing']
    assert '(all 5.000000000 s): 1 of 2 were rejected' in found[0]['message']


def test_stamps_not_advancing_needs_two_messages_a_rejection_and_one_stamp():
    # One message, no rejection for the stamp, or stamps that moved: not this warning.
    assert codes(find_warnings(summary(received=1, accepted=1, not_increasing=0),
                               monitor(newest=5 * S))) == []
    assert codes(find_warnings(summary(received=2, accepted=2), monitor(newest=5 * S))) == []
    assert codes(find_warnings(summary(received=2, accepted=1, not_increasing=1),
                               monitor(first=None, newest=None))) == []
    assert codes(find_warnings(summary(received=2, accepted=1, not_increasing=1),
                               monitor(newest=5 * S + 1))) == []


def test_mostly_rejected_input_is_said_with_its_reasons():
    s = summary(received=100, accepted=49, not_increasing=1, rejected_non_finite=50,
                rejected_too_old=0)
    assert find_warnings(s, monitor()) == [warning(
        'mostly_rejected', '51 of the 100 joint states (51 %) were rejected '
        '(stamp_not_increasing 1, non_finite 50); the input rules: doc/input-rules.md')]
    # Half is not most.
    assert codes(find_warnings(summary(received=100, accepted=50, rejected_non_finite=50),
                               monitor())) == []
    assert codes(find_warnings(summary(received=0, accepted=0), monitor())) == []


def test_advice_on_the_windows_is_passed_on():
    s = summary()
    s['window_advice'], s['acceleration_advice'] = 'window!', 'band!'
    assert find_warnings(s, monitor()) == [warning('window_advice', 'window!'),
                                           warning('acceleration_band', 'band!')]


def test_a_recording_never_graded_is_said_for_every_joint():
    s = summary({n: grades(high=0.0, stale=1.0) for n in NAMES})
    assert find_warnings(s, monitor()) == [warning(
        'never_graded', 'no joint was ever graded: every assessment is STALE (the warnings '
        'before this one and the Messages table say why)', NAMES)]


def test_joints_mostly_stale_are_said_and_missing_ones_are_not_twice():
    joints = {'j1': grades(high=0.4, stale=0.6), 'j2': grades(high=0.2, stale=0.8),
              'j3': grades(high=0.5, stale=0.5)}
    found = find_warnings(summary(joints), monitor())
    assert found == [warning('mostly_stale', 'j1, j2 are STALE more than 50 % of the time '
                             '(most: 80 %): no usable joint state within stale_timeout (see '
                             'the Messages table and doc/input-rules.md)', ['j1', 'j2'])]
    one = find_warnings(summary(joints), monitor(seen=(True, False, True)))
    assert codes(one) == ['missing_joints', 'mostly_stale']
    assert one[1]['joints'] == ['j1'] and ' is STALE ' in one[1]['message']


@pytest.mark.parametrize('design, advice', [
    (PAPER, "the paper's Table 6 design grades the CRB 15000's ranges and does not fit this "
            'arm; '),
    ({'kind': 'calibrated', 'source': 'calibrated from run1'},
     'the design calibrated from run1 does not fit this recording; if the arm runs as when it '
     'was calibrated, recalibrate: '),
    ({'kind': 'custom', 'source': 'fuzzy.* parameters'},
     'the design (fuzzy.* parameters) does not fit this arm; '),
])
def test_one_grade_held_nearly_always_is_said_with_what_to_do(design, advice):
    joints = {'j1': grades(low=0.96, high=0.04), 'j2': grades(low=0.95, high=0.05),
              'j3': grades(low=0.9, high=0.1)}
    found = find_warnings(summary(joints, design), monitor())
    assert found == [warning('one_grade', 'j1, j2 are graded low at least 95 % of the time: '
                             + advice + findings.CALIBRATE, ['j1', 'j2'])]


def test_one_grade_is_said_per_grade_for_graded_joints_only():
    joints = {'j1': grades(high=1.0), 'j2': grades(medium=1.0, high=0.0),
              'j3': grades(high=0.0, stale=1.0)}
    found = find_warnings(summary(joints), monitor())
    assert codes(found) == ['one_grade', 'one_grade']
    assert [w['joints'] for w in found] == [['j2'], ['j1']]            # medium, then high
    assert found[0]['message'].startswith('j2 is graded medium at least 100 % of the time')


def test_a_recording_too_short_for_the_band_is_said():
    found = find_warnings(summary(), monitor(first=0, newest=2 * S, vibration=Band(0.5)))
    assert found == [warning('vibration_short', 'the recording holds 2 s of joint states: no '
                             'oscillation below 1.5 Hz could show its 3 cycles '
                             '(vibration.min_frequency 0.5 Hz needs 6 s); record longer, or '
                             'raise vibration.min_frequency')]
    # Exactly 3 cycles long enough; no stamps, or none that advanced: not this warning.
    assert find_warnings(summary(), monitor(first=0, newest=6 * S, vibration=Band(0.5))) == []
    assert find_warnings(summary(), monitor(first=None, vibration=Band(0.5))) == []
    assert find_warnings(summary(), monitor(first=S, newest=S, vibration=Band(0.5))) == []


def test_a_line_above_the_band_is_passed_on():
    found = find_warnings(summary(), monitor(vibration=Band(note='a line above')))
    assert found == [warning('vibration_above_band', 'a line above')]


def test_every_code_is_listed_once_in_the_order_found():
    assert len(set(WARNING_CODES)) == len(WARNING_CODES) == 14
    s = summary({n: grades(low=1.0, high=0.0, stale=0.0) for n in NAMES}, received=100,
                accepted=10, rejected_non_finite=90)
    s['messages_unread'], s['window_advice'], s['acceleration_advice'] = 1, 'w', 'a'
    found = find_warnings(s, monitor(seen=(False, True, True), first=0, newest=S,
                                     vibration=Band(note='n')), [warning('cut_off', 'c')])
    order = [WARNING_CODES.index(c) for c in codes(found)]
    assert order == sorted(order) and len(order) == 9
    assert np.all(np.diff(order) > 0)
