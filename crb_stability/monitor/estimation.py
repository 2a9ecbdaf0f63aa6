"""
Derivative estimation from irregularly stamped, noisy samples, vectorised over joints and times.

A local polynomial fit is Savitzky-Golay filtering generalised to irregular sample times: over
the samples of the last ``window`` seconds it fits, per signal, a polynomial of degree
``polyorder`` by least squares on the real stamps (so jitter and dropped messages cost nothing
but the missing samples), and evaluates a derivative of the fit at the newest stamp (no lag).
Missing or non-finite samples of a signal weigh zero in that signal's fit only.

Stamps are integer nanoseconds: a float second near 1.8e9 resolves only 0.24 us, an int64 ns
resolves 1 ns, so the relative times of a window are exact. The least-squares weights are a
function of those relative times alone; they are cached under them, so a periodic stream solves
its normal equations once, and a cached result is exactly the one a fresh solve gives.

:class:`SampleHistory` keeps the samples of the current segment (a stamp gap, or a jump back,
longer than ``max_gap`` starts a new one: nothing is differentiated across it) and evaluates fits
at any of its samples, one at a time (the live node) or a whole block at once (the offline
analyser): the same function in both cases. No rclpy import here.
"""

import math

import numpy as np


def last_finite_rows(values):
    """
    Return, per entry of ``values`` (m, n), the row of its column's last finite value up to it.

    0 where the column has none yet (its row 0 is then not finite either). Indexing
    ``values[rows, arange(n)]`` with it fills each column forward from its last finite value:
    a held estimate, a held position.
    """
    return np.maximum.accumulate(np.where(np.isfinite(values), np.arange(len(values))[:, None],
                                          0))


def is_repeat_or_reorder(previous_ns, stamp_ns, max_gap_ns):
    """
    Return True if ``stamp_ns`` is not after ``previous_ns`` but at most ``max_gap_ns`` before.

    Such a sample is a repeat or a reordered message: dropped. A jump of more than
    ``max_gap_ns`` either way is a restart instead (``previous_ns`` None: the first sample).
    """
    return previous_ns is not None and -max_gap_ns <= stamp_ns - previous_ns <= 0


def accept_stamps(stamps_ns, previous_ns, max_gap_ns):
    """
    Apply the stamp rule to a block of stamps in arrival order.

    Parameters
    ----------
    stamps_ns : ndarray, shape (k,), int64
        Stamps [ns].
    previous_ns : int or None
        Newest stamp accepted before the block.
    max_gap_ns : int
        A difference beyond this [ns], either way, is a restart.

    Returns
    -------
    accepted : ndarray, shape (k,), bool
        False for a repeat or reorder (see :func:`is_repeat_or_reorder`).
    restart : ndarray, shape (k,), bool
        An accepted stamp more than ``max_gap_ns`` away from the previous accepted one.
    newest : int or None
        Newest stamp accepted after the block.

    """
    k = stamps_ns.size
    if k == 0:
        return np.zeros(0, dtype=bool), np.zeros(0, dtype=bool), previous_ns
    before = np.empty(k, dtype=np.int64)
    before[1:] = stamps_ns[:-1]
    before[0] = stamps_ns[0] - 1 if previous_ns is None else previous_ns
    step = stamps_ns - before
    if np.all(step > 0):            # the usual case: every stamp after the one before
        restart = step > max_gap_ns
        if previous_ns is None:
            restart[0] = False
        return np.ones(k, dtype=bool), restart, int(stamps_ns[-1])
    accepted = np.zeros(k, dtype=bool)
    restart = np.zeros(k, dtype=bool)
    newest = previous_ns
    for i, stamp in enumerate(stamps_ns.tolist()):
        if is_repeat_or_reorder(newest, stamp, max_gap_ns):
            continue
        accepted[i] = True
        restart[i] = newest is not None and abs(stamp - newest) > max_gap_ns
        newest = stamp
    return accepted, restart, newest


#: A derivative is true where its gain is within this fraction of 1 ...
TRUE_GAIN = 0.05
#: ... and its phase within this many degrees of the exact derivative's.
TRUE_PHASE_DEG = 10.0


_TRUE_BANDS = {}     # (polyorder, derivative_order) -> f x window up to which a fit is true


