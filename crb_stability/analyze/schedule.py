"""When monitor_node would publish, replayed on a recording's time."""

import numpy as np

from ..errors import AnalysisError

#: The most instants one stretch of a recording may be assessed at (80 MB of stamps): past it
#: the recording's clock jumps by years (a topic from a machine whose clock was never set).
MAX_TICKS = 10_000_000


class Schedule:
    """
    When monitor_node would publish: every 1/``stability_rate_hz`` (none at 0) and its watchdog.

    The watchdog runs every ``watch_ns`` and publishes when nothing was published for that long.
    Timers start with the recording (the live node's phase is not recorded).
    """

    def __init__(self, origin_ns, rate_hz, watch_ns):
        self.origin = origin_ns
        self.period = round(1e9 / rate_hz) if rate_hz > 0 else None
        self.watch = watch_ns
        self.last_always = None            # last publication that always happens

    def ticks(self, after, upto):
        """Return (instants in (after, upto], is-watchdog flags), in time order."""
        parts, flags = [], []
        for period, watchdog in ((self.period, False), (self.watch, True)):
            if period is None:
                continue
            first = max((after - self.origin) // period + 1, 1)      # a timer's first tick
            last = (upto - self.origin) // period
            if last - first >= MAX_TICKS:
                raise AnalysisError(
                    f'the recording would be assessed {last - first + 1} times between '
                    f'{after * 1e-9:.3f} s and {upto * 1e-9:.3f} s of its receive clock, '
                    f'{(upto - after) * 1e-9 / 86400:.1f} days: are some of its topics '
                    'stamped by a clock that was never set? Give the recording without them')
            if last >= first:
                times = self.origin + np.arange(first, last + 1, dtype=np.int64) * period
                parts.append(times)
                flags.append(np.full(times.size, watchdog))
        if not parts:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
        if len(parts) == 2:          # a watchdog tick at a rate tick finds it just published
            keep = ~np.isin(parts[1], parts[0])
            parts[1], flags[1] = parts[1][keep], flags[1][keep]
        times, flags = np.concatenate(parts), np.concatenate(flags)
        order = np.argsort(times)            # no ties: each timer's ticks are distinct
        return times[order], flags[order]

    def keep(self, assessments, watchdog_at):
        """
        Return which assessments monitor_node publishes.

        Per joint state and rate ticks always; a watchdog tick when nothing was published for
        ``watch_ns`` before it (consecutive watchdog ticks are ``watch_ns`` apart, so in a gap
        every one after the first that qualifies does too).
        """
        requested = assessments.requested
        is_watchdog = np.zeros(len(assessments), dtype=bool)
        if watchdog_at.size:
            is_watchdog[requested] = np.isin(assessments.now_ns[requested], watchdog_at)
        always = ~is_watchdog
        previous = np.where(always, assessments.now_ns, np.iinfo(np.int64).min)
        previous = np.maximum.accumulate(previous)
        start = self.last_always if self.last_always is not None else np.iinfo(np.int64).min
        previous = np.maximum(previous, start)
        keep = always | (assessments.now_ns - previous >= self.watch)
        if always.any():
            self.last_always = int(assessments.now_ns[always][-1])
        return keep
