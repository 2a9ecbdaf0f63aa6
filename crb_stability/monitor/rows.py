"""Joint states between admission and use: rows in arrival order, scattered to the joints."""

from typing import NamedTuple

import numpy as np


class Layout(NamedTuple):
    """Where the joints of a message's name list go."""

    columns: np.ndarray   # message positions of configured joints
    joints: np.ndarray    # their joint indices
    unknown: bool         # the message names joints that are not configured
    identity: bool        # the message names exactly the configured joints, in order


class JointStateRows(NamedTuple):
    """Joint states in arrival order, scattered to the configured joints (NaN: absent)."""

    stamp: np.ndarray       # (k,) int64
    arrival: np.ndarray     # (k,) int64
    position: np.ndarray    # (k, n)
    velocity: np.ndarray    # (k, n)
    effort: np.ndarray      # (k, n)
    present: np.ndarray     # (k, n) bool: the joint is in the message
    kinematic: np.ndarray   # (k, n) bool: present with finite values
    restart: np.ndarray     # (k,) bool: starts a new estimation segment
    frozen_for: np.ndarray  # (k,) float [s]: NaN, or how long the values are frozen

    def take(self, index):
        """Return the rows at ``index`` (an index array or a slice)."""
        return JointStateRows(*(field[index] for field in self))

    @staticmethod
    def concat(parts):
        """Return the rows of ``parts`` one after the other."""
        return JointStateRows(*(np.concatenate(fields) for fields in zip(*parts)))


#: No joint state pending: only its size is ever read (the first block replaces it whole).
NO_ROWS = JointStateRows(*(np.zeros(0),) * len(JointStateRows._fields))
