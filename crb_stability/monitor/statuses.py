"""
The monitor's assessments as diagnostic statuses, the form ``/stability`` carries them.

One function turns an assessment into ``diagnostic_msgs/DiagnosticStatus`` fields, so that the
live node's ``/stability`` and the ``/stability`` the offline analyser writes into a bag are the
same bytes for the same assessment. A status: level OK / WARN / ERROR for high / medium / low
stability, STALE without valid data; ``values`` grade, score, index, acceleration [m/s^2],
deflection [m], moment_of_inertia [kg m^2] as Python ``repr`` strings (with the arm's URDF,
then gravity_torque [N m] and static_deflection [m]); a STALE status carries only ``grade`` =
``stale`` and says why in its message. No rclpy import here.
"""

import math

import numpy as np

from .rules import PAIRINGS, REJECTION_REASONS
from ..errors import shortened
from ..serde import (encode_diagnostic_array, encode_float64_multi_array, encode_keyed_statuses,
                     ERROR, OK, STALE, WARN)

LEVEL_OF_GRADE = {'high': OK, 'medium': WARN, 'low': ERROR}
VALUE_KEYS = ('grade', 'score', 'index', 'acceleration', 'deflection', 'moment_of_inertia')
#: With the arm's URDF, after VALUE_KEYS: g(q) [N m] and the static deflection [m].
DESCRIBED_KEYS = ('gravity_torque', 'static_deflection')
#: Reasons whose count makes the input status WARN. Names joint_names leaves out do not: a
#: gripper inside joint_state_broadcaster's message, or a gripper driver of its own on the
#: topic (``no_known_joints``: a message of no configured joint; a wrong joint_names shows as
#: every joint STALE "never named"). They are counted, and the input status names them.
IGNORED = ('unknown_joint', 'no_known_joints')
COUNTED_REJECTIONS = tuple(r for r in REJECTION_REASONS if r not in IGNORED)
#: Most ignored names the input status lists.
SHOWN_NAMES = 4


#: Why a joint is STALE (how its status message starts), and what to do about it.
FROZEN, NO_ESTIMATE, NEVER_NAMED, WAITING, NEVER_VALID, NOT_VALID_FOR = (
    'values frozen', 'no acceleration estimate', 'never named', 'waiting for',
    'no valid data yet', 'no valid data for')
#: A joint STALE while the arm's URDF is awaited on robot_description_topic.
AWAITING_DESCRIPTION = 'waiting for the robot description on'
STALE_ACTIONS = {
    AWAITING_DESCRIPTION: 'publish the URDF there (robot_state_publisher does), or set '
                          'robot_description',
    FROZEN: 'the driver repeats old values while its stamps advance: check the driver and its '
            'link to the arm',
    NO_ESTIMATE: 'set estimation_window as the message says',
    NEVER_NAMED: 'no joint state has named this joint yet: check joint_names against the names '
                 'on the joint states topic, and that something publishes there',
    WAITING: 'publish what it waits for, or set deflection_source as the message says',
    NEVER_VALID: "its joint states are rejected: the monitor's input status on /diagnostics "
                 '(monitor_node: input) counts why',
    NOT_VALID_FOR: "its joint states stopped or are rejected: the monitor's input status on "
                   '/diagnostics (monitor_node: input) counts why',
}
#: What a never-valid joint's input lacks (stale_hints), in words: the
#: default dual_encoder on an arm without motor_states read "check joint_names".
STALE_HINTS = {
    'unnamed': f'{NEVER_NAMED} by a joint state',
    'motor_states': f'{WAITING} motor_states: deflection_source dual_encoder reads the '
                    'motor-side encoders; without them set deflection_source to torque_sensor '
                    '(effort is the joint torque) or model (positions only)',
    'effort': f'{WAITING} effort: deflection_source torque_sensor reads the joint torque, and '
              "this joint's effort is empty or NaN; set deflection_source to model (positions "
              'only) or dual_encoder (with motor_states)',
}


