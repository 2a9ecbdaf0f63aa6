"""
Vibration estimates in words and as diagnostic statuses, the form ``vibration`` carries them.

One function turns an estimate into ``diagnostic_msgs/DiagnosticStatus`` fields, so that the
live node's ``vibration`` and the one the analyser writes into a bag are the same bytes for the
same estimate. Values are plain decimal strings (Python ``repr``): ``cause`` and ``estimate``
always; where there is an oscillation ``frequency`` [Hz], ``damping_ratio``, ``amplitude`` [m]
and ``cycles``, each with ``*_low`` and ``*_high`` (the 90 % interval; for ``cycles``, from
the frequency's); and the model's mode (``model_natural_frequency`` [Hz],
``model_damping_ratio``) where the model is configured. No rclpy import here.
"""

import math

import numpy as np

from .cause import CAUSES
from .estimate import ESTIMATES, NOTES
from .settings import MIN_SAMPLES_PER_CYCLE, MIN_WINDOW_CYCLES
from ..serde import encode_diagnostic_array, encode_float64_multi_array, ERROR, STALE


def _number(value, form):
    """Return ``value`` formatted, or a dash where the data did not support one (NaN)."""
    return format(value, form) if math.isfinite(value) else '–'


def _waiting(row, plan):
    """Return what a joint's estimate still waits for, in words."""
    if plan is None or not plan.bands:
        return 'collecting: the joint-state rate is not known yet'
    top = plan.top
    return (f'collecting: the window holds {row.duration:.2f} s, {MIN_WINDOW_CYCLES} cycles '
            f'of {top:.3g} Hz need {MIN_WINDOW_CYCLES / top:.3g} s')


def _oscillation(row, settings, cause):
    f, tip = row.frequency, 1e3 * row.amplitude
    ratio = _number(row.damping_ratio, '.3g')
    if row.level == ERROR:
        return (f'growing oscillation at {f:.3g} Hz: damping ratio {ratio}, tip amplitude '
                f'{_number(tip, ".3g")} mm ({cause})')
    if ESTIMATES[int(row.estimate)] == 'ringdown':
        return (f'decaying oscillation at {f:.3g} Hz: damping ratio {ratio} over '
                f'{row.cycles:.1f} cycles ({cause})')
    if row.above_warn:
        return (f'sustained oscillation at {f:.3g} Hz: tip amplitude {_number(tip, ".3g")} mm '
                f'above vibration.amplitude_warn {1e3 * settings.amplitude_warn:g} mm for '
                f'{settings.min_cycles:g} cycles ({cause})')
    if not row.amplitude >= settings.amplitude_warn:
        return (f'oscillation at {f:.3g} Hz, tip amplitude {_number(tip, ".3g")} mm below '
                f'vibration.amplitude_warn ({cause})')
    # A starting, changing or decaying one: a transient, no WARN.
    return (f'transient oscillation at {f:.3g} Hz: tip amplitude {tip:.3g} mm, damping ratio '
            f'{ratio} ({cause})')


def message_of(row, settings, input_rate_hz, model_frequency=None, plan=None):
    """
    Return the status message of one joint's estimate.

    ``row`` is a mapping (or namedtuple) of the estimate's fields (Estimates, with ``age``),
    ``input_rate_hz`` the joint states' rate [Hz], ``model_frequency`` the model's mode [Hz],
    ``plan`` the :class:`~crb_stability.vibration.bands.BandPlan` in force (None: the rate is
    not known yet).
    """
    note = NOTES[int(row.note)]
    cause = CAUSES[int(row.cause)]
    if note == 'stale':
        text = ('no valid data yet' if math.isinf(row.age)
                else f'no valid data for {row.age:.2f} s')
    elif note == 'collecting':
        text = _waiting(row, plan)
    else:
        low = settings.min_frequency
        waiting = math.isfinite(row.observed_low) and row.observed_low > low * (1 + 1e-9)
        wait = f'{MIN_WINDOW_CYCLES} cycles of {low:g} Hz need {MIN_WINDOW_CYCLES / low:g} s'
        if note in ('no oscillation', 'no fit'):
            text = ('no oscillation' if note == 'no oscillation'
                    else 'a spectral peak that no damped oscillation fits')
            if waiting:
                text += f' above {row.observed_low:.3g} Hz so far ({wait})'
        else:
            text = _oscillation(row, settings, cause)
            if waiting:          # what lies lower cannot show yet: said, as without one
                text += f'; nothing below {row.observed_low:.3g} Hz seen yet ({wait})'
    if row.rate_too_low and note != 'stale':
        wanted = settings.max_frequency if model_frequency is None or \
            not np.isfinite(model_frequency) else max(settings.max_frequency, model_frequency)
        text = (f'joint-state rate too low: {input_rate_hz:.3g} Hz gives fewer than '
                f'{MIN_SAMPLES_PER_CYCLE} samples per cycle of {wanted:.3g} Hz (needs '
                f'{MIN_SAMPLES_PER_CYCLE * wanted:.3g} Hz); {text}')
    return text


