"""
Time-stamped rows kept for a while: appended at the end, forgotten at the front, amortised.

Both ends move in O(1) per row on average (the storage doubles when full, and only then is it
copied), where concatenating onto an array each block costs the whole history every time: at
1 kHz with a 10 s window that was most of the vibration monitor's cost per joint state.
"""

import numpy as np


#: The least storage [rows]: a few kB a joint, so that short blocks do not copy at first.
MIN_CAPACITY = 256


class TimedRows:
    """
    Rows of ``n`` values, each with an int64 time [ns], in the order appended.

    ``times`` and ``values`` are views of the rows kept. A view taken earlier stays valid
    (rows are never moved in place: a full storage is replaced by a new one).
    """

    def __init__(self, n):
        self.n = n
        self._empty()

    def _empty(self):
        self._times = np.zeros(0, dtype=np.int64)
        self._values = np.zeros((0, self.n))
        self._start = self._end = 0

    @property
    def times(self):
        """Return the times of the rows kept (m,) [ns]."""
        return self._times[self._start:self._end]

    @property
    def values(self):
        """Return the rows kept (m, n)."""
        return self._values[self._start:self._end]

    def __len__(self):
        return self._end - self._start

    def append(self, times, values):
        """Add rows: ``times`` (k,) [ns], ``values`` (k, n)."""
        k = times.size
        if self._end + k > self._times.size:
            kept = self._end - self._start
            capacity = max(2 * (kept + k), MIN_CAPACITY)
            grown_times = np.zeros(capacity, dtype=np.int64)
            grown_values = np.zeros((capacity, self.n))
            grown_times[:kept] = self._times[self._start:self._end]
            grown_values[:kept] = self._values[self._start:self._end]
            self._times, self._values = grown_times, grown_values
            self._start, self._end = 0, kept
        self._times[self._end:self._end + k] = times
        self._values[self._end:self._end + k] = values
        self._end += k

    def forget_before(self, time_ns):
        """Forget the rows older than ``time_ns`` (times must be sorted)."""
        self._start += int(np.searchsorted(self.times, time_ns))

    def replace(self, times, values):
        """Keep exactly these rows instead (a re-sorted history), in a new storage."""
        self._empty()
        self.append(times, values)
