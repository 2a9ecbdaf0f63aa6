"""
What an analysis accumulates as it runs: CSV rows, per-joint statistics, the timeline's bins.

Memory is bounded by the report (a fixed number of time bins), not by the recording.
"""

import math

import numpy as np

from .csv_output import csv_fields, ns_text, PartialCsv
from ..fuzzy import TERMS
from ..monitor import array_stamp

CSV_COLUMNS = ('stamp', 'time', 'joint', 'grade', 'score', 'index', 'acceleration', 'deflection',
               'moment_of_inertia')
#: With the arm's URDF (robot_description), after CSV_COLUMNS: g(q) [N m], |g / S| L [m].
DESCRIBED_COLUMNS = ('gravity_torque', 'static_deflection')


#: Time bins of timeline.png.
TIMELINE_BINS = 1200
#: The time base of every output's ``time`` (CSV columns, summaries, figures' axes).
TIME_BASE = ("s since the recording's first message, by receive time (the bag's clock, as "
             'rosbag players show it)')


def track_minimum(values, minimum, tracked):
    """
    Lower ``minimum`` (n,) in place to the least of each column of ``values`` (K, n).

    ``tracked`` are ``(of_rows, at_minimum)`` pairs: ``at_minimum`` (n,) takes the entry of
    ``of_rows`` (K,) (a stamp, a time) of the row of each new minimum.
    """
    row = np.argmin(values, axis=0)
    lowest = values[row, np.arange(values.shape[1])]
    better = lowest < minimum
    minimum[better] = lowest[better]
    for of_rows, at_minimum in tracked:
        at_minimum[better] = of_rows[row[better]]


class Report:
    """Accumulates what the analysis writes: CSV rows, per-joint statistics, the timeline."""

    def __init__(self, out_dir, joint_names, start_ns, end_ns, keep_values=False,
                 described=False):
        self.names = joint_names
        n = len(joint_names)
        columns = CSV_COLUMNS + (DESCRIBED_COLUMNS if described else ())
        self._csv = PartialCsv(out_dir, 'stability.csv', columns) if out_dir else None
        self._stale_tail = ',' * (len(columns) - 4)    # after stamp, time, joint, 'stale'
        self._csv_names = csv_fields(joint_names)
        self.count = 0
        self.grades = {term: np.zeros(n, dtype=np.int64) for term in TERMS + ('stale',)}
        self.min_score = np.full(n, np.inf)
        self.min_score_stamp = np.full(n, -1, dtype=np.int64)
        self.min_score_now = np.full(n, -1, dtype=np.int64)     # its assessment instant
        self.max_acceleration = np.full(n, -np.inf)
        self.max_deflection = np.full(n, -np.inf)
        self.start, self.end = start_ns, max(end_ns, start_ns + 1)
        shape = (TIMELINE_BINS, n)
        self.bins = {'score_min': np.full(shape, np.nan), 'score_max': np.full(shape, np.nan),
                     'acceleration': np.full(shape, np.nan),
                     'deflection': np.full(shape, np.nan), 'stale': np.zeros(shape, bool)}
        self.keep_values = keep_values
        #: the VibrationReport (set by the analysis; None without vibration monitoring)
        self.vibration = None
        self.values = []               # (acceleration, deflection) of valid joints, calibration

    def add(self, a):
        k = len(a)
        if not k:
            return
        self.count += k
        valid = a.valid
        for term in TERMS:
            self.grades[term] += ((a.grade == term) & valid).sum(axis=0)
        self.grades['stale'] += (~valid).sum(axis=0)
        track_minimum(np.where(valid, a.score, np.inf), self.min_score,
                      ((a.stamp_ns, self.min_score_stamp), (a.now_ns, self.min_score_now)))
        self.max_acceleration = np.maximum(self.max_acceleration,
                                           np.where(valid, a.acceleration, -np.inf).max(axis=0))
        self.max_deflection = np.maximum(self.max_deflection,
                                         np.where(valid, a.deflection, -np.inf).max(axis=0))
        self._bin(a)
        if self.keep_values:
            self.values.append((np.where(valid, a.acceleration, np.nan).astype(np.float32),
                                np.where(valid, a.deflection, np.nan).astype(np.float32)))
        if self._csv is not None:
            self._write_rows(a)

    def _bin(self, a):
        where = ((a.now_ns - self.start) * TIMELINE_BINS // (self.end - self.start)).clip(
            0, TIMELINE_BINS - 1)
        valid = a.valid
        bins = self.bins
        for key, values, ufunc in (('score_min', a.score, np.fmin),
                                   ('score_max', a.score, np.fmax),
                                   ('acceleration', a.acceleration, np.fmax),
                                   ('deflection', a.deflection, np.fmax)):
            ufunc.at(bins[key], where, np.where(valid, values, np.nan))
        np.logical_or.at(bins['stale'], where, ~valid)

    def _write_rows(self, a):
        n = len(self.names)
        # stamp: as /stability's header (the newest joint state used: latency can be traced);
        # time: the assessment's own instant, on the time base of every output.
        heads = [head for head in (f'{ns_text(array_stamp(a, k))},{self.time(int(a.now_ns[k]))!r}'
                                   for k in range(len(a))) for _ in range(n)]
        fields = (a.score, a.index, a.acceleration, a.deflection, a.moment_of_inertia)
        if a.gravity_torque is not None:
            fields += (a.gravity_torque, a.static_deflection)
        numbers = zip(*(map(repr, values.ravel().tolist()) for values in fields))
        stale = self._stale_tail
        self._csv.write(''.join([
            f'{head},{name},{grade},{",".join(row)}\r\n' if valid
            else f'{head},{name},stale{stale}\r\n'
            for head, name, valid, grade, row in zip(
                heads, self._csv_names * len(a), a.valid.ravel().tolist(),
                a.grade.ravel().tolist(), numbers)]))

    def time(self, now_ns):
        """Return an instant of the receive clock [ns] on :data:`TIME_BASE` [s]."""
        return (now_ns - self.start) * 1e-9

    def close(self, keep):
        """Keep (rename) or remove stability.csv."""
        if self._csv is not None:
            self._csv.close(keep)

    def joints(self):
        out = {}
        total = max(self.count, 1)
        for j, name in enumerate(self.names):
            entry = {term: self.grades[term][j] / total for term in TERMS + ('stale',)}
            finite = math.isfinite(self.min_score[j])
            entry.update(
                min_score=float(self.min_score[j]) if finite else None,
                min_score_stamp=float(ns_text(self.min_score_stamp[j])) if finite else None,
                min_score_time=self.time(int(self.min_score_now[j])) if finite else None,
                max_acceleration=(float(self.max_acceleration[j])
                                  if math.isfinite(self.max_acceleration[j]) else None),
                max_deflection=(float(self.max_deflection[j])
                                if math.isfinite(self.max_deflection[j]) else None))
            out[name] = {k: (float(v) if isinstance(v, np.floating) else v)
                         for k, v in entry.items()}
        return out
