"""
Derivative estimation from irregularly stamped, noisy samples, vectorised over joints.

:class:`SlidingPolynomialFit` is Savitzky-Golay filtering generalised to irregular sample times:
over the samples of the last ``window`` seconds it fits, per joint, a polynomial of degree
``polyorder`` by least squares, using the real stamps (so jitter and dropped messages cost
nothing but the missing samples), and evaluates the fit and its derivative at the newest stamp
(no lag). Missing or non-finite samples of a joint weigh zero in that joint's fit only. A gap
longer than ``max_gap`` (or a stamp that jumps back further than that: a publisher restart)
restarts the estimate instead of differentiating across the gap. No rclpy import here.
"""

import math

import numpy as np


def repeats_or_reorders(previous, stamp, max_gap):
    """
    Return True if ``stamp`` [s] is not after ``previous`` but at most ``max_gap`` before it.

    Such a sample is a repeat or a reordered message: dropped. A jump of more than
    ``max_gap`` either way is a restart instead (``previous`` None: the first sample).
    """
    return previous is not None and -max_gap <= stamp - previous <= 0.0


class SlidingPolynomialFit:
    """
    Sliding-window least-squares polynomial fit of n signals sampled at common, irregular times.

    Parameters
    ----------
    n_signals : int
        Number of signals n (joints).
    window : float
        Fit window [s]: samples older than ``window`` before the newest are ignored.
    polyorder : int
        Degree of the local polynomial (2: constant acceleration within the window).
    max_gap : float
        A stamp more than this [s] after the previous one, or more than this before it,
        restarts the fit.
    capacity : int
        Samples kept at most; above ``capacity / window`` Hz the window holds fewer samples.

    """

    def __init__(self, n_signals, window, polyorder=2, max_gap=0.5, capacity=256):
        if not window > 0 or not max_gap > 0 or polyorder < 1 or capacity < polyorder + 2:
            raise ValueError('need window > 0, max_gap > 0, polyorder >= 1, capacity >= '
                             'polyorder + 2')
        self.n_signals = n_signals
        self.window = float(window)
        self.polyorder = int(polyorder)
        self.max_gap = float(max_gap)
        self.min_samples = self.polyorder + 2
        self._times = np.full(capacity, -np.inf)
        self._values = np.full((capacity, n_signals), np.nan)
        self._next = 0
        self._newest = None
        self._weights_cache = {}
        #: number of restarts caused by gaps or stamps jumping back
        self.restarts = 0

    def reset(self):
        """Forget all samples."""
        self._times[:] = -np.inf
        self._values[:] = np.nan
        self._newest = None

    def push(self, time, values):
        """
        Add one sample.

        Parameters
        ----------
        time : float
            Stamp [s].
        values : array_like, shape (n,)
            Values; NaN marks a signal missing from this sample.

        Returns
        -------
        bool
            False (sample ignored) if ``time`` is not after the newest stamp but within
            ``max_gap`` before it: a repeated or reordered stamp.

        """
        if repeats_or_reorders(self._newest, time, self.max_gap):
            return False
        if self._newest is not None and abs(time - self._newest) > self.max_gap:
            self.reset()
            self.restarts += 1
        self._times[self._next] = time
        self._values[self._next] = values
        self._next = (self._next + 1) % self._times.size
        self._newest = time
        return True

    def estimate(self, derivative_order=1):
        """
        Evaluate the fit at the newest stamp.

        Parameters
        ----------
        derivative_order : int
            0 for the smoothed value, 1 for the first derivative [unit/s], ...

        Returns
        -------
        ndarray, shape (n,)
            The estimate; NaN for a signal with fewer than ``polyorder + 2`` valid samples in
            the window.

        """
        if self._newest is None:
            return np.full(self.n_signals, np.nan)
        relative = self._times - self._newest
        in_window = relative >= -self.window
        # Time in units of the window keeps the normal equations well conditioned.
        s = relative[in_window] / self.window
        y = self._values[in_window]
        k = derivative_order
        factor = math.factorial(k) / self.window ** k
        weight = np.isfinite(y)
        if weight.all():
            # Every signal has every sample: one weight vector serves them all, and a periodic
            # stream repeats its sample pattern, so the least-squares weights are cached.
            if s.size < self.min_samples:
                return np.full(self.n_signals, np.nan)
            # Keyed on the sample times to the microsecond: a float stamp near 1.8e9 s resolves
            # only 0.24 us, so finer keys would never repeat.
            key = (k, np.rint(relative[in_window] * 1e6).astype(np.int64).tobytes())
            weights = self._weights_cache.get(key)
            if weights is None:
                basis = np.vander(s, self.polyorder + 1, increasing=True)          # (m, p + 1)
                weights = np.linalg.solve(basis.T @ basis, basis.T)[k] * factor  # (m,)
                if len(self._weights_cache) >= 16:
                    self._weights_cache.clear()
                self._weights_cache[key] = weights
            return weights @ y
        y = np.where(weight, y, 0.0)
        basis = np.vander(s, self.polyorder + 1, increasing=True)
        order = self.polyorder + 1
        # Per-signal normal equations, as matrix products (weights differ per signal).
        products = (basis[:, :, None] * basis[:, None, :]).reshape(s.size, order * order)
        gram = (products.T @ weight).T.reshape(self.n_signals, order, order)
        rhs = (basis.T @ y).T                                               # (n, p + 1)
        enough = weight.sum(axis=0) >= self.min_samples
        gram[~enough] = np.eye(order)
        coefficients = np.linalg.solve(gram, rhs[:, :, None])[:, :, 0]
        return np.where(enough, coefficients[:, k] * factor, np.nan)
