"""
Frozen values: a source that republishes its last values with fresh stamps.

Values bit-identical on every joint for ``frozen_timeout`` while stamps advance are not used
(``frozen`` in ``doc/input-rules.md``): a dead driver behind a republishing
joint_state_publisher then shows STALE instead of healthy.
"""

import numpy as np


class FrozenDetector:
    """
    For how long the values of a stream of admitted joint states have been frozen.

    Parameters
    ----------
    frozen_ns : int
        ``frozen_timeout`` [ns]; 0 disables the detection.

    """

    def __init__(self, frozen_ns):
        self._frozen_ns = frozen_ns
        # The previous admitted message's values and when they last changed.
        self._previous = None                    # (present, position, velocity, effort)
        self._unchanged_since = 0                # (the first message sets it: it changed)

    def durations(self, stamps, present, position, velocity, effort):
        """Return, per admitted message, NaN or for how long [s] its values have been frozen."""
        k = stamps.size
        if self._frozen_ns <= 0:
            return np.full(k, np.nan)
        # The very first message has nothing before it (its own values stand in; it is not
        # unchanged, below).
        previous = self._previous or tuple(v[:1] for v in (present, position, velocity, effort))
        # Each message against the one before it (the first against the previous block's last).
        earlier = (previous if k == 1 else
                   tuple(np.concatenate([p, v[:-1]]) for p, v in zip(
                       previous, (present, position, velocity, effort))))
        equal = ((position.view(np.int64) == earlier[1].view(np.int64))        # bit patterns
                 & (velocity.view(np.int64) == earlier[2].view(np.int64))
                 & (effort.view(np.int64) == earlier[3].view(np.int64)))
        unchanged = (equal | ~present).all(axis=1) & (present <= earlier[0]).all(axis=1)
        # NaN is no value: positions that are NaN (rejected) are never frozen.
        unchanged &= (np.isfinite(position) | ~present).all(axis=1)
        if self._previous is None:
            unchanged[0] = False
        # When the values last changed: the stamp of the newest message at or before each that
        # changed (by position in the stream: stamps may jump back at a restart).
        changed = np.maximum.accumulate(np.where(~unchanged, np.arange(k), -1))
        since = np.where(changed >= 0, stamps[np.maximum(changed, 0)], self._unchanged_since)
        self._previous = (present[-1:], position[-1:], velocity[-1:], effort[-1:])
        self._unchanged_since = int(since[-1])
        frozen = unchanged & (stamps - since >= self._frozen_ns)
        return np.where(frozen, (stamps - since) * 1e-9, np.nan)
