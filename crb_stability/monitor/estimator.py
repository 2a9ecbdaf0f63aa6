"""
Each link's angular acceleration, estimated from the joint states used so far.

A local polynomial fit of the link velocity over the last ``estimation_window`` seconds,
differentiated at the newest stamp (no lag); for a stream without velocities, the second
derivative of a position fit one degree higher (:mod:`~crb_stability.monitor.estimation`). An
estimate is held through an estimator restart while it is recent; and when the window cannot
hold the samples the fit needs at the observed rate, :attr:`AccelerationEstimator.advice` says
which window would.
"""

import statistics

import numpy as np

from .assessments import round_up, WindowAdvice
from .estimation import LocalPolynomial, SampleHistory
from .settings import WINDOW_CAPACITY
from ..params import NEVER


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
        self.history = SampleHistory(n, ('velocity', 'position'), window_ns, WINDOW_CAPACITY)
        self._velocity_fit = LocalPolynomial(window_ns, polyorder, 1)
        self._position_fit = LocalPolynomial(window_ns, polyorder + 1, 2)
        self._held_acceleration = np.full(n, np.nan)    # alpha [rad/s^2], last estimate
        self._estimated_at = np.full(n, NEVER)          # arrival of its newest sample [ns]
        #: WindowAdvice while the window holds too few samples for the fit, else None
        self.advice = None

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
        and ``estimated_at`` (K, n) [ns]: where a fit fails (an estimator restart), the last
        estimate is held, with the arrival it was made at, so that it ages.
        """
        K = newest.size
        n = self._held_acceleration.size
        # The fits at the newest sample as of each assessment.
        estimate = np.full((K, n), np.nan)
        have = newest >= 0
        if have.any():
            ends = newest[have]
            history = self.history
            starts = history.windows(ends)
            fits = self._velocity_fit.evaluate(history.stamps_ns, history.values['velocity'],
                                               starts, ends)
            missing = np.isnan(fits).any(axis=1)
            if missing.any():
                by_position = self._position_fit.evaluate(
                    history.stamps_ns, history.values['position'], starts[missing],
                    ends[missing])
                fits[missing] = np.where(np.isnan(fits[missing]), by_position, fits[missing])
            estimate[have] = fits
        if np.isfinite(estimate).all():          # every fit held (the usual case): as below
            self._held_acceleration = estimate[-1].copy()
            self._estimated_at = np.full(n, sample_arrival[-1])
            return estimate, np.repeat(sample_arrival[:, None], n, axis=1)
        # Keep the last estimate through an estimator restart, but only while it is recent:
        # it ages from the arrival of the newest sample it was made from.
        held = np.concatenate([self._held_acceleration[None, :], estimate])
        made = np.concatenate([self._estimated_at[None, :],
                               np.broadcast_to(sample_arrival[:, None], (K, n))])
        last = np.maximum.accumulate(np.where(np.isfinite(held), np.arange(K + 1)[:, None], 0),
                                     axis=0)
        joints = np.arange(n)
        alpha = held[last, joints][1:]
        estimated_at = made[last, joints][1:]
        self._held_acceleration = alpha[-1].copy()
        self._estimated_at = estimated_at[-1].copy()
        return alpha, estimated_at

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
        if holds >= needed:
            self.advice = None
            return
        interval = interval_ns * 1e-9
        # The shortest window that holds `needed` samples with half an interval to spare for
        # jitter: a longer one only adds bias (the fit is evaluated at the newest sample).
        self.advice = WindowAdvice(1.0 / interval, holds, needed,
                                   round_up((needed - 0.5) * interval))
