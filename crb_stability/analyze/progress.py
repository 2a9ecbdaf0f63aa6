"""Progress of a long analysis on a terminal: messages done, share, rate."""

import math
import sys
import time


class Progress:
    """Messages done / total and the rate, redrawn on a terminal; silent otherwise."""

    def __init__(self, total, stream=None):
        self.total = total
        # sys.stderr looked up per call: a default bound at import outlives a replaced stderr.
        self.stream = sys.stderr if stream is None else stream
        self.enabled = self.stream.isatty()
        self.start = time.monotonic()
        self.shown = -math.inf          # the first update is always shown

    def update(self, done, final=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not final and now - self.shown < 0.2:
            return
        self.shown = now
        rate = done / max(now - self.start, 1e-9)
        share = 100.0 * done / max(self.total, 1)
        self.stream.write(f'\r{done}/{self.total} messages ({share:.0f} %), {rate:,.0f} '
                          'messages/s' + ('\n' if final else ''))
        self.stream.flush()
