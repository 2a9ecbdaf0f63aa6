"""
Admission of joint states: the input rules a joint state must pass before it is used.

Layout and length rules (:mod:`~crb_stability.monitor.layouts`), the stamp rule (repeats and
reorders dropped, jumps restart the estimators:
:func:`~crb_stability.monitor.estimation.accept_stamps`), non-finite values, unknown names and
frozen values (:mod:`~crb_stability.monitor.frozen`), each counted under its reason; the rules
in words: ``doc/input-rules.md``.
"""

import numpy as np

from .estimation import accept_stamps
from .frozen import FrozenDetector
from .rows import JointStateRows


class JointStateAdmission:
    """
    The input rules of joint states, applied block by block in arrival order.

    Parameters
    ----------
    layouts : crb_stability.monitor.layouts.Layouts
        Where the configured joints are in a message.
    counts : crb_stability.monitor.rules.InputCounts
        Where messages are counted.
    max_gap_ns : int
        ``max_sample_gap`` [ns]: a stamp jump beyond it restarts, within it a repeat or
        reorder is dropped.
    frozen_ns : int
        ``frozen_timeout`` [ns] (0: no frozen detection).
    torque_sensor : bool
        The effort is the joint torque and must be valid too.

    """

    def __init__(self, layouts, counts, max_gap_ns, frozen_ns, torque_sensor):
        self._layouts, self._counts = layouts, counts
        self._max_gap_ns = max_gap_ns
        self._torque = torque_sensor
        self._frozen = FrozenDetector(frozen_ns)
        self._last_stamp = None                  # newest stamp accepted [ns]
        #: whether the newest admitted joint state carried velocities
        self.newest_has_velocity = True

    def admit(self, messages):
        """
        Apply the input rules to a block of joint states; return the rows admitted, or None.

        Rows are in arrival order; a frozen row is admitted (its ``frozen_for`` says so) but
        counted as rejected, and is not used.
        """
        counts = self._counts
        k = messages.arrival_ns.size
        counts.received['joint_states'] += k
        if not k:
            return None
        torque = self._torque
        ok, stamps, position, velocity, effort, present, unknown, has_velocity = \
            self._layouts.scatter(messages, True, torque)
        rows = slice(None) if ok.all() else np.flatnonzero(ok)
        accepted, restart, self._last_stamp = accept_stamps(
            stamps[rows], self._last_stamp, self._max_gap_ns)
        if not accepted.all():
            counts.reject('stamp_not_increasing', (~accepted).sum())
            rows = np.flatnonzero(ok)[accepted]
            restart = restart[accepted]
        arrival = messages.arrival_ns[rows]
        if not arrival.size:
            return None
        position, velocity, effort = position[rows], velocity[rows], effort[rows]
        present, stamps, has_velocity = present[rows], stamps[rows], has_velocity[rows]
        finite = np.isfinite(position) & (np.isfinite(velocity) | ~has_velocity[:, None])
        if torque:
            finite &= np.isfinite(effort)
        kinematic = present & finite
        if not kinematic.all():
            counts.reject('non_finite', (present & ~finite).any(axis=1).sum())
            position, velocity, effort = (np.where(kinematic, v, np.nan)
                                          for v in (position, velocity, effort))
        if unknown.any():
            counts.reject('unknown_joint', unknown[rows].sum())
        frozen_for = self._frozen.durations(stamps, present, position, velocity, effort)
        frozen = ~np.isnan(frozen_for)
        if frozen.any():
            counts.reject('frozen', frozen.sum())
        counts.accepted['joint_states'] += int(frozen.size - frozen.sum())
        self.newest_has_velocity = bool(has_velocity[-1])
        return JointStateRows(stamps, arrival, position, velocity, effort, present, kinematic,
                              restart, frozen_for)
