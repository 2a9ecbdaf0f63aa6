"""
A fuzzy design that fits a robot: membership functions from a recording of normal operation.

The paper's design (the default, for the CRB 15000) places its terms on the values of Table 6,
e.g. 686 m/s^2 is "medium" acceleration. A real arm lives far below that, in the corner
"low low low -> medium", so every joint reads medium all the time. :func:`calibrate` keeps
Table 6's rule base (and the output terms) and moves the input terms onto the recording:

- **Per-joint scales.** Joints of very different size share one rule base through
  ``fuzzy.<input>.joint_scale``: the fuzzy system sees each input divided by its joint's scale.
  Acceleration and deflection are scaled by the joint's median over the recording (its typical
  value); the moment of inertia by the joint's ``inertia_at_capacity``.
- **Acceleration and deflection terms**, on the scaled values of all joints pooled: low peaks at
  their 10th percentile, medium at the 50th, high at the 90th (shoulders out to the universe
  ends, as in the paper's design: at each term's peak only that term has membership); the
  universe runs from 0 to 1.5 x the 99.9th percentile, values beyond are clipped.
- **Moment of inertia terms**, from the two inertia columns: low peaks at the largest unloaded
  ratio ``inertia_without_payload / inertia_at_capacity`` over the joints (so every unloaded
  joint is fully "low"), high at 1 (the rated payload), medium half way.

So normal operation spreads over the grades, and what is unusual for the robot (a larger
deflection, a heavier payload) lowers them, as Table 6's rules say. No rclpy import here.
"""

import numpy as np

from ..errors import ParameterError

PERCENTILES = (10.0, 50.0, 90.0)
#: Universe upper end: this many times the 99.9th percentile of the scaled values.
UNIVERSE_MARGIN = 1.5


def _terms(low, medium, high, upper):
    """Return the three membership functions and the universe for term peaks on a line."""
    return {'universe': [0.0, upper], 'low': [0.0, 0.0, low, medium],
            'medium': [low, medium, high], 'high': [medium, high, upper, upper]}


def _quantity_design(name, values, joint_names):
    """Scales and terms of a measured input from its valid values (m, n), NaN elsewhere."""
    finite = np.isfinite(values)
    never = ~finite.any(axis=0)
    if never.any():
        missing = [joint_names[j] for j in np.flatnonzero(never)]
        raise ParameterError(f'fuzzy.{name}', f'no valid {name} for joint(s) {missing} in the '
                             'recording: cannot calibrate them')
    scale = np.nanmedian(np.where(finite, values, np.nan), axis=0)
    if np.any(scale <= 0):
        still = [joint_names[j] for j in np.flatnonzero(scale <= 0)]
        raise ParameterError(f'fuzzy.{name}', f'{name} of joint(s) {still} is zero most of '
                             'the recording: record normal operation, with the joints moving')
    scaled = (values / scale)[finite]
    low, medium, high = np.percentile(scaled, PERCENTILES)
    # Keep the peaks apart, so that every term has a region of its own.
    low = min(low, 0.9 * medium)
    high = max(high, 1.1 * medium)
    upper = max(UNIVERSE_MARGIN * float(np.percentile(scaled, 99.9)), 1.5 * high)
    design = _terms(float(low), float(medium), float(high), float(upper))
    return scale, design


def calibrate(arm, acceleration, deflection):
    """
    Derive the fuzzy input terms from a recording of normal operation.

    Parameters
    ----------
    arm : crb_stability.params.ArmParams
        Joint names and the two inertia columns.
    acceleration, deflection : ndarray, shape (m, n)
        Link tip acceleration [m/s^2] and deflection [m] of every valid assessment, NaN where a
        joint was not valid.

    Returns
    -------
    dict
        Parameter name -> value: ``fuzzy.<input>.joint_scale``, ``.universe``, ``.low``,
        ``.medium``, ``.high`` for the three inputs (the rules and the output are left as they
        are).

    Raises
    ------
    ParameterError
        When the recording cannot give a design (a joint without valid data, or never moving).

    """
    out = {}
    names = arm.joint_names
    for name, values in (('acceleration', acceleration), ('deflection', deflection)):
        scale, design = _quantity_design(name, np.asarray(values, dtype=float), names)
        out[f'fuzzy.{name}.joint_scale'] = [float(v) for v in scale]
        out.update({f'fuzzy.{name}.{key}': value for key, value in design.items()})
    ratio = float(np.max(arm.inertia_without_payload / arm.inertia_at_capacity))
    low = min(ratio, 1.0)
    high = max(1.0, low * 1.5) if low >= 1.0 else 1.0
    medium = 0.5 * (low + high)
    out['fuzzy.moment_of_inertia.joint_scale'] = [float(v) for v in arm.inertia_at_capacity]
    out.update({f'fuzzy.moment_of_inertia.{key}': value
                for key, value in _terms(low, medium, high, 1.2 * high).items()})
    return out
