"""
The decimation pyramid: level 0's grid halved level by level, and each band's signal on it.

Level 0 is the uniform grid (:mod:`.grid`); level j + 1 is level j low-passed (a Butterworth
of :data:`~.settings.LOWPASS_ORDER`, state carried over) and every other sample kept. Each band
of the :class:`~.bands.BandPlan` is read from its level through its own high-pass (at half its
lowest frequency): what lies below the band, the arm's motion and gravity's sag, is out of
it. Streaming: blocks of level-0 points in, the same samples however the stream is cut. Every
filter starts at rest on the segment's first sample, so a constant signal gives no step.

Each band keeps its signal, and its level's (before the high-pass: what the fits read, with the
motion as a trend under the oscillation, so that the high-pass's own response to a ringdown's
onset does not bias them), for its running window, and per joint where it is valid from: a
hole (a gap bridged by the grid, or a joint's samples missing) longer than
:data:`~.settings.BRIDGE_FRACTION` of the band's shortest period starts that band's window
for those joints again after it; shorter holes are bridged.
"""

import numpy as np
import scipy.signal

from .history import TimedRows
from .settings import BRIDGE_FRACTION

#: History kept beyond a band's running window [s] (trimmed amortised).
KEEP_MARGIN_S = 1.0


def filter_block(sos, state, values):
    """Run second-order sections over a block (k, n), their state (s, 2, n) carried over."""
    for s, section in enumerate(sos):
        values, state[s] = scipy.signal.lfilter(section[:3], section[3:], values, axis=0,
                                                zi=state[s])
    return values


def at_rest(sos, first):
    """Return a filter's state at rest on ``first`` (n,): a constant input gives no step."""
    return scipy.signal.sosfilt_zi(sos)[:, :, None] * first[None, None, :]


class Pyramid:
    """
    Each band's signal, from level-0 grid points.

    Parameters
    ----------
    plan : crb_stability.vibration.bands.BandPlan
    first : ndarray, shape (n,)
        The segment's first level-0 values (every filter starts at rest on them).
    start_ns : int
        Its time [ns]: where every band is valid from.

    """

    def __init__(self, plan, first, start_ns):
        self.plan = plan
        first = np.asarray(first)
        self.n = n = first.size
        self._lowpass = [at_rest(plan.lowpass, first) for _ in range(plan.levels - 1)]
        self._phase = [0] * plan.levels                # samples of each level so far, mod 2
        self._highpass = [at_rest(band.highpass, first) for band in plan.bands]
        self.signals = [TimedRows(n) for _ in plan.bands]
        self.levels = [TimedRows(n) for _ in plan.bands]
        self._keep_ns = [int((band.run_s + KEEP_MARGIN_S) * 1e9) for band in plan.bands]
        #: per band (n,): where each joint's window may start [ns]
        self.valid_from = [np.full(n, int(start_ns)) for _ in plan.bands]

    def append(self, times_ns, values):
        """Add level-0 points ``times_ns`` (m,) [ns], ``values`` (m, n), in time order."""
        levels = [(times_ns, values)]
        for j in range(1, self.plan.levels):
            times, block = levels[-1]
            if not times.size:
                levels.append((times, block))
                continue
            filtered = filter_block(self.plan.lowpass, self._lowpass[j - 1], block)
            keep = slice(self._phase[j], None, 2)
            # The next block of this level starts on the sample after the last one read.
            self._phase[j] = (self._phase[j] + times.size) % 2
            levels.append((times[keep], filtered[keep]))
        for k, band in enumerate(self.plan.bands):
            times, block = levels[band.level]
            if times.size:
                self.signals[k].append(times, filter_block(band.highpass, self._highpass[k],
                                                           block))
                self.levels[k].append(times, block)
                for rows in (self.signals[k], self.levels[k]):
                    rows.forget_before(times[-1] - self._keep_ns[k])

    def hole(self, end_ns, duration_ns, joints):
        """
        Take a hole of ``duration_ns`` ending at ``end_ns`` in ``joints`` (n,) bool.

        Every band whose shortest period it exceeds :data:`~.settings.BRIDGE_FRACTION` of
        starts again after it for those joints.
        """
        for k, band in enumerate(self.plan.bands):
            if duration_ns * 1e-9 * band.high > BRIDGE_FRACTION:
                valid = self.valid_from[k]
                valid[joints] = np.maximum(valid[joints], int(end_ns))

    def valid_from_now_on(self, stamp_ns, joints):
        """``joints`` (n,) bool are valid in every band from ``stamp_ns`` on (and not before)."""
        for valid in self.valid_from:
            valid[joints] = stamp_ns

    def window(self, k, length_ns):
        """
        Return band ``k``'s last ``length_ns`` [ns].

        ``(times (m,), signal (m, n), level (m, n), starts (n,))``: the band's signal, its
        level's before the high-pass, and the index of each joint's first valid sample.
        """
        signal, level = self.signals[k], self.levels[k]
        times = signal.times
        if not times.size:
            return times, signal.values, level.values, np.zeros(self.n, dtype=np.intp)
        begin = int(np.searchsorted(times, times[-1] - length_ns))
        times = times[begin:]
        starts = np.searchsorted(times, self.valid_from[k])
        return times, signal.values[begin:], level.values[begin:], starts