def stale_hints(monitor):
    """
    Return, per joint, what its input lacks, as a key of :data:`STALE_HINTS` ('' nothing known).

    While the arm's URDF is awaited, every joint's is the whole message: ``waiting for the robot
    description on <topic>``.
    ``'unnamed'``: no joint state named it; ``'motor_states'``: dual encoders, and no motor
    state came; ``'effort'``: a torque sensor, and its effort was never finite.
    """
    if monitor.awaiting_description:
        return (f'{AWAITING_DESCRIPTION} {monitor.awaiting_description}',) * len(
            monitor.layouts.seen)
    named = monitor.layouts.seen
    out = np.where(named, '', 'unnamed').astype(object)
    if monitor.awaiting_motor_states:
        out[named] = 'motor_states'
    effort = monitor.admission.never_finite('effort')
    if effort is not None:
        out[named & effort] = 'effort'
    return tuple(out.tolist())


def stale_reason(age, frozen_for, advice=None, window_s=None, hint=''):
    """
    Return why a joint is STALE, in words (it starts with a key of :data:`STALE_ACTIONS`).

    ``age`` [s] since its last valid sample (inf: never), ``frozen_for`` [s] (NaN: not
    frozen), ``advice`` a :class:`~crb_stability.monitor.WindowAdvice` or None, ``hint`` a key
    of :data:`STALE_HINTS` (what a joint never valid lacks) or ''.
    """
    if hint.startswith(AWAITING_DESCRIPTION):
        return hint
    if not math.isnan(frozen_for):
        return f'{FROZEN} for {frozen_for:.1f} s while stamps advance'
    if age == math.inf and hint:
        return STALE_HINTS[hint]
    if advice is not None:
        return f'{NO_ESTIMATE}: ' + advice.message(window_s)
    if age == math.inf:
        return NEVER_VALID
    return f'{NOT_VALID_FOR} {age:.2f} s'


def ignored_names_note(names):
    """Return what the input status says of the names joint_names leaves out ('' none)."""
    names = [shortened(name) for name in names]
    if not names:
        return ''
    more = f' and {len(names) - SHOWN_NAMES} more' if len(names) > SHOWN_NAMES else ''
    return f'ignored (not in joint_names): {", ".join(names[:SHOWN_NAMES])}{more}'


def stale_action(message):
    """Return what to do about a STALE status ``message`` (:func:`stale_reason`'s), or ''."""
    return next((action for reason, action in STALE_ACTIONS.items()
                 if message.startswith(reason)), '')


def graded_message(grade, score):
    """Return the status message of a graded (valid) joint."""
    return f'{grade} stability (score {score:.3f})'


def joint_statuses(assessments, k, joint_names, hardware_id, prefix='', advice=None,
                   window_s=None, hints=None):
    """
    Return the statuses of assessment ``k``.

    One ``(level, name, message, hardware_id, values)`` per joint, ``values`` a list of
    (key, value) strings; names are ``prefix`` + joint name; ``hints`` per joint
    (:func:`stale_hints`) or None.
    """
    hints = hints if hints is not None else ('',) * len(joint_names)
    rows = zip(joint_names, assessments.valid[k].tolist(), assessments.grade[k].tolist(),
               assessments.score[k].tolist(), assessments.index[k].tolist(),
               assessments.acceleration[k].tolist(), assessments.deflection[k].tolist(),
               assessments.moment_of_inertia[k].tolist(), assessments.age[k].tolist(),
               assessments.frozen_for[k].tolist())
    described = _described_columns(assessments, k)
    out = []
    for j, ((name, valid, grade, score, index, acceleration, deflection, inertia, age,
             frozen), hint) in enumerate(zip(rows, hints)):
        if valid:
            out.append((LEVEL_OF_GRADE[grade], prefix + name, graded_message(grade, score),
                        hardware_id,
                        [('grade', grade), ('score', repr(score)), ('index', repr(index)),
                         ('acceleration', repr(acceleration)),
                         ('deflection', repr(deflection)), ('moment_of_inertia', repr(inertia))]
                        + [(key, column[j]) for key, column in zip(DESCRIBED_KEYS, described)]))
        else:
            out.append((STALE, prefix + name, stale_reason(age, frozen, advice, window_s, hint),
                        hardware_id, [('grade', 'stale')]))
    return out


