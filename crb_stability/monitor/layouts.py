"""
Where the configured joints are in a message, and a block of messages laid out on them.

A robot publishes one name list (usually exactly the configured joints, in order); each
distinct list is resolved once and cached. Rows that break a layout rule (``doc/input-rules.md``:
``empty_name``, ``duplicate_names``, ``no_known_joints``, ``length_mismatch``, ``malformed``)
are counted under their reason.
"""

import numpy as np

from .rows import Layout

#: Most name lists kept; more are a flood of garbage names (the cache is then cleared), and
#: the most bytes they may hold (a flood of large distinct name lists).
MAX_LAYOUTS, MAX_LAYOUT_BYTES = 64, 32 << 20
#: Most names not configured that are remembered (reports list them beside missing joints).
MAX_OTHER_NAMES = 32


class Layouts:
    """
    The layouts of the name lists seen, and blocks scattered onto the configured joints.

    Parameters
    ----------
    joint_names : sequence of str
        The configured joints, in order.
    counts : crb_stability.monitor.rules.InputCounts
        Where rejections are counted.

    """

    def __init__(self, joint_names, counts):
        self.joint_names = tuple(joint_names)
        self._index_of = {name: i for i, name in enumerate(self.joint_names)}
        self._layouts = {}
        self._held = 0                 # bytes of the name lists and layouts kept
        self._counts = counts
        #: (n,) whether each configured joint was named by any message so far
        self.seen = np.zeros(len(self.joint_names), dtype=bool)
        #: names of the messages that are not configured joints, in order of appearance
        #: (at most MAX_OTHER_NAMES)
        self.other_names = {}

    def __len__(self):
        """Return the number of name lists held."""
        return len(self._layouts)

    def layout(self, names):
        """Return the :class:`Layout` of a message's names, or a rejection reason."""
        cached = self._layouts.get(names)
        if cached is not None:
            return cached
        if not names or not all(names):
            layout = 'empty_name'
        elif len(set(names)) != len(names):
            layout = 'duplicate_names'
        else:
            columns = [c for c, name in enumerate(names) if name in self._index_of]
            self._remember(names, columns)
            if not columns:
                layout = 'no_known_joints'
            else:
                layout = Layout(np.array(columns), np.array([self._index_of[names[c]]
                                                             for c in columns]),
                                len(columns) != len(names), names == self.joint_names)
        size = sum(len(name) + 56 for name in names) + (
            0 if isinstance(layout, str) else 16 * layout.columns.size)
        if len(self._layouts) >= MAX_LAYOUTS or self._held + size > MAX_LAYOUT_BYTES:
            self._layouts.clear()                  # a flood of garbage names: start over
            self._held = 0
        self._layouts[names] = layout
        self._held += size
        return layout

    def _remember(self, names, columns):
        self.seen[[self._index_of[names[c]] for c in columns]] = True
        for name in names:
            if name not in self._index_of and len(self.other_names) < MAX_OTHER_NAMES:
                self.other_names.setdefault(name, None)

    def scatter(self, messages, use_velocity, need_effort):
        """
        Lay out a block on the configured joints.

        Returns (rows ok, stamps, position, velocity, effort, present, unknown, has_velocity)
        for the whole block, in arrival order; rows not ok are counted under their reason.
        """
        batch = messages.batch
        k = batch.stamp_ns.size
        n = len(self.joint_names)
        if batch.errors:
            self._counts.reject('malformed', len(batch.errors))
        if len(batch.groups) == 1 and batch.groups[0].index.size == k:
            # The usual case: every message names exactly the configured joints, in order.
            group = batch.groups[0]
            layout = self.layout(group.names)
            velocities = group.velocity.shape[1]
            if (not isinstance(layout, str) and layout.identity and group.position.shape[1] == n
                    and (not use_velocity or velocities in (0, n))
                    and (not need_effort or group.effort.shape[1] == n)):
                velocity = (group.velocity if use_velocity and velocities
                            else np.full((k, n), np.nan))
                return (np.ones(k, dtype=bool), batch.stamp_ns, group.position, velocity,
                        group.effort if need_effort else np.full((k, n), np.nan),
                        np.ones((k, n), dtype=bool), np.zeros(k, dtype=bool),
                        np.full(k, use_velocity and velocities > 0))
        ok = np.zeros(k, dtype=bool)
        unknown = np.zeros(k, dtype=bool)
        position = np.full((k, n), np.nan)
        velocity = np.full((k, n), np.nan)
        effort = np.full((k, n), np.nan)
        present = np.zeros((k, n), dtype=bool)
        has_velocity = np.zeros(k, dtype=bool)
        for group in batch.groups:
            names = group.names
            count = len(names)
            layout = self.layout(names)
            if not isinstance(layout, str):
                # Velocities, when used, one per name or none (positions only).
                lengths_ok = (group.position.shape[1] == count
                              and (not use_velocity or group.velocity.shape[1] in (0, count))
                              and (not need_effort or group.effort.shape[1] == count))
                if not lengths_ok:
                    layout = 'length_mismatch'
            elif group.position.shape[1] != count:
                layout = 'length_mismatch'      # the length rule is checked first, as before
            if isinstance(layout, str):
                self._counts.reject(layout, group.index.size)
                continue
            index = group.index
            ok[index] = True
            unknown[index] = layout.unknown
            has_velocity[index] = use_velocity and group.velocity.shape[1] > 0
            if layout.identity:
                target, columns = (index, slice(None)), slice(None)
            else:
                target, columns = (index[:, None], layout.joints), layout.columns
            position[target] = group.position[:, columns]
            if use_velocity and group.velocity.shape[1]:
                velocity[target] = group.velocity[:, columns]
            if need_effort:
                effort[target] = group.effort[:, columns]
            present[target] = True
        return ok, batch.stamp_ns, position, velocity, effort, present, unknown, has_velocity

    def scatter_field(self, messages, field):
        """
        Lay out one field of a block (the command's) on the configured joints.

        Returns (rows ok, stamps, values (k, n), NaN where a joint is absent); a message whose
        ``field`` has not one value per name is ``length_mismatch`` (the other fields may be
        empty), the name rules are those of :meth:`scatter`; rows not ok are counted under
        their reason.
        """
        batch = messages.batch
        k = batch.stamp_ns.size
        n = len(self.joint_names)
        if batch.errors:
            self._counts.reject('malformed', len(batch.errors))
        ok = np.zeros(k, dtype=bool)
        values = np.full((k, n), np.nan)
        for group in batch.groups:
            layout = self.layout(group.names)
            data = getattr(group, field)
            if not isinstance(layout, str) and data.shape[1] != len(group.names):
                layout = 'length_mismatch'
            if isinstance(layout, str):
                self._counts.reject(layout, group.index.size)
                continue
            ok[group.index] = True
            target = (group.index[:, None], layout.joints)
            values[target] = data[:, layout.columns]
        return ok, batch.stamp_ns, values