def vibration_statuses(assessments, k, joint_names, hardware_id, prefix='', suffix='',
                       model=None, stale=None):
    """
    Return the statuses of estimate ``k``: ``(level, name, message, hardware_id, values)``.

    Names are ``prefix`` + joint name + ``suffix``; ``model`` a
    :class:`~crb_stability.model.ModalAnalysis` of the inertia case in force (or None);
    ``stale`` per joint a reason to report it STALE instead (the joint's grade is; '' or None
    where not), for estimates published again when no new one came.
    """
    a = assessments
    out = []
    for j, name in enumerate(joint_names):
        level = int(a.level[k, j])
        message = a.message[k, j]
        if stale is not None and stale[j]:
            level, message = STALE, stale[j]
        values = [('cause', CAUSES[int(a.cause[k, j])]),
                  ('estimate', ESTIMATES[int(a.estimate[k, j])])]
        if level != STALE and math.isfinite(a.frequency[k, j]):
            f, low, high = (float(a.frequency[k, j]), float(a.frequency_low[k, j]),
                            float(a.frequency_high[k, j]))
            cycles = float(a.cycles[k, j])
            for key, triple in (
                    ('frequency', (f, low, high)),
                    ('damping_ratio', (a.damping_ratio[k, j], a.damping_low[k, j],
                                       a.damping_high[k, j])),
                    ('amplitude', (a.amplitude[k, j], a.amplitude_low[k, j],
                                   a.amplitude_high[k, j])),
                    ('cycles', (cycles, cycles * low / f, cycles * high / f))):
                if not math.isfinite(triple[0]):
                    continue                # the data do not support a value: none is given
                values += [(key, repr(float(triple[0]))), (f'{key}_low', repr(float(triple[1]))),
                           (f'{key}_high', repr(float(triple[2])))]
        if model is not None:
            values += [('model_natural_frequency',
                        repr(float(model.natural_frequency[j] / (2 * math.pi)))),
                       ('model_damping_ratio', repr(float(model.damping_ratio[j])))]
        out.append((level, prefix + name + suffix, message, hardware_id, values))
    return out


def vibration_array(assessments, k, joint_names, hardware_id, model=None, stale=None):
    """Return ``vibration`` for estimate ``k`` as CDR bytes (stamped with its joint state)."""
    return encode_diagnostic_array(int(assessments.stamp_ns[k]), vibration_statuses(
        assessments, k, joint_names, hardware_id, model=model, stale=stale))


def vibration_frequencies(assessments, k, stale=None):
    """
    Return ``vibration_frequencies`` for estimate ``k`` as CDR bytes.

    A std_msgs/Float64MultiArray: one frequency per joint [Hz] in ``joint_names`` order
    (``layout.dim[0]`` labelled ``joints``), NaN where there is no oscillation or the joint is
    STALE (``stale`` as :func:`vibration_statuses`).
    """
    frequency = np.where(assessments.level[k] == STALE, np.nan, assessments.frequency[k])
    if stale is not None:
        frequency = np.where([bool(s) for s in stale], np.nan, frequency)
    return encode_float64_multi_array(frequency, 'joints')
