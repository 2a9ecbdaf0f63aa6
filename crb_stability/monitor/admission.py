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
        # Per field, whether messages carried it and whether any joint's value was finite:
        # joint_state_broadcaster fills the interfaces a joint lacks with NaN, in every message.
        self._carried = {'velocity': False, 'effort': False}
        self._finite_seen = None                 # field -> (n,) bool, from the first block
        #: whether the newest admitted joint state carried velocities
        self.newest_has_velocity = True

    def _track_fields(self, present, has_velocity, velocity, effort):
        """
        Return, per field, where (k, n) a joint's values had never been finite up to a message.

        Message by message (the same however the stream is cut into blocks).
        """
        if self._finite_seen is None:
            n = present.shape[1]
            self._finite_seen = {field: np.zeros(n, dtype=bool) for field in self._carried}
        # The effort is read only where it is the joint torque (torque_sensor).
        carried = {'velocity': has_velocity,
                   'effort': np.full_like(has_velocity, self._torque)}
        never = {}
        for field, values in (('velocity', velocity), ('effort', effort)):
            self._carried[field] |= bool(carried[field].any())
            finite = np.isfinite(values) & present & carried[field][:, None]
            seen = np.logical_or.accumulate(finite, axis=0) | self._finite_seen[field]
            self._finite_seen[field] = seen[-1]
            never[field] = ~seen
        return never

    def never_finite(self, field):
        """Return (n,) whether each joint's ``field`` was carried and never finite, or None."""
        if self._finite_seen is None or not self._carried[field]:
            return None
        return ~self._finite_seen[field]

    def unpublished(self):
        """
        Return the fields messages carry as NaN only so far, in words.

        ``['velocity: not published (NaN)']`` (every joint named so far), ``['effort: not
        published (NaN) on joint_5, joint_6']`` (some): joint_state_broadcaster's fill for an
        interface the hardware does not have (an empty field is not listed).
        """
        if self._finite_seen is None:
            return []
        named = self._layouts.seen
        out = []
        for field, seen in self._finite_seen.items():
            never = named & ~seen
            if not self._carried[field] or not never.any():
                continue
            joints = '' if never.sum() == named.sum() else ' on ' + ', '.join(
                name for name, missing in zip(self._layouts.joint_names, never) if missing)
            out.append(f'{field}: not published (NaN){joints}')
        return out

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
        unpublished = self._track_fields(present, has_velocity, velocity, effort)
        # A velocity NaN in every message so far is one the driver does not have: absent, as
        # an empty one is (its NaN is no bad data); a NaN among finite ones still is.
        finite = np.isfinite(position) & (np.isfinite(velocity) | ~has_velocity[:, None]
                                          | unpublished['velocity'])
        if torque:                 # the same for a joint without a torque sensor (JSB's NaN)
            finite &= np.isfinite(effort) | unpublished['effort']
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
        self.newest_has_velocity = bool(has_velocity[-1]) and not unpublished['velocity'][-1].all()
        return JointStateRows(stamps, arrival, position, velocity, effort, present, kinematic,
                              restart, frozen_for)
