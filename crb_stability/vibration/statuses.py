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


def message_of(row, settings, rate_hz, model_frequency=None):
    """
    Return the status message of one joint's estimate.

    ``row`` is a mapping (or namedtuple) of the estimate's fields (Estimates, with ``age``),
    ``rate_hz`` the grid's sample rate [Hz], ``model_frequency`` the model's mode [Hz].
    """
    note = NOTES[int(row.note)]
    cause = CAUSES[int(row.cause)]
    if note == 'stale':
        text = ('no valid data yet' if math.isinf(row.age)
                else f'no valid data for {row.age:.2f} s')
    elif note == 'collecting':
        needed = MIN_WINDOW_CYCLES / settings.min_frequency
        text = (f'collecting: the window holds {row.duration:.2f} s, {MIN_WINDOW_CYCLES} cycles '
                f'of {settings.min_frequency:g} Hz need {needed:g} s')
    elif note == 'no oscillation':
        text = 'no oscillation'
    elif note == 'no fit':
        text = 'a spectral peak that no damped oscillation fits'
    else:
        f, ratio, tip = row.frequency, row.damping_ratio, 1e3 * row.amplitude
        if row.level == ERROR:
            text = (f'growing oscillation at {f:.3g} Hz: damping ratio {ratio:.3g}, tip '
                    f'amplitude {tip:.3g} mm ({cause})')
        elif ESTIMATES[int(row.estimate)] == 'ringdown':
            text = (f'decaying oscillation at {f:.3g} Hz: damping ratio {ratio:.3g} over '
                    f'{row.cycles:.1f} cycles ({cause})')
        elif row.above_warn:
            text = (f'sustained oscillation at {f:.3g} Hz: tip amplitude {tip:.3g} mm above '
                    f'vibration.amplitude_warn {1e3 * settings.amplitude_warn:g} mm for '
                    f'{settings.min_cycles:g} cycles ({cause})')
        elif row.amplitude < settings.amplitude_warn:
            text = (f'oscillation at {f:.3g} Hz, tip amplitude {tip:.3g} mm below '
                    f'vibration.amplitude_warn ({cause})')
        else:                  # a starting, changing or decaying one: a transient, no WARN
            text = (f'transient oscillation at {f:.3g} Hz: tip amplitude {tip:.3g} mm, damping '
                    f'ratio {ratio:.3g} ({cause})')
    if row.rate_too_low and note != 'stale':
        wanted = settings.max_frequency if model_frequency is None or \
            not np.isfinite(model_frequency) else max(settings.max_frequency, model_frequency)
        text = (f'joint-state rate too low: {rate_hz:.3g} Hz gives fewer than '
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
