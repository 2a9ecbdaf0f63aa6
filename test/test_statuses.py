"""Assessments as /stability statuses: the fields, levels and messages the README promises."""

import math

from crb_stability.monitor import Assessments, WindowAdvice
from crb_stability.statuses import (array_stamp, joint_statuses, OK, STALE, stale_reason,
                                    WARN)
import numpy as np


def _assessments(valid, grade, score=0.5, frozen=math.nan, age=0.1, stamp=-1, now=7):
    n = len(valid)
    full = (lambda v: np.full((1, n), v))
    return Assessments(valid=np.array([valid]), acceleration=full(0.25), deflection=full(0.125),
                       moment_of_inertia=full(2.0), score=full(score),
                       grade=np.array([grade] * n)[None, :], index=full(3.0), age=full(age),
                       frozen_for=full(frozen), stamp_ns=np.array([stamp]),
                       now_ns=np.array([now]), requested=np.array([False]))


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
    assert stale_reason(0.2, 2.04) == 'values frozen for 2.0 s while stamps advance'
    advice = WindowAdvice(5.0, 1, 5, 0.9)
    assert stale_reason(0.1, math.nan, advice, 0.1) == (
        'no acceleration estimate: estimation_window 0.1 s holds 1 sample(s) at the observed '
        '5 Hz, the fit needs 5: set estimation_window to at least 0.9 s')


def test_the_array_stamp_is_the_joint_states_or_the_assessments():
    assert array_stamp(_assessments([True], 'low', stamp=-1, now=7), 0) == 7
    assert array_stamp(_assessments([True], 'low', stamp=5, now=7), 0) == 5