def levels_in_force(setting, design_kind):
    """
    Return how grades become /diagnostics levels: ``'grades'`` or ``'faults'``.

    ``setting`` is ``diagnostics_levels``; ``auto`` is faults for the paper's design as
    packaged (``design_kind`` ``'paper'``, :func:`~crb_stability.fuzzy.design_provenance`),
    grades for any design fitted to the arm.
    """
    if setting != 'auto':
        return setting
    return 'faults' if design_kind == 'paper' else 'grades'


def as_faults(statuses):
    """
    Return joint statuses with each graded joint OK: a grade is no fault of the arm.

    Its grade stays in the message and ``values`` (``diagnostics_levels`` = faults said
    there); a STALE joint stays STALE. Apply before :func:`with_modal_analysis` (a model not
    certified stable stays ERROR).
    """
    return [(level if level == STALE else OK, name, message, hardware_id,
             values if level == STALE else values + [('diagnostics_levels', 'faults')])
            for level, name, message, hardware_id, values in statuses]


def with_modal_analysis(statuses, analysis):
    """
    Add each joint's modes to its status (``/diagnostics`` only: ``/stability`` keeps its keys).

    ``statuses`` from :func:`joint_statuses`, ``analysis`` a
    :class:`~crb_stability.model.lyapunov.ModalAnalysis` of the inertia case in force. Adds
    ``natural_frequency_hz`` [Hz] (the unit of every frequency the package publishes; it was
    rad/s beside the vibration status's Hz), ``damping_ratio``, ``decay_rate`` and
    ``certified_decay_rate`` [1/s]; a joint whose model is not certified asymptotically stable is
    ERROR (whatever its data), its message led by the reason.
    """
    out = []
    for j, (level, name, message, hardware_id, values) in enumerate(statuses):
        hz = float(analysis.natural_frequency[j]) / (2.0 * math.pi)
        values = values + [('natural_frequency_hz', repr(hz)),
                           ('damping_ratio', repr(float(analysis.damping_ratio[j]))),
                           ('decay_rate', repr(float(analysis.decay_rate[j]))),
                           ('certified_decay_rate',
                            repr(float(analysis.certified_decay_rate[j])))]
        if not analysis.certified[j]:
            level, message = ERROR, f'model {analysis.reason[j]}; {message}'
        out.append((level, name, message, hardware_id, values))
    return out


def array_stamp(assessments, k):
    """
    Return the stamp [ns] of assessment ``k``'s array.

    The stamp of the newest joint state used (so latency can be traced), or, before the first,
    the time the assessment holds.
    """
    stamp = int(assessments.stamp_ns[k])
    return stamp if stamp >= 0 else int(assessments.now_ns[k])


def stability_array(assessments, k, joint_names, hardware_id, advice=None, window_s=None,
                    hints=None):
    """
    Return ``/stability`` for assessment ``k`` as CDR bytes (stamped: :func:`array_stamp`).

    The statuses of :func:`joint_statuses`; when every joint is graded (the usual case, at
    1 kHz once per joint state) encoded column by column: the same bytes in fewer steps.
    """
    stamp = array_stamp(assessments, k)
    if False in assessments.valid[k].tolist():
        return encode_diagnostic_array(stamp, joint_statuses(
            assessments, k, joint_names, hardware_id, '', advice, window_s, hints))
    grades = assessments.grade[k].tolist()
    scores = assessments.score[k].tolist()
    columns = (grades, list(map(repr, scores)),
               *(list(map(repr, field[k].tolist())) for field in (
                   assessments.index, assessments.acceleration, assessments.deflection,
                   assessments.moment_of_inertia)), *_described_columns(assessments, k))
    keys = VALUE_KEYS + (DESCRIBED_KEYS if assessments.gravity_torque is not None else ())
    return encode_keyed_statuses(stamp, [LEVEL_OF_GRADE[grade] for grade in grades],
                                 joint_names, list(map(graded_message, grades, scores)),
                                 hardware_id, keys, columns)


