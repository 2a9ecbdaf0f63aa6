"""
Each link's angular acceleration, estimated from the joint states used so far.

A local polynomial fit of the link velocity over the last ``estimation_window`` seconds,
differentiated at the newest stamp (no lag); for a stream without velocities, the second
derivative of a position fit one degree higher (:mod:`~crb_stability.monitor.estimation`). An
estimate is withheld until the samples since a (re)start span :data:`MIN_SPAN` of the window,
and the last one is held through the restart while it is recent; and when the window cannot
hold the samples the fit needs at the observed rate, :attr:`AccelerationEstimator.advice` says
which window would.
"""

import statistics

import numpy as np

from .assessments import shortest_window, WindowAdvice
from .estimation import last_finite_rows, LocalPolynomial, SampleHistory
from .settings import WINDOW_CAPACITY
from ..params import NEVER

#: A fit is used once its segment spans this fraction of the window: the first 5-sample fits
#: after a (re)start are 10-1000x noisier than a full window's; over 2/3 of it the noise is at
#: most (3/2)^2.5 = 2.8x (positions, second derivative) or (3/2)^1.5 = 1.8x (velocities).
MIN_SPAN = 2 / 3


class AccelerationEstimator:
    """
    Link angular accelerations [rad/s^2] of n joints from their velocities or positions.

    Parameters
    ----------
    n : int
        Number of joints.
    window_ns : int
        ``estimation_window`` [ns].
    polyorder : int
        ``estimation_polyorder``: the degree of the velocity fit (positions: one more).

    """

    def __init__(self, n, window_ns, polyorder):
        self._window_ns = window_ns
        self._min_span_ns = int(window_ns * MIN_SPAN)
        self.history = SampleHistory(n, ('velocity', 'position'), window_ns, WINDOW_CAPACITY)
        self._velocity_fit = LocalPolynomial(window_ns, polyorder, 1)
        self._position_fit = LocalPolynomial(window_ns, polyorder + 1, 2)
        self._held_acceleration = np.full(n, np.nan)    # alpha [rad/s^2], last estimate
        self._estimated_at = np.full(n, NEVER)          # arrival of its newest sample [ns]
        #: WindowAdvice while the window holds too few samples for the fit, else None
        self.advice = None
        #: the typical sample interval [s] observed (0 before it is seen)
        self.sample_interval_s = 0.0

    def __len__(self):
        """Return the number of samples held."""
        return len(self.history)

    @property
    def restarts(self):
        """Return how often the estimator restarted (gaps, stamps jumping back)."""
        return self.history.restarts

    def append(self, stamps_ns, velocity, position, restart):
        """Add samples (k,) and (k, n); return the history index of the first new one."""
        self.history.append(stamps_ns, {'velocity': velocity, 'position': position}, restart)
        return self.history.first_new

    def at(self, newest, sample_arrival):
        """
        Return the accelerations at K instants, and when the samples they rest on arrived.

        ``newest`` (K,) is the history index of the newest sample as of each instant (-1:
        none), ``sample_arrival`` (K,) [ns] its arrival. Returns ``alpha`` (K, n) [rad/s^2]
        and ``estimated_at`` (K, n) [ns]: where a fit fails or is withheld (an estimator
        restart less than :data:`MIN_SPAN` of the window ago), the last estimate is held, with
        the arrival it was made at, so that it ages.
        """
        K = newest.size
        n = self._held_acceleration.size
        # The fits at the newest sample as of each assessment.
        estimate = np.full((K, n), np.nan)
        have = newest >= 0
        if have.any():
            ends = newest[have]
            starts = self.history.windows(ends)
            full = ~self.history.cut_short(starts, ends, self._min_span_ns)
            if full.any():
                estimate[np.flatnonzero(have)[full]] = self._fit(starts[full], ends[full])
        if np.isfinite(estimate).all():          # every fit held (the usual case): as below
            self._held_acceleration = estimate[-1].copy()
            self._estimated_at = np.full(n, sample_arrival[-1])
            return estimate, np.repeat(sample_arrival[:, None], n, axis=1)
        # Keep the last estimate through an estimator restart, but only while it is recent:
        # it ages from the arrival of the newest sample it was made from.
        held = np.concatenate([self._held_acceleration[None, :], estimate])
        made = np.concatenate([self._estimated_at[None, :],
                               np.broadcast_to(sample_arrival[:, None], (K, n))])
        last = last_finite_rows(held)
        joints = np.arange(n)
        alpha = held[last, joints][1:]
        estimated_at = made[last, joints][1:]
        self._held_acceleration = alpha[-1].copy()
        self._estimated_at = estimated_at[-1].copy()
        return alpha, estimated_at

    def _fit(self, starts, ends):
        """Return the fits (K, n) over windows ``starts``-``ends``: velocities, else positions."""
        history = self.history
        fits = self._velocity_fit.evaluate(history.stamps_ns, history.values['velocity'],
                                           starts, ends)
        missing = np.isnan(fits).any(axis=1)
        if missing.any():
            by_position = self._position_fit.evaluate(
                history.stamps_ns, history.values['position'], starts[missing], ends[missing])
            fits[missing] = np.where(np.isnan(fits[missing]), by_position, fits[missing])
        return fits

    def update_advice(self, has_velocity):
        """Say when the window cannot hold the samples the fit needs at the observed rate."""
        history = self.history
        m = len(history)
        if not m:
            return
        fit = self._velocity_fit if has_velocity else self._position_fit
        needed = fit.min_samples
        segment = history.stamps_ns[history.segment_start[m - 1]:]
        if segment.size < 4:                 # too few to tell the rate
            return
        # The typical interval: one missing or late sample does not change it.
        interval_ns = float(statistics.median(np.diff(segment[-16:]).tolist()))
        holds = int(self._window_ns // interval_ns) + 1
        self.sample_interval_s = interval = interval_ns * 1e-9
        self.advice = (None if holds >= needed else WindowAdvice(
            1.0 / interval, holds, needed, shortest_window(needed, interval)))
