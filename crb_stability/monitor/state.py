"""
What the monitor remembers of each joint between blocks, and within a block row by row.

:class:`PerJointState` is each joint's state as of the newest joint state used: when its last
valid sample arrived, its deflection angle, whether its values are frozen, and the newest
stamp. :class:`BlockState` gives the same state after any number of a block's rows at once, so
that a block assessed at many instants costs one vectorised pass.
"""

from typing import NamedTuple

import numpy as np

from .rows import JointStateRows
from ..params import NEVER


class PerJointState:
    """
    Each joint's state as of the newest joint state used; arrays of shape (n,).

    ``last_valid_arrival`` [ns] of its last valid sample (NEVER: none), ``deflection_angle``
    beta [rad] of that sample (NaN: none; the ``model`` source derives it per assessment),
    ``frozen_for`` [s] how long its values have been frozen (NaN: not frozen); and, for the
    whole message, ``newest_stamp`` and ``newest_arrival`` [ns] of the newest unfrozen joint
    state used (-1 and NEVER before the first).
    """

    def __init__(self, n):
        self.deflection_angle = np.full(n, np.nan)
        self.last_valid_arrival = np.full(n, NEVER)
        self.frozen_for = np.full(n, np.nan)
        self.newest_arrival = NEVER
        self.newest_stamp = -1

    def move_to(self, last_valid_arrival, deflection_angle, frozen_for, stamp, arrival):
        """Move to a state :meth:`BlockState.at` gave (one entry of its arrays)."""
        self.last_valid_arrival, self.deflection_angle, self.frozen_for = (
            last_valid_arrival, deflection_angle, frozen_for)
        self.newest_stamp, self.newest_arrival = int(stamp), int(arrival)


class BlockState(NamedTuple):
    """Per used row of a block: where each joint's newest valid data are (for assessments)."""

    rows: JointStateRows
    beta: np.ndarray            # (u, n) deflection angle, or None (model source)
    newest_graded: np.ndarray   # (u, n) newest row so far with a grading sample of the joint
    newest_present: np.ndarray  # (u, n) newest row so far naming the joint
    newest_normal: np.ndarray   # (u,) newest unfrozen row so far
    sample_of_row: np.ndarray   # (u,) history index of the newest sample as of each row
    first_new: int              # history index of the block's first sample (if it adds any)

    def at(self, counts, state):
        """
        Return the per-joint state after the first ``counts`` rows, per entry of ``counts``.

        ``(last valid arrival, deflection angle, frozen_for)`` (K, n) and the newest unfrozen
        row's ``(stamp, arrival)`` (K,); ``state`` (a :class:`PerJointState`) where no
        row applies.
        """
        before = counts - 1                     # -1: none of the block's rows yet
        rows = self.rows
        graded = np.where(before[:, None] >= 0, self.newest_graded[np.maximum(before, 0)], -1)
        present = np.where(before[:, None] >= 0, self.newest_present[np.maximum(before, 0)], -1)
        normal = np.where(before >= 0, self.newest_normal[np.maximum(before, 0)], -1)
        joints = np.arange(graded.shape[1])
        hit = graded >= 0
        pick = np.maximum(graded, 0)
        arrival = np.where(hit, rows.arrival[pick], state.last_valid_arrival)
        if self.beta is None:
            angle = np.broadcast_to(state.deflection_angle, graded.shape)
        else:
            angle = np.where(hit, self.beta[pick, joints], state.deflection_angle)
        frozen_for = np.where(present >= 0, rows.frozen_for[np.maximum(present, 0)],
                              state.frozen_for)
        seen = normal >= 0
        stamp = np.where(seen, rows.stamp[np.maximum(normal, 0)], state.newest_stamp)
        sample_arrival = np.where(seen, rows.arrival[np.maximum(normal, 0)],
                                  state.newest_arrival)
        return arrival, angle, frozen_for, stamp, sample_arrival

    def newest_sample(self, counts):
        """Return the history index of the newest sample after the first ``counts`` rows."""
        return np.where(counts > 0, self.sample_of_row[np.maximum(counts - 1, 0)],
                        self.first_new - 1)

    @classmethod
    def of(cls, rows, beta, graded, first_new):
        """
        Index a block of used rows: per row, where each joint's newest data are so far.

        ``beta`` (u, n) deflection angles or None (``model``), ``graded`` (u, n) whether a
        row's sample grades the joint, ``first_new`` the history index of the block's first
        sample.
        """
        u = rows.stamp.size
        normal = np.isnan(rows.frozen_for)
        index = np.arange(u)[:, None]
        newest_graded = np.maximum.accumulate(np.where(graded, index, -1), axis=0)
        newest_present = np.maximum.accumulate(np.where(rows.present, index, -1), axis=0)
        newest_normal = np.maximum.accumulate(np.where(normal, np.arange(u), -1))
        return cls(rows, beta, newest_graded, newest_present, newest_normal,
                   np.cumsum(normal) - 1 + first_new, first_new)


def assessment_instants(ready, normal, assess_each, assess_at):
    """
    Return where in a block of used rows the assessments fall, or None for none.

    ``ready`` (u,) [ns] when each row was used, ``normal`` (u,) whether it is unfrozen;
    assessments come after each unfrozen row (``assess_each``) and at the instants
    ``assess_at`` [ns]. Returns ``(counts, nows, requested)``: per assessment in time order the
    number of rows before it, the time it holds [ns], and whether it was requested.
    """
    each = np.flatnonzero(normal) + 1 if assess_each else None
    if assess_at.size:
        at_times = np.searchsorted(ready, assess_at, side='right')
        if each is not None and each.size:
            order = np.argsort(np.concatenate([each * 2, at_times * 2 + 1]), kind='stable')
            counts = np.concatenate([each, at_times])[order]
            nows = np.concatenate([ready[each - 1], assess_at])[order]
            requested = (np.arange(order.size) >= each.size)[order]
        else:
            counts, nows = at_times, assess_at
            requested = np.ones(at_times.size, dtype=bool)
    elif each is not None:
        counts, nows, requested = each, ready[each - 1], np.zeros(each.size, dtype=bool)
    else:
        return None
    return counts, nows, requested