def _described_columns(assessments, k):
    """Return the values of DESCRIBED_KEYS at ``k`` as strings per joint (none: no URDF)."""
    if assessments.gravity_torque is None:
        return ()
    return tuple(list(map(repr, field[k].tolist()))
                 for field in (assessments.gravity_torque, assessments.static_deflection))


def stability_scores(assessments, k):
    """
    Return ``stability_scores`` for assessment ``k`` as CDR bytes.

    A std_msgs/Float64MultiArray: one score per joint in ``joint_names`` order (``layout.dim[0]``
    labelled ``joints``, size n), NaN for a STALE joint.
    """
    scores = assessments.score[k].copy()
    scores[~assessments.valid[k]] = math.nan
    return encode_float64_multi_array(scores, 'joints')


def input_counts(monitor):
    """Return the monitor's input counts as (key, count) pairs, as the input status has them."""
    counts = [(f'received_{topic}', count) for topic, count in monitor.received.items()]
    counts += [(f'accepted_{topic}', count) for topic, count in monitor.accepted.items()]
    counts += [(f'rejected_{reason}', count) for reason, count in monitor.rejected.items()]
    counts += [(pairing, monitor.pairings[pairing]) for pairing in PAIRINGS]
    counts.append(('estimator_restarts', monitor.estimator_restarts))
    return counts


def input_status(monitor, name, hardware_id, window_s, rate_hz=None):
    """
    Return the monitor's input status as DiagnosticStatus fields.

    ``(level, name, message, hardware_id, values)``: OK, or WARN once any message was rejected
    (ignored unknown names do not count), while dual-encoder joint states come and no motor
    state has yet, while the estimation window is too short for the input rate, or while the
    rate is too low for the vibration band; values are the counts of :func:`input_counts`, the
    joint states waiting for a motor state, the input rate (when given), the newest stamp used,
    any window advice and the vibration monitor's restarts (long gaps), gaps bridged and the
    band's top in force [Hz]; a spectral line seen above the band is said in the message.
    """
    rejected = sum(monitor.rejected[r] for r in COUNTED_REJECTIONS)
    advice = monitor.window_advice
    awaiting = monitor.awaiting_motor_states
    vibration = monitor.vibration
    too_slow = vibration.rate_note() if vibration is not None else None
    level = WARN if rejected or awaiting or advice is not None or too_slow else OK
    if advice is not None:
        message = advice.message(window_s)
    elif awaiting:
        message = 'no motor state yet: deflection not updated'
    elif rejected:
        message = f'{rejected} message{"s" if rejected > 1 else ""} rejected'
    else:
        message = 'all input valid'
    if too_slow:
        message = too_slow if level == WARN and message == 'all input valid' else \
            f'{message}; {too_slow}'
    # A field the driver fills with NaN (joint_state_broadcaster) is no fault either: said.
    for field in monitor.unpublished_fields:
        message = f'{message}; {field}'
    ignored = ignored_names_note(monitor.layouts.other_names)
    if ignored:
        message = f'{message}; {ignored}'
    # A line above the band is no fault of the input: said, the level unchanged.
    above = vibration.above_note(monitor.arm.joint_names) if vibration is not None else None
    if above:
        message = f'{message}; {above}'
    values = [(key, str(count)) for key, count in input_counts(monitor)]
    values.append(('pending_joint_states', str(monitor.pending)))
    if rate_hz is not None:
        values.append(('input_rate_hz', repr(rate_hz)))
    newest = monitor.newest_stamp_ns
    values.append(('last_valid_stamp', repr(newest * 1e-9) if newest >= 0 else 'none'))
    if advice is not None:
        values.append(('observed_rate_hz', repr(advice.observed_rate_hz)))
        values.append(('suggested_estimation_window', repr(advice.suggested_window_s)))
    if vibration is not None:
        values.append(('vibration_restarts', str(vibration.signal.restarts)))
        values.append(('vibration_bridged', str(vibration.signal.bridged)))
        if vibration.top is not None:
            values.append(('vibration_band_top_hz', repr(float(vibration.top))))
    return level, name, message, hardware_id, values
