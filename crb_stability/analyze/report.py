"""
What an analysis accumulates as it runs: CSV rows, per-joint statistics, the timeline's bins.

Memory is bounded by the report (a fixed number of time bins), not by the recording.
"""

import csv
import io
import math
import os

import numpy as np

from ..fuzzy import TERMS
from ..monitor import array_stamp

CSV_COLUMNS = ('stamp', 'joint', 'grade', 'score', 'index', 'acceleration', 'deflection',
               'moment_of_inertia')


#: Time bins of timeline.png.
TIMELINE_BINS = 1200


def _csv_fields(texts):
    """Return each text as the csv module writes it as one field."""
    out = []
    for text in texts:
        line = io.StringIO()
        csv.writer(line).writerow([text])
        out.append(line.getvalue().rstrip('\r\n'))
    return out


def _ns_text(stamp_ns):
    """Return an integer-nanosecond stamp as exact decimal seconds."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return f'{sec}.{nsec:09d}'


class Report:
    """Accumulates what the analysis writes: CSV rows, per-joint statistics, the timeline."""

    def __init__(self, out_dir, joint_names, start_ns, end_ns, keep_values=False):
        self.names = joint_names
        n = len(joint_names)
        self.csv_path = out_dir / 'stability.csv.partial' if out_dir else None
        self._csv = None
        if self.csv_path is not None:
            self._stream = open(self.csv_path, 'w', newline='', encoding='utf-8')
            self._csv = csv.writer(self._stream)
            self._csv.writerow(CSV_COLUMNS)
            # Rows are written as text for speed: names quoted the way the csv module does.
            self._csv_names = _csv_fields(joint_names)
        self.count = 0
        self.grades = {term: np.zeros(n, dtype=np.int64) for term in TERMS + ('stale',)}
        self.min_score = np.full(n, np.inf)
        self.min_score_stamp = np.full(n, -1, dtype=np.int64)
        self.max_acceleration = np.full(n, -np.inf)
        self.max_deflection = np.full(n, -np.inf)
        self.start, self.end = start_ns, max(end_ns, start_ns + 1)
        shape = (TIMELINE_BINS, n)
        self.bins = {'score_min': np.full(shape, np.nan), 'score_max': np.full(shape, np.nan),
                     'acceleration': np.full(shape, np.nan),
                     'deflection': np.full(shape, np.nan), 'stale': np.zeros(shape, bool)}
        self.keep_values = keep_values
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
        score = np.where(valid, a.score, np.inf)
        row = np.argmin(score, axis=0)
        lowest = score[row, np.arange(score.shape[1])]
        better = lowest < self.min_score
        self.min_score[better] = lowest[better]
        self.min_score_stamp[better] = a.stamp_ns[row[better]]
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
        stamps = [_ns_text(array_stamp(a, k)) for k in range(len(a)) for _ in range(n)]
        numbers = [map(repr, values.ravel().tolist()) for values in (
            a.score, a.index, a.acceleration, a.deflection, a.moment_of_inertia)]
        self._stream.write(''.join([
            f'{stamp},{name},{grade},{score},{index},{acc},{defl},{mi}\r\n' if valid
            else f'{stamp},{name},stale,,,,,\r\n'
            for stamp, name, valid, grade, score, index, acc, defl, mi in zip(
                stamps, self._csv_names * len(a), a.valid.ravel().tolist(),
                a.grade.ravel().tolist(), *numbers)]))

    def close(self, keep):
        if self._csv is not None:
            self._stream.close()
            if keep:
                os.replace(self.csv_path, self.csv_path.with_suffix(''))
            else:
                self.csv_path.unlink(missing_ok=True)

    def joints(self):
        out = {}
        total = max(self.count, 1)
        for j, name in enumerate(self.names):
            entry = {term: self.grades[term][j] / total for term in TERMS + ('stale',)}
            finite = math.isfinite(self.min_score[j])
            entry.update(
                min_score=float(self.min_score[j]) if finite else None,
                min_score_stamp=float(_ns_text(self.min_score_stamp[j])) if finite else None,
                max_acceleration=(float(self.max_acceleration[j])
                                  if math.isfinite(self.max_acceleration[j]) else None),
                max_deflection=(float(self.max_deflection[j])
                                if math.isfinite(self.max_deflection[j]) else None))
            out[name] = {k: (float(v) if isinstance(v, np.floating) else v)
                         for k, v in entry.items()}
        return out