def true_up_to_hz(window_s, polyorder, derivative_order):
    """
    Return the frequency [Hz] up to which a fit's derivative at its newest sample is true.

    True: the gain within :data:`TRUE_GAIN` of 1 and the phase within :data:`TRUE_PHASE_DEG`
    of the exact derivative's, at every frequency from 0 up to the one returned. The response
    of :class:`LocalPolynomial` on uniform stamps is a function of f x ``window_s`` alone; it is
    computed here on 256 samples a window (the limit of fine sampling: a coarser one, down to
    6 samples a window, moves the limit by at most +8 %, never down). Searched in steps of
    0.001 / ``window_s`` up to 1.5 / ``window_s`` (``polyorder`` 1-5 are true to
    0.055-0.63 / ``window_s``).

    Parameters
    ----------
    window_s : float
        ``estimation_window`` [s].
    polyorder, derivative_order : int
        As :class:`LocalPolynomial` (the monitor: 1 of the velocity fit, 2 of the position fit
        one degree higher).

    """
    key = (polyorder, derivative_order)
    if key not in _TRUE_BANDS:          # a function of f x window: computed once per fit
        relative = np.linspace(-1.0, 0.0, 256)                  # stamps / window_s
        basis = relative[:, None] ** np.arange(polyorder + 1)
        weights = np.linalg.pinv(basis)[derivative_order] * math.factorial(derivative_order)
        frequency_times_window = np.arange(1, 1501) * 1e-3
        w = 2 * np.pi * frequency_times_window
        gain = (np.exp(1j * np.outer(w, relative)) @ weights) / (1j * w) ** derivative_order
        false = ((np.abs(np.abs(gain) - 1.0) > TRUE_GAIN)
                 | (np.abs(np.angle(gain, deg=True)) > TRUE_PHASE_DEG))
        _TRUE_BANDS[key] = float(frequency_times_window[np.argmax(false) - 1])
    return _TRUE_BANDS[key] / window_s


class LocalPolynomial:
    """
    A derivative of local least-squares polynomial fits, evaluated at each window's newest sample.

    Parameters
    ----------
    window_ns : int
        Window length [ns]; used to scale time (conditioning) and in the derivative's units.
    polyorder : int
        Degree of the polynomial.
    derivative_order : int
        0 for the smoothed value, 1 for the first derivative [unit/s], 2 for the second
        [unit/s^2].
    cache_size : int
        Weight vectors kept (one per distinct pattern of relative stamps).

    """

    def __init__(self, window_ns, polyorder, derivative_order, cache_size=64):
        if not (window_ns > 0 and polyorder >= derivative_order and polyorder >= 1):
            raise ValueError('need window_ns > 0 and polyorder >= max(1, derivative_order)')
        self.window_ns = int(window_ns)
        self.polyorder = int(polyorder)
        self.derivative_order = int(derivative_order)
        #: fewest valid samples a fit needs (:meth:`samples_needed`)
        self.min_samples = self.samples_needed(self.polyorder)
        self._factor = (math.factorial(self.derivative_order)
                        / (self.window_ns * 1e-9) ** self.derivative_order)
        self._cache = {}
        self._cache_size = cache_size

    @staticmethod
    def samples_needed(polyorder):
        """
        Return the fewest valid samples a fit of degree ``polyorder`` needs.

        One more than its coefficients: noise is averaged.
        """
        return polyorder + 2

    def _basis(self, relative_ns):
        """Return the Vandermonde basis (..., m, p + 1) of relative stamps (..., m) [ns]."""
        s = relative_ns / self.window_ns
        return s[..., None] ** np.arange(self.polyorder + 1)

    def _shared_weights(self, relative_ns):
        """Return weights (K, m) for windows whose every sample is valid."""
        count = relative_ns.shape[0]
        if count <= 64:
            # Few windows: tell their patterns apart by their bytes (np.unique costs more).
            first = {}
            inverse = np.array([first.setdefault(row.tobytes(), i)
                                for i, row in enumerate(relative_ns)], dtype=np.intp)
            chosen = np.array(sorted(set(inverse.tolist())), dtype=np.intp)
            unique = relative_ns[chosen]
            inverse = np.searchsorted(chosen, inverse)
        else:
            unique, inverse = np.unique(relative_ns, axis=0, return_inverse=True)
            inverse = inverse.reshape(-1)
        keys = [row.tobytes() for row in unique]
        weights = np.empty(unique.shape)
        missing = []
        for i, key in enumerate(keys):
            cached = self._cache.get(key)
            if cached is None:
                missing.append(i)
            else:
                weights[i] = cached
        if missing:
            basis = self._basis(unique[missing])                        # (u, m, p + 1)
            transposed = np.swapaxes(basis, 1, 2)
            solved = np.linalg.solve(transposed @ basis, transposed)    # (u, p + 1, m)
            weights[missing] = solved[:, self.derivative_order, :] * self._factor
            if len(missing) <= self._cache_size:
                if len(self._cache) + len(missing) > self._cache_size:
                    self._cache.clear()
                for i in missing:
                    self._cache[keys[i]] = weights[i].copy()
        return weights[inverse]

    def _per_signal(self, relative_ns, values):
        """Return estimates (K, n) for windows (K, m) with missing samples (NaN in values)."""
        valid = np.isfinite(values)                                         # (K, m, n)
        y = np.where(valid, values, 0.0)
        weight = valid.astype(float)
        basis = self._basis(relative_ns)                                    # (K, m, p + 1)
        gram = np.einsum('kmn,kmp,kmq->knpq', weight, basis, basis)
        rhs = np.einsum('kmn,kmp->knp', weight * y, basis)
        enough = valid.sum(axis=1) >= self.min_samples                      # (K, n)
        gram[~enough] = np.eye(self.polyorder + 1)
        coefficients = np.linalg.solve(gram, rhs[..., None])[..., 0]
        return np.where(enough, coefficients[..., self.derivative_order] * self._factor, np.nan)

    def evaluate(self, stamps_ns, values, starts, ends):
        """
        Evaluate fits over the windows ``[starts[k], ends[k]]`` (inclusive) at ``ends[k]``.

        Parameters
        ----------
        stamps_ns : ndarray, shape (M,), int64
            Stamps [ns], increasing within every window.
        values : ndarray, shape (M, n)
            Samples; NaN marks a missing one.
        starts, ends : ndarray, shape (K,), int
            First and last sample of each window.

        Returns
        -------
        ndarray, shape (K, n)
            The derivative at each window's last stamp; NaN for a signal with fewer than
            ``min_samples`` valid samples in its window.

        """
        starts = np.asarray(starts, dtype=np.intp)
        ends = np.asarray(ends, dtype=np.intp)
        out = np.full((ends.size, values.shape[1]), np.nan)
        lengths = ends - starts + 1
        for length in np.unique(lengths):
            if length < self.min_samples:
                continue
            rows = np.flatnonzero(lengths == length)
            index = starts[rows, None] + np.arange(length)                  # (K, m)
            relative = stamps_ns[index] - stamps_ns[ends[rows]][:, None]
            window = values[index]                                          # (K, m, n)
            complete = np.isfinite(window).all(axis=(1, 2))
            if complete.any():
                weights = self._shared_weights(relative[complete])
                out[rows[complete]] = (weights[:, :, None] * window[complete]).sum(axis=1)
            if not complete.all():
                out[rows[~complete]] = self._per_signal(relative[~complete], window[~complete])
        return out


