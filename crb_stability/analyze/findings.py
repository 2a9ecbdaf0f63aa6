"""
What the user must be told about an analysis: the warnings of summary.json, summary.md, stderr.

Each warning is ``{'code', 'message', 'joints'}``: ``code`` one of :data:`WARNING_CODES`,
``message`` one sentence in words (with what to do), ``joints`` the joints it is about (empty:
the whole recording). ``stability_analyze --strict`` exits 1 on any. ``doc/analyze.md`` lists
them.
"""

from ..fuzzy import TERMS
from ..vibration.settings import MIN_WINDOW_CYCLES

#: Every warning's code, in the order they are listed.
WARNING_CODES = ('cut_off', 'other_types', 'messages_unread', 'missing_joints', 'light_links',
                 'stamps_not_advancing',
                 'mostly_rejected', 'window_advice', 'acceleration_band', 'never_graded',
                 'mostly_stale', 'one_grade', 'vibration_short', 'vibration_above_band')
#: A joint STALE more than this fraction of the assessments is said.
STALE_FRACTION = 0.5
#: More than this fraction of the joint states rejected is said.
REJECTED_FRACTION = 0.5
#: One grade held at least this fraction of a joint's assessments is said.
ONE_GRADE_FRACTION = 0.95

CALIBRATE = ('fit a design to a recording of normal operation of this arm: stability_analyze '
             'BAG --out DIR --calibrate design.yaml, then analyse with --params-file '
             'design.yaml (doc/analyze.md, "Calibration")')


def warning(code, message, joints=()):
    """Make one warning, of a ``code`` from :data:`WARNING_CODES`."""
    return {'code': code, 'message': message, 'joints': list(joints)}


def find_warnings(summary, monitor, notes=()):
    """
    Return the warnings of an analysis, in the order of :data:`WARNING_CODES`.

    Parameters
    ----------
    summary : dict
        The analysis's summary so far: ``messages`` (the input counts), ``joints`` (the grade
        fractions), ``design`` (:func:`~crb_stability.fuzzy.design_provenance`),
        ``window_advice``, ``acceleration_advice``, ``messages_listed`` and ``messages_unread``.
    monitor : crb_stability.monitor.StabilityMonitor
        The monitor after the recording: which joints were named, which stamps were used.
    notes : sequence of dict
        Warnings found while reading the recording (``cut_off``, ``other_types``).

    """
    out = list(notes)
    if summary['messages_unread']:
        out.append(warning('messages_unread', f'{summary["messages_unread"]} of the '
                           f'{summary["messages_listed"]} messages the recording lists on the '
                           'topics read could not be read (a damaged file?)'))
    names = list(summary['joints'])
    layouts = monitor.layouts
    missing = [name for name, seen in zip(names, layouts.seen) if not seen]
    if missing:
        others = ', '.join(layouts.other_names) or 'no other names'
        out.append(warning('missing_joints', f'{_listed(missing)} never '
                           f'{"appears" if len(missing) == 1 else "appear"} in the recording, '
                           f'which names instead: {others}; set joint_names to the '
                           'names the driver publishes', missing))
    light = () if monitor.description is None else monitor.description.light_links
    if light:
        out.append(warning('light_links', f"the URDF's {_listed(list(light))} in the moving "
                           'chain have no <inertial>, or less than 1 g: their share of the '
                           'moment of inertia is nil; give them their masses and inertias'))
    counts = summary['messages']
    received, accepted = counts['received_joint_states'], counts['accepted_joint_states']
    still = (received >= 2 and counts['rejected_stamp_not_increasing'] > 0
             and monitor.first_stamp_ns is not None
             and monitor.newest_stamp_ns == monitor.first_stamp_ns)
    if still:
        value = ('all zero' if monitor.first_stamp_ns == 0
                 else f'all {monitor.first_stamp_ns * 1e-9:.9f} s')
        out.append(warning('stamps_not_advancing', "the joint states' header stamps never "
                           f'advance ({value}): {counts["rejected_stamp_not_increasing"]} of '
                           f'{received} were rejected as stamp_not_increasing; the driver '
                           'must stamp each message with the time of its measurement'))
    elif received and received - accepted > REJECTED_FRACTION * received:
        reasons = ', '.join(f'{key[len("rejected_"):]} {value}' for key, value in counts.items()
                            if key.startswith('rejected_') and value)
        out.append(warning('mostly_rejected', f'{received - accepted} of the {received} joint '
                           f'states ({100 * (received - accepted) / received:.0f} %) were '
                           f'rejected ({reasons}); the input rules: doc/input-rules.md'))
    if summary['window_advice']:
        out.append(warning('window_advice', summary['window_advice']))
    if summary['acceleration_advice']:
        out.append(warning('acceleration_band', summary['acceleration_advice']))
    joints = summary['joints']
    graded = [name for name in names if joints[name]['stale'] < 1.0]
    if not graded:
        out.append(warning('never_graded', 'no joint was ever graded: every assessment is '
                           'STALE (the warnings before this one and the Messages table say '
                           'why)', names))
    else:
        stale = [name for name in graded if name not in missing
                 and joints[name]['stale'] > STALE_FRACTION]
        if stale:
            out.append(warning('mostly_stale', f'{_listed(stale)} {_be(stale)} STALE more than '
                               f'{100 * STALE_FRACTION:.0f} % of the time (most: '
                               f'{100 * max(joints[n]["stale"] for n in stale):.0f} %): no '
                               'usable joint state within stale_timeout (see the Messages '
                               'table and doc/input-rules.md)', stale))
        out += _one_grade(joints, graded, summary['design'])
    return out + _vibration(monitor)


