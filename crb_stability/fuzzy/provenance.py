"""
Where a fuzzy design comes from, and what its grades mean: what reports and the live view say.

:func:`design_provenance` tells the paper's Table 6 design from a calibrated one, a .fis file's
or another; :func:`grade_meaning` says in words what low, medium and high mean under each
(``doc/analyze.md``, "What the grades mean"). No rclpy import here.
"""

import numpy as np

from .design import INPUTS
from .parameters import design_from_params, FUZZY_SPECS
from ..params import read_params_file

#: What :func:`design_provenance` calls each kind of design.
DESIGN_KINDS = ('paper', 'calibrated', 'fis', 'custom')


def design_provenance(values):
    """
    Return where the design that parameter values describe comes from, for the reports.

    Returns
    -------
    dict
        ``method`` and ``and_method`` (the design's own: a .fis file has its own), ``kind``
        (one of :data:`DESIGN_KINDS`: ``fis`` for ``fuzzy.fis_file``, ``calibrated`` when
        ``fuzzy.calibrated_from`` names a recording, ``paper`` when every term, rule and joint
        scale is the packaged Table 6 design's, else ``custom``) and ``source`` in words.

    """
    design = design_from_params(values)
    fis_file = values.get('fuzzy.fis_file') or ''
    calibrated_from = values.get('fuzzy.calibrated_from') or ''
    packaged = read_params_file(None)
    scales = [f'fuzzy.{name}.joint_scale' for name in INPUTS]
    same = (all(_same(values.get(spec.name), packaged[spec.name]) for spec in FUZZY_SPECS)
            and all(np.all(np.asarray(values.get(name, 1.0)) == 1.0) for name in scales))
    if fis_file:
        kind, source = 'fis', f'the .fis file {fis_file}'
    elif calibrated_from:
        kind, source = 'calibrated', f'calibrated from {calibrated_from}'
    elif same:
        kind, source = 'paper', "the paper's Table 6 (Mustary et al. 2023), as packaged"
    else:
        kind, source = 'custom', "fuzzy.* parameters other than the paper's Table 6"
    return {'method': design.method, 'and_method': design.and_method, 'kind': kind,
            'source': source}


def _same(value, packaged):
    if isinstance(packaged, list) and packaged and isinstance(packaged[0], str):
        return list(value or ()) == packaged
    return np.shape(value) == np.shape(packaged) and bool(np.all(np.asarray(value) == packaged))


#: What the grades mean, per kind of design (doc/analyze.md, "What the grades mean").
GRADE_MEANINGS = {
    'paper': ("Under the paper's Table 6 design the grades are absolute: they compare the "
              "joint's tip acceleration, moment of inertia and deflection with the CRB 15000 "
              'values of Table 6 (low acceleration 0.164 m/s², high 1472 m/s²; low deflection '
              '1.39 mm, high 49.2 mm). *low* means the three together are where Table 6 puts '
              'an unstable joint; *medium* is in between; *high* is stable. On another arm '
              'these ranges do not fit: calibrate.'),
    'calibrated': ('Under a design calibrated from a recording, the grades are relative to '
                   "that recording's normal operation: its terms peak at the 10th / 50th / 90th "
                   "percentile of each joint's acceleration and deflection, so on the "
                   'calibration recording itself about half the time is *high* by '
                   'construction. *low* means well outside what that recording saw.'),
    'fis': ('The grades follow the rules and terms of the .fis design; what *low*, *medium* and '
            '*high* mean is what its author built them to mean.'),
    'custom': ('The grades follow the configured fuzzy.* terms and rules; what *low*, *medium* '
               'and *high* mean is what those terms say.'),
}
#: What a user does about a low grade.
LOW_GRADE_ADVICE = ('A low grade: look at when it happened (the *at* column, timeline.png) and '
                    'what the joint did then (stability.csv). Acceleration and moment of inertia '
                    'are two of the three inputs: slow the motion or lighten the payload there. '
                    'A deflection that stays high at rest points at the joint itself (its '
                    'stiffness, its drive) or, with deflection_source torque_sensor, at the '
                    'gravity load, which that deflection includes.')


def grade_meaning(design):
    """Return the lines that say what the grades mean under ``design`` (its provenance)."""
    return [GRADE_MEANINGS[design['kind']], '', LOW_GRADE_ADVICE]
