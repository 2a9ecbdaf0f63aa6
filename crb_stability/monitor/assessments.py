"""What the monitor gives: its grading of every joint at K instants, and the window advice."""

import math
from typing import NamedTuple

import numpy as np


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
    scale = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    return round(math.ceil(round(value / scale, 9)) * scale, 12)
