"""
A joint's signal on a uniform time grid, built as the samples come: what the estimator reads.

Joint states come at irregular stamps (jitter, lost messages) and, on some arms, far faster
than the band of interest. :class:`UniformSignal` turns n signals sampled at the joint states'
stamps into samples on a uniform grid of times ``k dt`` (integer nanoseconds, aligned to the
clock's epoch), streaming: each block is low-passed (a Butterworth filter whose state carries
over, only when the rate is more than twice the grid's) and interpolated linearly onto the grid
points it reaches. The grid keeps ``GRID_SAMPLES_PER_CYCLE`` (:mod:`.settings`) samples per
cycle of ``max_frequency`` (or the input's own rate, when that is lower).

The grid points are a function of the samples alone, in order: the same however the stream was
cut into blocks (live or from a recording). A stamp step longer than :data:`GAP_INTERVALS`
nominal intervals, a stamp going back, or a rate that changes for :data:`RATE_SAMPLES` samples
in a row starts a new segment (counted in :attr:`UniformSignal.restarts`). A joint's non-finite
sample holds its last finite value; after a run of them longer than a gap, that joint's window
starts again at its next finite sample.
"""

import numpy as np
import scipy.signal

from .history import TimedRows
from .settings import GRID_SAMPLES_PER_CYCLE
from ..params import NEVER

#: A stamp step longer than this many nominal intervals is a gap: the window restarts.
GAP_INTERVALS = 4
#: Samples that set a segment's nominal rate; as many off-rate intervals in a row restart it.
RATE_SAMPLES = 16
#: An interval outside [1/1.33, 1.33] x nominal is off-rate (jitter of 20 % is not).
RATE_TOLERANCE = 1.33


