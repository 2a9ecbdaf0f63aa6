"""What the monitor gives: its grading of every joint at K instants, and the window advice."""

import math
from typing import NamedTuple

import numpy as np

from .estimation import LocalPolynomial, TRUE_GAIN, TRUE_PHASE_DEG, true_up_to_hz
from ..params.spec import spec_by_name

#: The highest ``estimation_polyorder`` (its parameter range): the flattest band per window.
MAX_POLYORDER = spec_by_name('estimation_polyorder').high


class Assessments(NamedTuple):
    """The monitor's grading at K instants; per-joint arrays have shape (K, n)."""

    valid: np.ndarray              #: bool: graded from data younger than stale_timeout
    acceleration: np.ndarray       #: link tip acceleration |alpha| L [m/s^2]
    deflection: np.ndarray         #: link tip deflection |beta| L [m]
    moment_of_inertia: np.ndarray  #: [kg m^2]
    score: np.ndarray              #: fuzzy stability score
    grade: np.ndarray              #: 'low' / 'medium' / 'high'
    index: np.ndarray              #: crisp index Acc / (MI x deflection)
    age: np.ndarray                #: time since the last valid sample [s]; inf if never
    frozen_for: np.ndarray         #: how long the values have been frozen [s]; NaN if not
    stamp_ns: np.ndarray           #: (K,) stamp of the newest joint state used [ns]; -1: none
    now_ns: np.ndarray             #: (K,) when each assessment holds [ns], caller's clock
    requested: np.ndarray          #: (K,) bool: at an ``assess_at`` instant (else: per state)
    #: with the arm's URDF: g(q) [N m] at each assessment's pose; None without one
    gravity_torque: np.ndarray = None
    #: with the arm's URDF: the static tip deflection |g(q) / S| L [m]; None without one
    static_deflection: np.ndarray = None

    def __len__(self):
        """Return the number of instants K."""
        return self.now_ns.size


def no_assessments(n):
    empty = np.zeros((0, n))
    return Assessments(valid=np.zeros((0, n), dtype=bool), acceleration=empty, deflection=empty,
                       moment_of_inertia=empty, score=empty,
                       grade=np.zeros((0, n), dtype='<U6'), index=empty, age=empty,
                       frozen_for=empty, stamp_ns=np.zeros(0, dtype=np.int64),
                       now_ns=np.zeros(0, dtype=np.int64), requested=np.zeros(0, dtype=bool))


class WindowAdvice(NamedTuple):
    """The estimation window holds too few samples at the observed rate."""

    observed_rate_hz: float
    samples_in_window: int
    samples_needed: int
    suggested_window_s: float

    def message(self, window_s):
        """Return the advice in words."""
        return (f'estimation_window {window_s:g} s holds {self.samples_in_window} sample(s) at '
                f'the observed {self.observed_rate_hz:.3g} Hz, the fit needs '
                f'{self.samples_needed}: set estimation_window to at least '
                f'{self.suggested_window_s:g} s')


def round_up(value, digits=2):
    """Return ``value`` > 0 rounded up to ``digits`` significant digits."""
    return _to_digits(value, digits, math.ceil)


def round_down(value, digits=2):
    """Return ``value`` > 0 rounded down to ``digits`` significant digits."""
    return _to_digits(value, digits, math.floor)


def _to_digits(value, digits, rounding):
    scale = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    # Float error below 1e-9 of the last digit is no digit (0.0115 / 1e-3 = 11.4999...).
    return round(rounding(round(value / scale, 9)) * scale, 12)


def shortest_window(needed, interval_s):
    """
    Return the shortest window [s] that holds ``needed`` samples ``interval_s`` [s] apart.

    With half an interval to spare for jitter; a longer window only adds bias (the fit is
    evaluated at the newest sample).
    """
    return round_up((needed - 0.5) * interval_s)


def acceleration_band_note(joint_names, mode_hz, window_s, polyorder, has_velocity,
                           interval_s=0.0):
    """
    Say where a joint's model mode lies above the band in which its acceleration is true.

    Parameters
    ----------
    joint_names : sequence of str
        The n joints.
    mode_hz : array_like, shape (n,)
        The model's flexible mode per joint [Hz].
    window_s, polyorder : float, int
        ``estimation_window`` [s] and ``estimation_polyorder``.
    has_velocity : bool
        The stream has velocities (the fit of the velocity), or not (of the position).
    interval_s : float
        The joint states' sample interval [s] (``AccelerationEstimator.sample_interval_s``; 0:
        not known): a window advised must hold the fit's samples
        (:class:`~crb_stability.monitor.LocalPolynomial`, ``min_samples``).

    Returns
    -------
    str or None
        The advice: the ``estimation_window`` (and ``estimation_polyorder``) that make the
        acceleration true at the highest such mode (the band scales as 1 / window), or that
        the stream is too slow for it; None where every mode is inside the band.

    """
    degree, order = (polyorder, 1) if has_velocity else (polyorder + 1, 2)
    top = true_up_to_hz(window_s, degree, order)
    above = [(name, float(f)) for name, f in zip(joint_names, mode_hz) if f > top]
    if not above:
        return None
    highest = max(f for _, f in above)
    listed = ', '.join(f'{name} {f:.3g} Hz' for name, f in above)
    options = []                             # (polyorder, window [s]) that hold the samples
    for choice in sorted({polyorder, MAX_POLYORDER}):
        fit_degree = degree + choice - polyorder
        window = round_down(true_up_to_hz(1.0, fit_degree, order) / highest)
        needed = LocalPolynomial.samples_needed(fit_degree)
        if not interval_s or window >= shortest_window(needed, interval_s):
            options.append((choice, window))
    if not options:
        action = (f'even estimation_polyorder {MAX_POLYORDER} needs a window too short to hold '
                  "the fit's samples at the observed rate: the joint states are too slow to "
                  'show the acceleration at that mode')
    elif options[0][0] == polyorder:
        action = f'set estimation_window to at most {options[0][1]:g} s'
        if len(options) > 1:
            action += (f' (or estimation_polyorder {MAX_POLYORDER} and at most '
                       f'{options[1][1]:g} s: less noise)')
    else:
        action = (f'set estimation_polyorder {MAX_POLYORDER} and estimation_window to at most '
                  f'{options[0][1]:g} s (at degree {polyorder} the window would be too short '
                  "to hold the fit's samples at the observed rate)")
    return (f'the acceleration is true (gain within {100 * TRUE_GAIN:g} %, phase within '
            f"{TRUE_PHASE_DEG:g} deg) up to {top:.3g} Hz, below the model's mode of {listed}: "
            f'{action} (doc/model.md)')
