"""
Pairing joint states with motor states by stamp (dual encoders), as message_filters does.

A joint state is used once the motor state of its own stamp is in, whichever arrived first
(ExactTime, ``paired_exact``); only when none arrives within ``motor_state_max_age`` of its
arrival does it take the motor state nearest in stamp within ``motor_state_max_age``, among
those arrived by then (ApproximateTime, ``paired_approximate``). The whole rule, and why:
``doc/input-rules.md``.
"""

import numpy as np

from .settings import MOTOR_HISTORY


class MotorStateHistory:
    """
    Motor states that can still pair, in stamp order, and the pairing of joint states.

    Parameters
    ----------
    n : int
        Number of joints.
    layouts : crb_stability.monitor.layouts.Layouts
        Where the configured joints are in a message.
    counts : crb_stability.monitor.rules.InputCounts
        Where messages are counted.
    max_gap_ns, max_age_ns : int
        ``max_sample_gap`` and ``motor_state_max_age`` [ns].

    """

    def __init__(self, n, layouts, counts, max_gap_ns, max_age_ns):
        self._layouts, self._counts = layouts, counts
        self._max_gap_ns, self._max_age_ns = max_gap_ns, max_age_ns
        self._motor_stamp = np.zeros(0, dtype=np.int64)
        self._motor_arrival = np.zeros(0, dtype=np.int64)
        self._motor_position = np.zeros((0, n))
        self._motor_kept = 0
        #: arrival of the first motor state accepted [ns], None before
        self.first_arrival = None

    def positions(self, partner):
        """Return the motor angles (k, n) [rad] of the history entries ``partner`` (k,)."""
        return self._motor_position[partner]

    def deflection_angles(self, rows, partner, exact, normal):
        """
        Return beta (u, n) [rad] of used joint-state ``rows``: link less motor position.

        ``partner`` (u,) each row's motor state (-1: none), ``exact`` whether of its own stamp,
        ``normal`` the rows not frozen; the pairings and the unpaired rows are counted.
        """
        beta = np.full(rows.position.shape, np.nan)
        paired = partner >= 0
        beta[paired] = rows.position[paired] - self.positions(partner[paired])
        unpaired = normal & ~paired
        pairings = self._counts.pairings
        if unpaired.any():                 # (rare: the usual path stays as cheap)
            first = self.first_arrival
            early = unpaired if first is None else unpaired & (rows.arrival <= first)
            before = int(early.sum())
            self._counts.reject('no_motor_state', int(unpaired.sum()) - before)
            pairings['unpaired_before_motor_states'] += before
        pairings['paired_exact'] += int((exact & normal).sum())
        pairings['paired_approximate'] += int((paired & ~exact & normal).sum())
        return beta

    def add(self, messages):
        """Admit a block of motor states (``doc/input-rules.md``) and keep those accepted."""
        k = messages.arrival_ns.size
        self._counts.received['motor_states'] += k
        if not k:
            return
        scattered = self._layouts.scatter(messages, False, False)
        ok, stamps, position, _, _, present, unknown, _ = scattered
        rows = np.flatnonzero(ok)
        if not rows.size:
            return
        arrivals = messages.arrival_ns[rows]
        stamps = stamps[rows]
        history = self._motor_stamp
        if ((not history.size or stamps[0] > history[-1])
                and (rows.size == 1 or np.all(stamps[1:] > stamps[:-1]))):
            # The usual case: newer than every motor state kept, in order: no repeat, no sort.
            self._append(rows, stamps, arrivals, position, present, unknown,
                         in_order=True)
            return
        # A repeat: the stamp of a motor state that arrived at most max_sample_gap before.
        repeat = np.zeros(rows.size, dtype=bool)
        slot = np.searchsorted(self._motor_stamp, stamps)
        for i in np.flatnonzero(slot < self._motor_stamp.size):
            j = slot[i]
            while j < self._motor_stamp.size and self._motor_stamp[j] == stamps[i]:
                repeat[i] |= self._motor_arrival[j] >= arrivals[i] - self._max_gap_ns
                j += 1
        if rows.size > 1:
            order = np.lexsort((np.arange(rows.size), stamps))
            same = np.zeros(rows.size, dtype=bool)
            same[order[1:]] = stamps[order[1:]] == stamps[order[:-1]]
            for i in np.flatnonzero(same):                # repeats within the block
                earlier = np.flatnonzero((stamps[:i] == stamps[i]) & ~repeat[:i])
                repeat[i] |= bool(earlier.size) and \
                    arrivals[earlier[-1]] >= arrivals[i] - self._max_gap_ns
        self._counts.reject('stamp_not_increasing', repeat.sum())
        rows, stamps, arrivals = rows[~repeat], stamps[~repeat], arrivals[~repeat]
        if rows.size:
            self._append(rows, stamps, arrivals, position, present, unknown,
                         in_order=False)

    def _append(self, rows, stamps, arrivals, position, present, unknown, in_order):
        """Count accepted motor states and keep them in stamp order, for pairing by stamp."""
        position = position[rows]
        finite = np.isfinite(position)
        if not finite.all():
            self._counts.reject('non_finite', (~finite & present[rows]).any(axis=1).sum())
            position = np.where(finite, position, np.nan)
        if unknown.any():
            self._counts.reject('unknown_joint', unknown[rows].sum())
        self._counts.accepted['motor_states'] += rows.size
        if self.first_arrival is None:
            self.first_arrival = int(arrivals.min())
        all_stamps = np.concatenate([self._motor_stamp, stamps])
        all_arrivals = np.concatenate([self._motor_arrival, arrivals])
        all_positions = np.concatenate([self._motor_position, position])
        if not in_order:                  # motor states may arrive reordered
            # (Copies of a stamp may land in any order: pairing looks at their arrivals.)
            order = np.argsort(all_stamps)
            all_stamps, all_arrivals, all_positions = (all_stamps[order], all_arrivals[order],
                                                       all_positions[order])
        self._motor_stamp, self._motor_arrival, self._motor_position = (
            all_stamps, all_arrivals, all_positions)

    def trim(self, now_ns, oldest_pending_ns=None):
        """
        Forget motor states no joint state can pair with any more.

        A joint state that arrives at ``a`` pairs only with motor states that arrived between
        ``a - max_sample_gap`` and ``a + motor_state_max_age``: kept are those that arrived at
        most max_sample_gap before ``now_ns`` or before ``oldest_pending_ns``, the arrival of the
        oldest joint state waiting. So
        trimming does not change any pairing (unless more than MOTOR_HISTORY motor states are
        that recent: then the oldest go).
        """
        # Trimming changes no pairing: do it when the history has doubled since the last time.
        if self._motor_stamp.size < max(64, 2 * self._motor_kept):
            return
        oldest = now_ns if oldest_pending_ns is None else min(now_ns, oldest_pending_ns)
        keep = self._motor_arrival >= oldest - self._max_gap_ns
        if keep.sum() > MOTOR_HISTORY:
            # The newest by arrival (equal arrivals: the newer stamp) stay.
            newest = np.lexsort((self._motor_stamp, self._motor_arrival))[-MOTOR_HISTORY:]
            keep = np.zeros(keep.size, dtype=bool)
            keep[newest] = True
        if not keep.all():
            self._motor_stamp = self._motor_stamp[keep]
            self._motor_arrival = self._motor_arrival[keep]
            self._motor_position = self._motor_position[keep]
        self._motor_kept = self._motor_stamp.size

    def pair(self, rows, now_ns, last_ready):
        """
        Decide which pending joint states can be used by ``now_ns``, and with which motor state.

        ``rows`` (JointStateRows) are the joint states waiting, in arrival order; ``last_ready``
        [ns] when the previous one was used (ready times never go back). Returns (count of
        rows used, their ready times, partner index into the history or -1, exact flag).
        """
        k = rows.stamp.size
        frozen = ~np.isnan(rows.frozen_for)
        stamps, arrivals = self._motor_stamp, self._motor_arrival
        earliest = rows.arrival - self._max_gap_ns         # candidates arrived from here ...
        deadline = rows.arrival + self._max_age_ns         # ... to here
        partner = np.full(k, -1)
        ready = rows.arrival.copy()
        decided = frozen.copy()
        exact = np.zeros(k, dtype=bool)
        if stamps.size:
            low = np.searchsorted(stamps, rows.stamp, side='left')
            high = np.searchsorted(stamps, rows.stamp, side='right')
            # Its own stamp, once: the motor state at `low`, if it arrived in the window.
            once = (high - low == 1) & ~frozen
            slot = np.minimum(low, stamps.size - 1)
            exact = once & (arrivals[slot] >= earliest) & (arrivals[slot] <= deadline)
            partner[exact] = slot[exact]
            for i in np.flatnonzero((high - low > 1) & ~frozen):
                # The stamp came twice (max_sample_gap apart): the latest arrived in the window.
                window = np.arange(low[i], high[i])
                fits = window[(arrivals[window] >= earliest[i])
                              & (arrivals[window] <= deadline[i])]
                if fits.size:
                    exact[i], partner[i] = True, fits[np.argmax(arrivals[fits])]
            ready[exact] = np.maximum(rows.arrival[exact], arrivals[partner[exact]])
            decided |= exact
        late = np.flatnonzero(~decided & (deadline <= now_ns))
        if late.size:
            ready[late] = deadline[late]
            decided[late] = True
            if stamps.size:
                partner[late] = self._nearest(rows.stamp[late], earliest[late], deadline[late])
        used = k if decided.all() else int(np.argmin(decided))
        ready = np.maximum.accumulate(np.maximum(ready[:used], last_ready))
        return used, ready, partner[:used], exact[:used]

    def _nearest(self, stamps_ns, earliest, deadline):
        """
        Return, per joint state, the index of its nearest motor state in stamp, or -1.

        Candidates lie within motor_state_max_age of the joint state's stamp and arrived in
        ``[earliest, deadline]``; ties go to the earlier stamp, and between copies of a stamp
        that came twice to the one that arrived last (as for an exact partner).
        """
        stamps, arrivals = self._motor_stamp, self._motor_arrival
        low = np.searchsorted(stamps, stamps_ns - self._max_age_ns, side='left')
        high = np.searchsorted(stamps, stamps_ns + self._max_age_ns, side='right')
        counts = high - low
        out = np.full(stamps_ns.size, -1)
        total = int(counts.sum())
        if not total:
            return out
        row = np.repeat(np.arange(stamps_ns.size), counts)
        start = np.repeat(np.cumsum(counts) - counts, counts)
        index = low[row] + np.arange(total) - start
        arrived = (arrivals[index] >= earliest[row]) & (arrivals[index] <= deadline[row])
        row, index = row[arrived], index[arrived]
        if not row.size:
            return out
        distance = np.abs(stamps[index] - stamps_ns[row])
        order = np.lexsort((-arrivals[index], stamps[index], distance, row))
        rows, first = np.unique(row[order], return_index=True)
        out[rows] = index[order][first]
        return out