def _vibration(monitor):
    """Return what the vibration band could not see: the recording too short, a line above."""
    vibration = monitor.vibration
    if vibration is None or monitor.first_stamp_ns is None:
        return []
    out = []
    low = vibration.settings.min_frequency
    seconds = (monitor.newest_stamp_ns - monitor.first_stamp_ns) * 1e-9
    # Stamps that never advanced are said already (stamps_not_advancing).
    if 0 < seconds and seconds * low < MIN_WINDOW_CYCLES:
        shown = MIN_WINDOW_CYCLES / seconds
        out.append(warning('vibration_short', f'the recording holds {seconds:.3g} s of joint '
                           f'states: no oscillation below {shown:.3g} Hz could show its '
                           f'{MIN_WINDOW_CYCLES} cycles (vibration.min_frequency {low:g} Hz '
                           f'needs {MIN_WINDOW_CYCLES / low:g} s); record longer, or raise '
                           'vibration.min_frequency'))
    above = vibration.above_note(monitor.arm.joint_names)
    if above:
        out.append(warning('vibration_above_band', above))
    return out


def _one_grade(joints, graded, design):
    out = []
    for term in TERMS:
        held = [name for name in graded if joints[name][term] >= ONE_GRADE_FRACTION]
        if not held:
            continue
        lowest = min(joints[name][term] for name in held)
        if design['kind'] == 'calibrated':
            advice = (f'the design {design["source"]} does not fit this recording; if the arm '
                      'runs as when it was calibrated, recalibrate: ' + CALIBRATE)
        elif design['kind'] == 'paper':
            advice = ("the paper's Table 6 design grades the CRB 15000's ranges and does not "
                      'fit this arm; ' + CALIBRATE)
        else:
            advice = f'the design ({design["source"]}) does not fit this arm; ' + CALIBRATE
        out.append(warning('one_grade', f'{_listed(held)} {_be(held)} graded {term} at least '
                           f'{100 * lowest:.0f} % of the time: {advice}', held))
    return out


def _listed(names):
    return ', '.join(names)


def _be(names):
    return 'is' if len(names) == 1 else 'are'