class SampleHistory:
    """
    Samples of n signals at common stamps: the current segment's newest ``capacity`` samples.

    Parameters
    ----------
    n_signals : int
        Number of signals n (joints).
    fields : sequence of str
        Names of the sampled quantities (e.g. ``('velocity', 'position')``), each (m, n).
    window_ns : int
        Fit window [ns]: samples older than this before a window's last one are left out.
    capacity : int
        Samples a window holds at most; above ``capacity / window`` Hz it holds fewer.

    Notes
    -----
    After :meth:`append` the arrays hold the kept samples followed by the new block, and fits
    can be evaluated at any new sample (:meth:`windows`); the next append drops what no later
    window can reach.

    """

    def __init__(self, n_signals, fields, window_ns, capacity=256):
        self.n_signals = n_signals
        self.window_ns = int(window_ns)
        self.capacity = int(capacity)
        self.stamps_ns = np.zeros(0, dtype=np.int64)
        self.values = {name: np.zeros((0, n_signals)) for name in fields}
        self.segment_start = np.zeros(0, dtype=np.intp)   # per sample: its segment's first
        self.first_new = 0
        #: restarts (gaps or jumps of stamps) so far
        self.restarts = 0

    def __len__(self):
        """Return the number of samples held (kept and new)."""
        return self.stamps_ns.size

    def append(self, stamps_ns, values, restart):
        """
        Add a block of samples.

        Parameters
        ----------
        stamps_ns : ndarray, shape (k,), int64
            Stamps [ns], increasing within each segment.
        values : mapping
            Field name -> ndarray (k, n); NaN marks a missing sample.
        restart : ndarray, shape (k,), bool
            The sample starts a new segment.

        """
        # Keep the newest `capacity` samples of the last segment: all a later window can use.
        if self.stamps_ns.size:
            keep = max(int(self.segment_start[-1]), self.stamps_ns.size - self.capacity + 1)
        else:
            keep = 0
        kept = self.stamps_ns.size - keep
        k = stamps_ns.size
        starts = np.zeros(k, dtype=np.intp)
        first = np.flatnonzero(restart)
        if first.size:
            marks = np.zeros(k, dtype=np.intp)
            marks[first] = first + kept
            starts = np.maximum.accumulate(marks)
        self.restarts += int(first.size)
        self.stamps_ns = np.concatenate([self.stamps_ns[keep:], stamps_ns])
        self.values = {name: np.concatenate([v[keep:], values[name]])
                       for name, v in self.values.items()}
        self.segment_start = np.concatenate([np.maximum(self.segment_start[keep:] - keep, 0),
                                             starts])
        self.first_new = kept

    def windows(self, ends):
        """
        Return the first sample of the window that ends at each sample of ``ends``.

        A window holds the samples of its end's segment no older than ``window_ns`` before the
        end, at most ``capacity`` of them.
        """
        ends = np.asarray(ends, dtype=np.intp)
        starts = np.maximum(self.segment_start[ends], ends - self.capacity + 1)
        for segment in np.unique(self.segment_start[ends]):
            rows = self.segment_start[ends] == segment
            stamps = self.stamps_ns[segment:]
            # Stamps increase within a segment, so the segment's stamps up to the last end are
            # sorted; a later segment after them does not change where earlier stamps fall.
            last = int(ends[rows].max()) + 1 - segment
            by_time = np.searchsorted(stamps[:last], self.stamps_ns[ends[rows]] - self.window_ns,
                                      side='left') + segment
            starts[rows] = np.maximum(starts[rows], by_time)
        return starts

    def cut_short(self, starts, ends, min_span_ns):
        """
        Return, per window, whether its segment began less than ``min_span_ns`` before its end.

        ``starts``, ``ends``: index arrays (K,), as :meth:`windows` takes and gives them. Such a
        window (after a start or a restart) spans less than a full one, and a derivative
        fitted over it is noisier; a window cut by ``capacity`` or by ``window_ns`` is not cut
        short.
        """
        return ((starts == self.segment_start[ends]) & (ends - starts + 1 < self.capacity)
                & (self.stamps_ns[ends] - self.stamps_ns[starts] < min_span_ns))

    def count_in_window(self, end):
        """Return the number of samples in the window that ends at sample ``end``."""
        return int(end - self.windows([end])[0] + 1)


