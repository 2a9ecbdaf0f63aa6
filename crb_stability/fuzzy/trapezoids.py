"""Trapezoidal membership functions evaluated many at once, the inference's inner loop."""

import numpy as np


class Trapezoids:
    """
    k trapezoidal membership functions with precomputed edge lines.

    Called on x of shape (k, M) or (1, M), returns the memberships, shape (k, M): terms on the
    first axis, samples on the last, so every operation runs along a long contiguous axis.
    ``[a, b, c, d]`` with ``a == b`` (``c == d``) is a vertical left (right) edge: membership 1
    from ``b`` on (up to ``c``), as scikit-fuzzy's trimf/trapmf. ``domain`` (k, 2) is the range
    the inputs are known to lie in (the universe, after clipping): a vertical edge at the end of
    its domain then needs no support mask.
    """

    def __init__(self, trapezoids, domain):
        a, b, c, d = np.asarray(trapezoids, dtype=float).T
        rising, falling = b > a, d > c
        # Edge lines: rising x * rise + rise_offset, falling x * fall + fall_offset; a vertical
        # edge is the constant 1, cut off by the support mask [a, d].
        rise = np.where(rising, 1.0 / np.where(rising, b - a, 1.0), 0.0)
        fall = np.where(falling, -1.0 / np.where(falling, d - c, 1.0), 0.0)
        column = (lambda v: np.asarray(v, dtype=float)[:, None])
        self.a, self.d = column(a), column(d)
        self.rise, self.rise_offset = column(rise), column(np.where(rising, -a * rise, 1.0))
        self.fall, self.fall_offset = column(fall), column(np.where(falling, -d * fall, 1.0))
        lower, upper = np.asarray(domain, dtype=float).T
        self.needs_mask = bool(np.any((~rising & (a > lower)) | (~falling & (d < upper))))
        self._by_ndim = {}

    def __call__(self, x, out=None, work=None, clip=True):
        """
        Return the memberships at x (k, M), or at x of any shape for each term (k, *x.shape).

        ``out`` and ``work`` are optional arrays of the result's shape to compute in;
        ``clip=False`` leaves values below 0 and above 1 (the caller clips).
        """
        if x.ndim > 1 and x.shape[0] != self.rise.shape[0] and x.shape[0] != 1:
            rise, rise_offset, fall, fall_offset, a, d = self._shaped(x.ndim)
        else:
            rise, rise_offset, fall, fall_offset, a, d = (
                self.rise, self.rise_offset, self.fall, self.fall_offset, self.a, self.d)
        m = np.multiply(x, rise, out=out)
        m += rise_offset
        w = np.multiply(x, fall, out=work)
        w += fall_offset
        np.minimum(m, w, out=m)
        if clip:
            np.minimum(m, 1.0, out=m)
            np.maximum(m, 0.0, out=m)
        if self.needs_mask:
            m *= (x >= a) & (x <= d)
        return m

    def _shaped(self, ndim):
        """Return the coefficients shaped (k, 1, ..., 1) to broadcast over x of ``ndim``."""
        shaped = self._by_ndim.get(ndim)
        if shaped is None:
            shape = (self.rise.shape[0],) + (1,) * ndim
            shaped = self._by_ndim[ndim] = tuple(v.reshape(shape) for v in (
                self.rise, self.rise_offset, self.fall, self.fall_offset, self.a, self.d))
        return shaped