class UniformSignal:
    """
    n signals resampled onto a uniform grid as their samples arrive.

    Parameters
    ----------
    n : int
        Number of signals (joints).
    max_frequency : float
        Highest frequency of interest [Hz]: sets the grid spacing and the anti-alias filter.
    keep_ns : int
        Grid history kept [ns] (the longest window read).

    Attributes
    ----------
    times : ndarray, shape (m,), int64
        Grid times [ns] of the current segment.
    values : ndarray, shape (m, n)
        The signals there.
    joint_start_ns : ndarray, shape (n,), int64
        Per joint, where its samples start being valid in the current segment [ns].
    newest_valid_ns : ndarray, shape (n,), int64
        Per joint, the stamp of its newest finite sample (NEVER: none).
    restarts : int
        Segments started by a gap, a stamp going back or a change of rate.

    """

    def __init__(self, n, max_frequency, keep_ns):
        self.n = n
        self._max_frequency = float(max_frequency)
        self._keep_ns = int(keep_ns)
        self.restarts = 0
        self.newest_valid_ns = np.full(n, NEVER, dtype=np.int64)
        #: a list to which every new block of grid points is appended, (times, values); None:
        #: not kept (the analyser's spectrogram reads it)
        self.tap = None
        self._new_segment()

    def _new_segment(self):
        n = self.n
        self._waiting = []                  # raw blocks before the rate is known
        self.nominal_ns = None              # median raw interval of the segment [ns]
        self.dt_ns = None                   # grid spacing [ns]
        self._sos = self._zi = None         # anti-alias filter and its state (None: none)
        self._previous = None               # (stamp, filtered values) of the last raw sample
        self._held = np.full(n, np.nan)     # last finite raw value per joint
        self._last_finite_ns = np.full(n, NEVER, dtype=np.int64)
        self._off_rate = 0                  # off-rate intervals in a row so far
        self._grid = TimedRows(n)           # the grid points of the segment
        self.joint_start_ns = np.full(n, NEVER, dtype=np.int64)

    @property
    def times(self):
        """Return the grid times [ns] of the current segment (m,), int64."""
        return self._grid.times

    @property
    def values(self):
        """Return the signals at those times (m, n)."""
        return self._grid.values

    @property
    def rate_hz(self):
        """Return the grid's sample rate [Hz], None before the input rate is known."""
        return None if self.dt_ns is None else 1e9 / self.dt_ns

    @property
    def input_rate_hz(self):
        """Return the input's nominal rate [Hz] in the current segment, None before known."""
        return None if self.nominal_ns is None else 1e9 / self.nominal_ns

    def append(self, stamps_ns, values, restart):
        """
        Add raw samples in stamp order within each segment.

        Parameters
        ----------
        stamps_ns : ndarray, shape (k,), int64
            Stamps [ns].
        values : ndarray, shape (k, n)
            The signals; NaN where a joint's sample is missing or invalid.
        restart : ndarray, shape (k,), bool
            The sample starts a new segment (a jump of the stamps).

        """
        k = stamps_ns.size
        if not k:
            return
        finite = np.isfinite(values)
        if finite.all():
            np.maximum(self.newest_valid_ns, stamps_ns.max(), out=self.newest_valid_ns)
        elif finite.any():
            newest = np.where(finite, stamps_ns[:, None], NEVER).max(axis=0)
            self.newest_valid_ns = np.maximum(self.newest_valid_ns, newest)
        bounds = [0] + [int(c) for c in np.flatnonzero(restart) if c > 0] + [k]
        for a, b in zip(bounds[:-1], bounds[1:]):
            if restart[a] and (self.nominal_ns is not None or self._waiting):
                self.restarts += 1
                self._new_segment()
            self._take(stamps_ns[a:b], values[a:b])
        self._trim()

    def _take(self, stamps, values):
        """Add samples of one segment (so far): learn the rate, or split at gaps and feed."""
        if self.nominal_ns is None:
            self._waiting.append((stamps, values))
            if sum(block[0].size for block in self._waiting) < RATE_SAMPLES:
                return
            stamps, values = (np.concatenate(parts) for parts in zip(*self._waiting))
            self._waiting = []
            self._start(stamps[:RATE_SAMPLES])      # the first ones, however they came
        nominal = self.nominal_ns
        if self._previous is None:
            steps = np.diff(stamps, prepend=stamps[0] - nominal)
        else:
            steps = np.diff(stamps, prepend=self._previous[0])
        off = (steps * RATE_TOLERANCE < nominal) | (steps > RATE_TOLERANCE * nominal)
        if not off.any():                           # on rate throughout: no gap, no split
            self._off_rate = 0
            self._feed(stamps, values)
            return
        # Off-rate intervals in a row, ending at each sample (carried over from before).
        index = np.arange(steps.size)
        since = np.maximum.accumulate(np.where(off, -1, index))
        run = np.where(since >= 0, index - since, index + 1 + self._off_rate)
        split = np.flatnonzero((steps > GAP_INTERVALS * nominal) | (run >= RATE_SAMPLES))
        if split.size:
            i = int(split[0])
            if i:
                self._feed(stamps[:i], values[:i])
            self.restarts += 1
            self._new_segment()
            self._take(stamps[i:], values[i:])
            return
        self._off_rate = int(run[-1])
        self._feed(stamps, values)

    def _start(self, stamps):
        """Set the segment's nominal rate, the grid and the anti-alias filter."""
        self.nominal_ns = max(int(np.median(np.diff(stamps))), 1)
        input_rate = 1e9 / self.nominal_ns
        q = max(1, int(input_rate // (GRID_SAMPLES_PER_CYCLE * self._max_frequency)))
        self.dt_ns = q * self.nominal_ns
        if q > 1:
            # Butterworth, 4th order, at 80 % of the grid's Nyquist frequency.
            self._sos = scipy.signal.butter(4, 0.8 / q, output='sos')

    def _feed(self, stamps, values):
        """Filter raw samples of the segment and add the grid points they complete."""
        finite = np.isfinite(values)
        if finite.all():
            # Every joint in every sample (the common case): within a segment consecutive
            # stamps are never a gap apart, so only the first can end a joint's absence.
            last = self._last_finite_ns
            returned = (last != NEVER) & (stamps[0] - last > GAP_INTERVALS * self.nominal_ns)
            self.joint_start_ns[returned] = np.maximum(self.joint_start_ns[returned], stamps[0])
            self.joint_start_ns[self.joint_start_ns == NEVER] = stamps[0]
            last[:] = stamps[-1]
        else:
            values = self._mark_missing(stamps, values, finite)
        self._held = values[-1].copy()
        if self._sos is not None:
            if self._zi is None:
                # Start at rest on the first sample: no step into the filter.
                self._zi = scipy.signal.sosfilt_zi(self._sos)[:, :, None] * values[0]
            values = self._filter(values)
        if self._previous is None:
            all_stamps, all_values = stamps, values
        else:
            all_stamps = np.concatenate([[self._previous[0]], stamps])
            all_values = np.concatenate([self._previous[1][None, :], values])
        self._previous = (int(stamps[-1]), values[-1].copy())
        dt = self.dt_ns
        first_k, last_k = all_stamps[0] // dt + 1, all_stamps[-1] // dt
        if last_k < first_k:
            return
        times = np.arange(first_k, last_k + 1, dtype=np.int64) * dt
        right = np.searchsorted(all_stamps, times, side='left')
        left = right - 1
        weight = ((times - all_stamps[left]) / (all_stamps[right] - all_stamps[left]))[:, None]
        grid = all_values[left] + weight * (all_values[right] - all_values[left])
        self._grid.append(times, grid)
        if self.tap is not None:
            self.tap.append((times, grid))

    def _mark_missing(self, stamps, values, finite):
        """Track the joints' valid spans in a block with missing samples; return it held."""
        marks = np.where(finite, stamps[:, None], NEVER)
        # Per row and joint, the stamp of the joint's previous finite sample.
        before = np.maximum.accumulate(np.concatenate([self._last_finite_ns[None, :],
                                                       marks[:-1]]), axis=0)
        self._last_finite_ns = np.maximum(self._last_finite_ns, marks.max(axis=0))
        first = (self.joint_start_ns == NEVER) & finite.any(axis=0)
        self.joint_start_ns[first] = stamps[np.argmax(finite[:, first], axis=0)]
        # A joint back after a run of missing samples longer than a gap starts again there.
        returned = finite & (before != NEVER) & (stamps[:, None] - before
                                                 > GAP_INTERVALS * self.nominal_ns)
        if returned.any():
            self.joint_start_ns = np.maximum(self.joint_start_ns,
                                             np.where(returned, stamps[:, None], NEVER).max(0))
        # A missing sample holds the joint's last finite value (0 before the first).
        rows = np.maximum.accumulate(np.where(finite, np.arange(stamps.size)[:, None], -1),
                                     axis=0)
        held = np.where(np.isnan(self._held), 0.0, self._held)
        return np.where(rows >= 0, values[np.maximum(rows, 0), np.arange(self.n)], held)

    def _filter(self, values):
        """
        Run the anti-alias filter over a block (k, n), its state carried over.

        Its second-order sections one after the other by ``lfilter``: what ``sosfilt`` computes
        (the same recursion), at a seventh of its fixed cost per call on a block of a few
        samples (67 against 9 us a section, measured here).
        """
        for s, section in enumerate(self._sos):
            values, self._zi[s] = scipy.signal.lfilter(section[:3], section[3:], values, axis=0,
                                                       zi=self._zi[s])
        return values

    def _trim(self):
        """Forget grid points older than ``keep_ns`` (and a step) before the newest."""
        if len(self._grid):
            self._grid.forget_before(self.times[-1] - self._keep_ns - self.dt_ns)

    def window(self, length_ns):
        """
        Return the grid samples of the last ``length_ns`` [ns].

        ``(times (m,), values (m, n), starts (n,))``, ``starts`` the index of each joint's first
        valid sample in them.
        """
        if not self.times.size:
            return self.times, self.values, np.zeros(self.n, dtype=np.intp)
        begin = int(np.searchsorted(self.times, self.times[-1] - length_ns, side='left'))
        times = self.times[begin:]
        starts = np.searchsorted(times, self.joint_start_ns, side='left')
        return times, self.values[begin:], starts