class SlidingPolynomialFit:
    """
    A stream of n signals and a derivative of the local fit at its newest sample.

    The one-signal-set convenience over :class:`SampleHistory` and :class:`LocalPolynomial`
    (the monitor uses those directly, for velocities and positions at once).

    Parameters
    ----------
    n_signals : int
        Number of signals n (joints).
    window : float
        Fit window [s].
    polyorder : int
        Degree of the local polynomial (2: constant acceleration within the window).
    max_gap : float
        A stamp more than this [s] after the previous one, or more than this before it,
        restarts the fit.
    capacity : int
        Samples kept at most.

    """

    def __init__(self, n_signals, window, polyorder=2, max_gap=0.5, capacity=256):
        if not window > 0 or not max_gap > 0 or polyorder < 1 or capacity < polyorder + 2:
            raise ValueError('need window > 0, max_gap > 0, polyorder >= 1, capacity >= '
                             'polyorder + 2')
        self.window_ns = round(window * 1e9)
        self.max_gap_ns = round(max_gap * 1e9)
        self.polyorder = int(polyorder)
        self.history = SampleHistory(n_signals, ('value',), self.window_ns, capacity)
        self._fits = {}
        self._newest = None

    @property
    def restarts(self):
        """Return the number of restarts caused by gaps or stamps jumping back."""
        return self.history.restarts

    def push(self, stamp_ns, values):
        """
        Add one sample at ``stamp_ns`` [ns] (int); NaN marks a signal missing from it.

        Returns False (sample ignored) for a repeated or reordered stamp.
        """
        accepted, restart, self._newest = accept_stamps(
            np.array([stamp_ns], dtype=np.int64), self._newest, self.max_gap_ns)
        if not accepted[0]:
            return False
        self.history.append(np.array([stamp_ns], dtype=np.int64),
                            {'value': np.asarray(values, dtype=float)[None, :]}, restart)
        return True

    def estimate(self, derivative_order=1):
        """
        Return the fit's derivative at the newest stamp, shape (n,) [unit/s^k].

        NaN for a signal with fewer than ``polyorder + 2`` valid samples in the window.
        """
        fit = self._fits.get(derivative_order)
        if fit is None:
            fit = self._fits[derivative_order] = LocalPolynomial(
                self.window_ns, self.polyorder, derivative_order)
        history = self.history
        if not len(history):
            return np.full(history.n_signals, np.nan)
        end = len(history) - 1
        return fit.evaluate(history.stamps_ns, history.values['value'],
                            history.windows([end]), [end])[0]
