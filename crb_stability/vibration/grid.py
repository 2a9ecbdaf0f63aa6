"""
A joint's signal on a uniform time grid, built as the samples come: what the estimator reads.

Joint states come at irregular stamps (jitter, lost messages) and, on some arms, far faster
than the band of interest. :class:`UniformSignal` turns n signals sampled at the joint states'
stamps into samples on a uniform grid, streaming, and feeds them to the band pyramid
(:mod:`.pyramid`). The grid's first point is the segment's first sample and its spacing a whole
number of nominal intervals (the :class:`~.bands.BandPlan`'s decimation), so a regular stream's
grid points are its own samples: no interpolation loss. Where the input is decimated, each
block is low-passed first (the plan's anti-alias Butterworth, its state carried over); jitter
is interpolated linearly.

The grid points are a function of the samples alone, in order: the same however the stream
was cut into blocks (live or from a recording).

- A stamp step longer than :data:`GAP_INTERVALS` nominal intervals is a **gap**. Up to
  ``max_bridge_ns`` it is **bridged**: the missing samples are interpolated at the nominal
  rate, and it is a hole for the bands whose shortest period it would distort (see
  :mod:`.pyramid`); counted in :attr:`UniformSignal.bridged`. Longer, or a rate that changes
  for :data:`RATE_SAMPLES` samples in a row, starts a new segment (counted in
  :attr:`UniformSignal.restarts`), as does a sample flagged ``restart`` (a stamp jump).
- A joint's non-finite sample holds its last finite value; the run is a hole of that joint
  when it ends, and a joint is valid only from its first finite sample.
"""

import numpy as np

from .bands import BandPlan
from .pyramid import at_rest, filter_block, Pyramid
from ..params import NEVER

#: A stamp step longer than this many nominal intervals is a gap (bridged or a restart).
GAP_INTERVALS = 4
#: Samples that set a segment's nominal rate; as many off-rate intervals in a row restart it.
RATE_SAMPLES = 16
#: An interval outside [1/1.33, 1.33] x nominal is off-rate (jitter of 20 % is not).
RATE_TOLERANCE = 1.33


