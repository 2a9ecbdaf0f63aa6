"""What the vibration monitor gives: every joint's oscillation at K estimate instants."""

from typing import NamedTuple

import numpy as np


class VibrationAssessments(NamedTuple):
    """
    Estimates at K instants; per-joint arrays have shape (K, n), NaN where there is none.

    The fields of :class:`~crb_stability.vibration.estimate.Estimates` (frequencies [Hz] are
    natural frequencies |lambda| / 2 pi, amplitudes [m] the tip displacement |beta| L,
    ``*_low`` and ``*_high`` the 90 % intervals, ``cycles`` how many cycles the estimate
    rests on; ``cause``, ``estimate`` and ``note`` index CAUSES, ESTIMATES and NOTES), then
    ``age`` (K, n), the time since the joint's newest valid sample [s] (inf: none), and
    ``message`` (K, n), the level's reason in words, ``stamp_ns`` (K,), the stamp of the
    joint state after which each estimate was made, and ``now_ns`` (K,), when that joint state
    was used (the caller's clock; its stamp where not given).
    """

    level: np.ndarray
    frequency: np.ndarray
    frequency_low: np.ndarray
    frequency_high: np.ndarray
    damping_ratio: np.ndarray
    damping_low: np.ndarray
    damping_high: np.ndarray
    amplitude: np.ndarray
    amplitude_low: np.ndarray
    amplitude_high: np.ndarray
    cycles: np.ndarray
    cause: np.ndarray
    estimate: np.ndarray
    note: np.ndarray
    duration: np.ndarray
    rate_too_low: np.ndarray
    above_warn: np.ndarray
    observed_low: np.ndarray
    above_band: np.ndarray
    age: np.ndarray
    message: np.ndarray
    stamp_ns: np.ndarray
    now_ns: np.ndarray

    def __len__(self):
        """Return the number of instants K."""
        return self.stamp_ns.size

    @classmethod
    def of(cls, estimates, age, messages, stamps_ns, now_ns):
        """Return K instants of n joints from R = K n row estimates (instant-major)."""
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        shape = (stamps.size, -1)
        return cls(*(np.asarray(v).reshape(shape) for v in estimates),
                   np.asarray(age, dtype=float).reshape(shape),
                   np.asarray(messages, dtype=object).reshape(shape), stamps,
                   np.asarray(now_ns, dtype=np.int64))

    @classmethod
    def empty(cls, n):
        """Return no estimates for n joints."""
        fields = [np.zeros((0, n), dtype=np.int8)] + [np.zeros((0, n)) for _ in range(10)]
        fields += [np.zeros((0, n), dtype=np.int8) for _ in range(3)]
        fields += [np.zeros((0, n)), np.zeros((0, n), dtype=bool), np.zeros((0, n), dtype=bool),
                   np.zeros((0, n)), np.zeros((0, n))]
        return cls(*fields, np.zeros((0, n)), np.zeros((0, n), dtype=object),
                   np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))

    @staticmethod
    def concat(parts, n):
        """Return the estimates of ``parts`` one after the other."""
        parts = [p for p in parts if len(p)]
        if not parts:
            return VibrationAssessments.empty(n)
        return VibrationAssessments(*(np.concatenate(fields) for fields in zip(*parts)))