class UniformSignal:
    """
    n signals resampled onto a uniform grid as their samples arrive, and their bands.

    Parameters
    ----------
    n : int
        Number of signals (joints).
    settings : crb_stability.vibration.settings.VibrationSettings
        The band (the plan is made once the input rate is known).
    max_bridge_ns : int
        The longest gap bridged [ns]; longer ones restart.

    Attributes
    ----------
    plan : BandPlan or None
        The current segment's band plan (None before the input rate is known).
    pyramid : Pyramid or None
        The current segment's band signals.
    newest_valid_ns : ndarray, shape (n,), int64
        Per joint, the stamp of its newest finite sample (NEVER: none).
    restarts : int
        Segments started by a long gap, a stamp jump or a change of rate.
    bridged : int
        Gaps bridged.
    tap : list or None
        When a list, every new block of level-0 points is appended to it, (times, values)
        (the analyser's spectrogram reads it).

    """

    def __init__(self, n, settings, max_bridge_ns):
        self.n = n
        self._settings = settings
        self._max_bridge_ns = int(max_bridge_ns)
        self.restarts = self.bridged = 0
        self.newest_valid_ns = np.full(n, NEVER, dtype=np.int64)
        self.tap = None
        self._new_segment()

    def _new_segment(self):
        n = self.n
        self._waiting = []                  # raw blocks before the rate is known
        self.nominal_ns = None              # median raw interval of the segment [ns]
        self.dt_ns = None                   # level-0 spacing [ns]
        self.plan = self.pyramid = None
        self._zi = None                     # anti-alias filter state (None: none)
        self._origin = None                 # the segment's first stamp: grid point 0 [ns]
        self._previous = None               # (stamp, filtered values) of the last raw sample
        self._held = np.full(n, np.nan)     # last finite raw value per joint
        self._last_finite_ns = np.full(n, NEVER, dtype=np.int64)
        self._off_rate = 0                  # off-rate intervals in a row so far
        self._first_finite_ns = np.full(n, NEVER, dtype=np.int64)
        self._early_holes = []              # holes found before the bands exist

    @property
    def rate_hz(self):
        """Return level 0's sample rate [Hz], None before the input rate is known."""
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
                self._restart()
            self._take(stamps_ns[a:b], values[a:b])

    def _restart(self):
        self.restarts += 1
        self._new_segment()

    def _take(self, stamps, values):
        """Add samples of one segment (so far): learn the rate, bridge or split at gaps, feed."""
        while stamps.size:
            if self.nominal_ns is None:
                self._waiting.append((stamps, values))
                if sum(block[0].size for block in self._waiting) < RATE_SAMPLES:
                    return
                stamps, values = (np.concatenate(parts) for parts in zip(*self._waiting))
                self._waiting = []
                self._start(stamps[:RATE_SAMPLES])      # the first ones, however they came
            stamps, values = self._take_in_segment(stamps, values)

    def _take_in_segment(self, stamps, values):
        """Feed samples up to the first gap or split; return those after it (to take next)."""
        nominal = self.nominal_ns
        before = stamps[0] - nominal if self._previous is None else self._previous[0]
        steps = np.diff(stamps, prepend=before)
        off = (steps * RATE_TOLERANCE < nominal) | (steps > RATE_TOLERANCE * nominal)
        if not off.any():                           # on rate throughout: no gap, no split
            self._off_rate = 0
            self._feed(stamps, values)
            return stamps[:0], values[:0]
        # Off-rate intervals in a row, ending at each sample (carried over from before).
        index = np.arange(steps.size)
        since = np.maximum.accumulate(np.where(off, -1, index))
        run = np.where(since >= 0, index - since, index + 1 + self._off_rate)
        event = np.flatnonzero((steps > GAP_INTERVALS * nominal) | (run >= RATE_SAMPLES))
        if not event.size:
            self._off_rate = int(run[-1])
            self._feed(stamps, values)
            return stamps[:0], values[:0]
        i = int(event[0])
        if i:
            self._feed(stamps[:i], values[:i])
        if self._previous is not None and steps[i] <= self._max_bridge_ns \
                and run[i] < RATE_SAMPLES:
            self._bridge(int(stamps[i]), values[i])     # then the rest, from this sample
            self._off_rate = 0
        else:
            self._restart()
        return stamps[i:], values[i:]

    def _bridge(self, stamp, value):
        """Feed samples at the nominal rate from the last one up to ``stamp`` (a hole)."""
        last, held = self._previous[0], self._held
        # At least 3: a bridged step is longer than GAP_INTERVALS (4) nominal intervals.
        count = int(round((stamp - last) / self.nominal_ns)) - 1
        fraction = np.arange(1, count + 1) / (count + 1)
        target = np.where(np.isfinite(value), value, held)
        filled = held + fraction[:, None] * (target - held)
        times = last + np.round(fraction * (stamp - last)).astype(np.int64)
        self._feed(times, filled, synthetic=True)
        self.bridged += 1
        self._hole(stamp, stamp - last, np.ones(self.n, dtype=bool))

    def _start(self, stamps):
        """Set the segment's nominal rate and its band plan."""
        self.nominal_ns = max(int(np.median(np.diff(stamps))), 1)
        self.plan = BandPlan(self._settings, 1e9 / self.nominal_ns)
        self.dt_ns = self.plan.decimation * self.nominal_ns
        self._origin = int(stamps[0])

    def _feed(self, stamps, values, synthetic=False):
        """Filter raw samples of the segment and add the grid points they complete."""
        if not synthetic:
            values = self._track_missing(stamps, values)
        self._held = values[-1].copy()
        sos = self.plan.antialias
        if sos is not None:
            if self._zi is None:
                self._zi = at_rest(sos, values[0])   # at rest on the first sample: no step
            values = filter_block(sos, self._zi, values)
        if self._previous is None:
            all_stamps, all_values = stamps, values
        else:
            all_stamps = np.concatenate([[self._previous[0]], stamps])
            all_values = np.concatenate([self._previous[1][None, :], values])
        had_previous = self._previous is not None
        self._previous = (int(stamps[-1]), values[-1].copy())
        dt, origin = self.dt_ns, self._origin
        first_k = -(-(int(all_stamps[0]) - origin) // dt)       # ceil: the first point in
        if had_previous and first_k * dt + origin == all_stamps[0]:
            first_k += 1                                        # ... made already
        last_k = (int(all_stamps[-1]) - origin) // dt
        if last_k < first_k:
            return
        times = origin + np.arange(first_k, last_k + 1, dtype=np.int64) * dt
        right = np.searchsorted(all_stamps, times, side='left')
        left = np.maximum(right - 1, 0)
        span = all_stamps[right] - all_stamps[left]
        weight = np.where(span > 0, (times - all_stamps[left]) / np.where(span > 0, span, 1), 1.0)
        grid = all_values[left] + weight[:, None] * (all_values[right] - all_values[left])
        if self.pyramid is None:
            self.pyramid = Pyramid(self.plan, grid[0], int(times[0]))
            self._holes_before_start()
        self.pyramid.append(times, grid)
        if self.tap is not None:
            self.tap.append((times, grid))

    def _holes_before_start(self):
        """Joints valid from their first finite sample, and the holes before the bands."""
        first = self._first_finite_ns
        for stamp in np.unique(first[first > self._origin]):
            self.pyramid.valid_from_now_on(int(stamp), first == stamp)
        self.pyramid.valid_from_now_on(np.iinfo(np.int64).max, first == NEVER)
        for hole in self._early_holes:
            self.pyramid.hole(*hole)

    def _track_missing(self, stamps, values):
        """Track each joint's missing runs in a block; return it with missing samples held."""
        finite = np.isfinite(values)
        if finite.all():
            last = self._last_finite_ns
            # Within a block only the first sample can end a joint's absence.
            self._end_holes(stamps[0], last, self._returned(stamps[0], last))
            self._first_seen(stamps[0], last == NEVER)
            last[:] = stamps[-1]
            return values
        marks = np.where(finite, stamps[:, None], NEVER)
        # Per row and joint, the stamp of the joint's previous finite sample.
        before = np.maximum.accumulate(np.concatenate([self._last_finite_ns[None, :],
                                                       marks[:-1]]), axis=0)
        returned = finite & self._returned(stamps[:, None], before)
        for row in np.flatnonzero(returned.any(axis=1)):
            self._end_holes(stamps[row], before[row], returned[row])
        first = finite & (before == NEVER)
        for row in np.flatnonzero(first.any(axis=1)):
            self._first_seen(stamps[row], first[row])
        self._last_finite_ns = np.maximum(self._last_finite_ns, marks.max(axis=0))
        # A missing sample holds the joint's last finite value (0 before the first).
        rows = np.maximum.accumulate(np.where(finite, np.arange(stamps.size)[:, None], -1),
                                     axis=0)
        held = np.where(np.isnan(self._held), 0.0, self._held)
        return np.where(rows >= 0, values[np.maximum(rows, 0), np.arange(self.n)], held)

    def _first_seen(self, stamp, joints):
        """Joints whose first finite sample is at ``stamp``: valid from there."""
        if not joints.any():
            return
        self._first_finite_ns[joints] = stamp
        if self.pyramid is not None:
            self.pyramid.valid_from_now_on(int(stamp), joints)

    def _returned(self, stamp, last):
        """Whether a joint's sample at ``stamp`` ends a hole after its finite one at ``last``."""
        return (last != NEVER) & (stamp - last > GAP_INTERVALS * self.nominal_ns)

    def _end_holes(self, stamp, last, back):
        """Joints ``back`` (n,) at ``stamp`` after their last finite samples ``last``: holes."""
        for duration in np.unique(stamp - last[back]):
            self._hole(int(stamp), int(duration), back & (stamp - last == duration))

    def _hole(self, end_ns, duration_ns, joints):
        """Take a hole in ``joints``; kept until the bands exist (a first block may hold one)."""
        if self.pyramid is None:
            self._early_holes.append((end_ns, duration_ns, joints))
        else:
            self.pyramid.hole(end_ns, duration_ns, joints)
