"""
Per-joint stability monitoring from joint-state messages: input rules, estimation, grading.

:class:`StabilityMonitor` is what monitor_node runs and what ``stability_analyze`` runs on a
recording, without ROS. It takes blocks of decoded JointState messages (see
:mod:`crb_stability.cdr`) with their arrival times, one message at a time (the live node) or a
whole chunk of a recording at once (the analyser): the result is the same however the stream is
cut into blocks (tested), because every rule below is a function of the messages, their order and
their arrival times only. Times are integer nanoseconds; arrival times are on the caller's clock
(the node clock live, the bag's receive time offline).

Input rules (each rejection is counted under its reason, see :data:`REJECTION_REASONS`):

- bytes that are not a JointState are dropped (``malformed``);
- a message whose position (and velocity, unless empty; and effort, with the torque sensor)
  length differs from ``name``, whose names repeat or are empty, or that names none of the
  configured joints is dropped whole;
- a message whose stamp is not after the previous one (repeat or reorder, within
  ``max_sample_gap``) is dropped; a jump of more than ``max_sample_gap`` either way restarts
  the estimators (a publisher restart or a clock jump), and is counted as a restart;
- names that are not configured joints are ignored (counted once per message);
- a joint whose values in the message are NaN or infinite is skipped for that message;
- values bit-identical on every joint for ``frozen_timeout`` while stamps advance (a source
  republishing its last values) are not used, and their joints are STALE (``frozen``);
- dual encoders: a joint state is used once the motor state of its own stamp is in, whichever
  arrived first (``paired_exact``); if none arrives within ``motor_state_max_age`` of the joint
  state's arrival, the motor state nearest in stamp within ``motor_state_max_age`` among those
  arrived by then (``paired_approximate``); without one, its joints' deflection is not updated
  (``no_motor_state``, or ``unpaired_before_motor_states``, not a rejection, for one that
  arrived no later than the first motor state: DDS matches each topic on its own, so at start
  motor_states may be heard after joint_states). Only motor states that arrived at most
  ``max_sample_gap`` before the joint state are candidates (so a restarted publisher's old
  states never pair). Joint states are used in arrival order, so one waiting delays those
  behind it: a joint state is used at most ``motor_state_max_age`` after it arrived. Motor
  states may arrive in any order; one repeating the stamp of a motor state that arrived at
  most ``max_sample_gap`` before is dropped (``stamp_not_increasing``).

A joint is valid once it has an acceleration estimate and a deflection, and stays so while its
last valid sample arrived less than ``stale_timeout`` ago; invalid data never updates it.
"""

from dataclasses import dataclass, replace
import math
from typing import NamedTuple

import numpy as np

from .estimation import accept_stamps, LocalPolynomial, SampleHistory
from .fuzzy import FUZZY_METHOD_SPECS, FUZZY_SPECS, stability_index, StabilityClassifier
from .params import (ARM_SPECS, ArmParams, DEFLECTION_SOURCES, MODEL_ONLY_SPECS, MONITOR_SPECS,
                     NODE_SPECS, ParameterError, STIFFNESS_SOURCES)

REJECTION_REASONS = (
    'malformed',             # not a serialized JointState (a recording's corrupt data)
    'length_mismatch',       # position/velocity/effort length differs from name
    'duplicate_names',       # a joint named twice
    'empty_name',            # no names, or an empty name
    'no_known_joints',       # none of the configured joints in the message
    'stamp_not_increasing',  # stamp repeats or goes back (within max_sample_gap)
    'non_finite',            # a joint's position/velocity (or effort) is NaN or infinite
    'unknown_joint',         # a message names joints that are not configured (ignored)
    'no_motor_state',        # dual encoder: no motor state paired with the joint state
    'frozen',                # values bit-identical on every joint for frozen_timeout
)
#: How dual-encoder joint states found their motor state, or that they came before the first
#: motor state did and found none (counted, not rejections).
PAIRINGS = ('paired_exact', 'paired_approximate', 'unpaired_before_motor_states')
#: Every parameter of the monitor (monitor_node declares them; stability_analyze takes them).
#: The model's own parameters are optional: without them there is no modal analysis.
MONITOR_PARAMETERS = (ARM_SPECS + tuple(replace(spec, required=False)
                                        for spec in MODEL_ONLY_SPECS)
                      + MONITOR_SPECS + NODE_SPECS + FUZZY_SPECS + FUZZY_METHOD_SPECS)
#: Most motor states kept for pairing (at 1 kHz with the defaults about 550 are needed).
MOTOR_HISTORY = 16384
#: Samples a fit window holds at most.
WINDOW_CAPACITY = 256
#: "Never" on an int64 nanosecond clock, far enough from the limits that differences stay exact.
NEVER = -(2 ** 62)


def seconds_to_ns(seconds):
    """Return ``seconds`` as integer nanoseconds."""
    return int(round(seconds * 1e9))


def watchdog_period_ns(stale_timeout):
    """
    Return the period [ns] of the watchdog that publishes when nothing else did.

    ``min(0.5, stale_timeout / 2)`` s for ``stale_timeout`` [s]: half the timeout, so a joint
    shows STALE at most half a timeout late; at most 0.5 s, so /stability comes at 2 Hz or more
    when no joint state drives it. monitor_node and stability_analyze both use it.
    """
    return seconds_to_ns(min(0.5, stale_timeout / 2))


@dataclass(frozen=True)
class MonitorSettings:
    """Settings of :class:`StabilityMonitor`; times in seconds (see MONITOR_SPECS)."""

    stale_timeout: float = 1.0
    deflection_source: str = 'dual_encoder'
    estimation_window: float = 0.1
    estimation_polyorder: int = 2
    max_sample_gap: float = 0.5
    motor_state_max_age: float = 0.05
    frozen_timeout: float = 2.0

    @classmethod
    def from_values(cls, values):
        """Take the settings from validated parameter values."""
        return cls(**{name: values[name] for name in cls.__dataclass_fields__})


class Messages(NamedTuple):
    """A block of messages of one topic: decoded, and when each arrived."""

    batch: object             #: crb_stability.cdr.DecodedBatch (or :func:`batch_of`)
    arrival_ns: np.ndarray    #: (k,) int64 arrival times [ns] on the caller's clock


def batch_of(messages):
    """
    Build a decoded batch from message fields.

    What :class:`~crb_stability.cdr.JointStateDecoder` gives from serialized messages;
    ``messages`` are ``(stamp_ns, names, position, velocity, effort)`` tuples.
    """
    from .cdr import DecodedBatch, JointStateGroup
    stamps = np.array([m[0] for m in messages], dtype=np.int64)
    shapes = {}
    for i, (_, names, *arrays) in enumerate(messages):
        key = (tuple(names),) + tuple(len(a) for a in arrays)
        shapes.setdefault(key, []).append(i)
    groups = []
    for key, index in shapes.items():
        index = np.array(index, dtype=np.intp)
        fields = [np.array([messages[i][2 + f] for i in index], dtype=float).reshape(
            index.size, key[1 + f]) for f in range(3)]
        groups.append(JointStateGroup(key[0], index, *fields))
    groups.sort(key=lambda g: g.index[0])
    return DecodedBatch(stamps, groups, np.zeros(len(messages), dtype=bool), {})


class Assessments(NamedTuple):
    """The monitor's grading at K instants; per-joint arrays have shape (K, n)."""

    valid: np.ndarray              #: bool: graded from data younger than stale_timeout
    acceleration: np.ndarray       #: link tip acceleration |alpha| L [m/s^2]
    deflection: np.ndarray         #: link tip deflection |beta| L [m]
    moment_of_inertia: np.ndarray  #: [kg m^2]
    score: np.ndarray              #: fuzzy stability score
    grade: np.ndarray              #: 'low' / 'medium' / 'high'
    index: np.ndarray              #: crisp index Acc / (MI x deflection)
    age: np.ndarray                #: time since the last valid sample [s]; inf if never
    frozen_for: np.ndarray         #: how long the values have been frozen [s]; NaN if not
    stamp_ns: np.ndarray           #: (K,) stamp of the newest joint state used [ns]; -1: none
    now_ns: np.ndarray             #: (K,) when each assessment holds [ns], caller's clock
    requested: np.ndarray          #: (K,) bool: at an ``assess_at`` instant (else: per state)

    def __len__(self):
        """Return the number of instants K."""
        return self.now_ns.size


class WindowAdvice(NamedTuple):
    """The estimation window holds too few samples at the observed rate."""

    observed_rate_hz: float
    samples_in_window: int
    samples_needed: int
    suggested_window_s: float

    def message(self, window_s):
        """Return the advice in words."""
        return (f'estimation_window {window_s:g} s holds {self.samples_in_window} sample(s) at '
                f'the observed {self.observed_rate_hz:.3g} Hz, the fit needs '
                f'{self.samples_needed}: set estimation_window to at least '
                f'{self.suggested_window_s:g} s')


class _Layout(NamedTuple):
    """Where the joints of a message's name list go."""

    columns: np.ndarray   # message positions of configured joints
    joints: np.ndarray    # their joint indices
    unknown: bool         # the message names joints that are not configured
    identity: bool        # the message names exactly the configured joints, in order


class _Rows(NamedTuple):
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
        return _Rows(*(field[index] for field in self))

    @staticmethod
    def concat(parts):
        return _Rows(*(np.concatenate(fields) for fields in zip(*parts)))


#: No joint state pending: only its size is ever read (the first block replaces it whole).
NO_ROWS = _Rows(*(np.zeros(0),) * len(_Rows._fields))


class _BlockState(NamedTuple):
    """Per used row of a block: where each joint's newest valid data are (for assessments)."""

    rows: _Rows
    beta: np.ndarray            # (u, n) deflection angle, or None (model source)
    newest_graded: np.ndarray   # (u, n) newest row so far with a grading sample of the joint
    newest_present: np.ndarray  # (u, n) newest row so far naming the joint
    newest_normal: np.ndarray   # (u,) newest unfrozen row so far
    sample_of_row: np.ndarray   # (u,) history index of the newest sample as of each row
    first_new: int              # history index of the block's first sample (if it adds any)

    def at(self, counts, monitor):
        """
        Return the per-joint state after the first ``counts`` rows, per entry of ``counts``.

        ``(last valid arrival, deflection angle, frozen_for)`` (K, n) and the newest unfrozen
        row's ``(stamp, arrival)`` (K,); the monitor's state where no row applies.
        """
        before = counts - 1                     # -1: none of the block's rows yet
        rows = self.rows
        graded = np.where(before[:, None] >= 0, self.newest_graded[np.maximum(before, 0)], -1)
        present = np.where(before[:, None] >= 0, self.newest_present[np.maximum(before, 0)], -1)
        normal = np.where(before >= 0, self.newest_normal[np.maximum(before, 0)], -1)
        joints = np.arange(graded.shape[1])
        hit = graded >= 0
        pick = np.maximum(graded, 0)
        arrival = np.where(hit, rows.arrival[pick], monitor._last_valid_arrival)
        if self.beta is None:
            angle = np.broadcast_to(monitor._deflection_angle, graded.shape)
        else:
            angle = np.where(hit, self.beta[pick, joints], monitor._deflection_angle)
        frozen_for = np.where(present >= 0, rows.frozen_for[np.maximum(present, 0)],
                              monitor._frozen_for)
        seen = normal >= 0
        stamp = np.where(seen, rows.stamp[np.maximum(normal, 0)], monitor._newest_stamp)
        sample_arrival = np.where(seen, rows.arrival[np.maximum(normal, 0)],
                                  monitor._newest_arrival)
        return arrival, angle, frozen_for, stamp, sample_arrival

    def newest_sample(self, counts):
        """Return the history index of the newest sample after the first ``counts`` rows."""
        return np.where(counts > 0, self.sample_of_row[np.maximum(counts - 1, 0)],
                        self.first_new - 1)


class StabilityMonitor:
    """
    Joint-by-joint stability from a stream of joint states (and motor states).

    Parameters
    ----------
    arm : crb_stability.params.ArmParams
        Joint names, link lengths, stiffness (torque_sensor, model), inertia columns and
        ``payload_attached``.
    classifier : crb_stability.fuzzy.StabilityClassifier
    settings : MonitorSettings
    joint_scale : tuple of 3 arrays (n,), optional
        The fuzzy system sees acceleration, moment of inertia and deflection divided by these
        (``fuzzy.<input>.joint_scale``); ones by default.

    """

    def __init__(self, arm, classifier, settings=MonitorSettings(), joint_scale=None):
        if settings.deflection_source not in DEFLECTION_SOURCES:
            raise ValueError(f'deflection_source must be one of {DEFLECTION_SOURCES}')
        n = arm.n_joints
        self.arm = arm                           # reconfigure compares the joint names
        self.settings = settings
        self.reconfigure(arm, classifier, joint_scale)
        self._index_of = {name: i for i, name in enumerate(arm.joint_names)}
        self._layouts = {}
        self._window_ns = seconds_to_ns(settings.estimation_window)
        self._max_gap_ns = seconds_to_ns(settings.max_sample_gap)
        self._max_age_ns = seconds_to_ns(settings.motor_state_max_age)
        self._frozen_ns = seconds_to_ns(settings.frozen_timeout)
        self._stale_ns = seconds_to_ns(settings.stale_timeout)
        self._history = SampleHistory(n, ('velocity', 'position'), self._window_ns,
                                      WINDOW_CAPACITY)
        p = settings.estimation_polyorder
        self._velocity_fit = LocalPolynomial(self._window_ns, p, 1)
        self._position_fit = LocalPolynomial(self._window_ns, p + 1, 2)
        # Motor states that can still pair, in stamp order.
        self._motor_stamp = np.zeros(0, dtype=np.int64)
        self._motor_arrival = np.zeros(0, dtype=np.int64)
        self._motor_position = np.zeros((0, n))
        self._motor_kept = 0
        self._first_motor_arrival = None         # of the first motor state accepted [ns]
        self._last_joint_stamp = None
        self._pending = NO_ROWS                  # admitted joint states not used yet
        self._last_ready = NEVER
        # Frozen detection: the previous admitted message's values and when they last changed.
        self._previous = None                    # (present, position, velocity, effort)
        self._unchanged_since = 0                # (the first message sets it: it changed)
        # Per joint, as of the newest used joint state.
        self._deflection_angle = np.full(n, np.nan)     # beta [rad] of the last valid sample
        self._last_valid_arrival = np.full(n, NEVER)
        self._frozen_for = np.full(n, np.nan)
        self._held_acceleration = np.full(n, np.nan)    # alpha [rad/s^2], last estimate
        self._estimated_at = np.full(n, NEVER)          # arrival of its newest sample [ns]
        self._newest_arrival = NEVER                    # of the newest joint state used
        self._newest_stamp = -1
        self._newest_has_velocity = True
        self._nothing = _no_assessments(n)
        self.received = {'joint_states': 0, 'motor_states': 0}
        self.accepted = {'joint_states': 0, 'motor_states': 0}
        self.rejected = dict.fromkeys(REJECTION_REASONS, 0)
        self.pairings = dict.fromkeys(PAIRINGS, 0)
        #: WindowAdvice while the window holds too few samples for the fit, else None
        self.window_advice = None

    @classmethod
    def from_values(cls, values):
        """Build a monitor from validated parameter values (raises ParameterError)."""
        return cls(ArmParams.from_values(values), StabilityClassifier.from_params(values),
                   MonitorSettings.from_values(values), joint_scale(values))

    @property
    def newest_stamp_ns(self):
        """Return the stamp of the newest joint state used [ns], -1 before the first."""
        return self._newest_stamp

    @property
    def estimator_restarts(self):
        """Return the number of estimator restarts (gaps, stamps jumping back)."""
        return self._history.restarts

    @property
    def awaiting_motor_states(self):
        """Return whether dual-encoder joint states were accepted and no motor state yet."""
        return (self.settings.deflection_source == 'dual_encoder'
                and self._first_motor_arrival is None and self.accepted['joint_states'] > 0)

    @property
    def pending(self):
        """Return the number of joint states waiting for their motor state."""
        return self._pending.stamp.size

    def reconfigure(self, arm, classifier, joint_scale=None):
        """Swap parameters that need no new estimator state (payload, fuzzy design, ...)."""
        if arm.joint_names != self.arm.joint_names:
            raise ValueError('joint_names cannot change at runtime')
        if (self.settings.deflection_source in STIFFNESS_SOURCES
                and arm.joint_stiffness is None):
            raise ParameterError('joint_stiffness', 'missing; deflection_source '
                                 f'{self.settings.deflection_source} needs it (one positive '
                                 'value per joint [N m/rad])')
        n = arm.n_joints
        self.arm = arm
        self.classifier = classifier
        scale = joint_scale if joint_scale is not None else (np.ones(n),) * 3
        self._scale = tuple(np.asarray(s, dtype=float) for s in scale)

    # ---- input ---------------------------------------------------------------------------

    def _layout(self, names):
        """Return the _Layout of a message's names, or a rejection reason."""
        cached = self._layouts.get(names)
        if cached is not None:
            return cached
        if not names or not all(names):
            layout = 'empty_name'
        elif len(set(names)) != len(names):
            layout = 'duplicate_names'
        else:
            columns = [c for c, name in enumerate(names) if name in self._index_of]
            if not columns:
                layout = 'no_known_joints'
            else:
                layout = _Layout(np.array(columns), np.array([self._index_of[names[c]]
                                                              for c in columns]),
                                 len(columns) != len(names), names == self.arm.joint_names)
        if len(self._layouts) >= 64:      # many layouts: a flood of garbage names
            self._layouts.clear()
        self._layouts[names] = layout
        return layout

    def _count(self, reason, count):
        self.rejected[reason] += int(count)

    def _scatter(self, messages, use_velocity, need_effort):
        """
        Lay out a block on the configured joints.

        Returns (rows ok, stamps, position, velocity, effort, present, unknown, has_velocity)
        for the whole block, in arrival order; rows not ok are counted under their reason.
        """
        batch = messages.batch
        k = batch.stamp_ns.size
        n = self.arm.n_joints
        if batch.errors:
            self._count('malformed', len(batch.errors))
        if len(batch.groups) == 1 and batch.groups[0].index.size == k:
            # The usual case: every message names exactly the configured joints, in order.
            group = batch.groups[0]
            layout = self._layout(group.names)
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
            layout = self._layout(names)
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
                self._count(layout, group.index.size)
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

    def _add_motor_states(self, messages):
        k = messages.arrival_ns.size
        self.received['motor_states'] += k
        if not k:
            return
        ok, stamps, position, _, _, present, unknown, _ = self._scatter(messages, False, False)
        rows = np.flatnonzero(ok)
        if not rows.size:
            return
        arrivals = messages.arrival_ns[rows]
        stamps = stamps[rows]
        history = self._motor_stamp
        if ((not history.size or stamps[0] > history[-1])
                and (rows.size == 1 or np.all(stamps[1:] > stamps[:-1]))):
            # The usual case: newer than every motor state kept, in order: no repeat, no sort.
            self._append_motor_states(rows, stamps, arrivals, position, present, unknown,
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
        self._count('stamp_not_increasing', repeat.sum())
        rows, stamps, arrivals = rows[~repeat], stamps[~repeat], arrivals[~repeat]
        if rows.size:
            self._append_motor_states(rows, stamps, arrivals, position, present, unknown,
                                      in_order=False)

    def _append_motor_states(self, rows, stamps, arrivals, position, present, unknown,
                             in_order):
        """Count accepted motor states and keep them in stamp order, for pairing by stamp."""
        position = position[rows]
        finite = np.isfinite(position)
        if not finite.all():
            self._count('non_finite', (~finite & present[rows]).any(axis=1).sum())
            position = np.where(finite, position, np.nan)
        if unknown.any():
            self._count('unknown_joint', unknown[rows].sum())
        self.accepted['motor_states'] += rows.size
        if self._first_motor_arrival is None:
            self._first_motor_arrival = int(arrivals.min())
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

    def _trim_motor_history(self, now_ns):
        """
        Forget motor states no joint state can pair with any more.

        A joint state that arrives at ``a`` pairs only with motor states that arrived between
        ``a - max_sample_gap`` and ``a + motor_state_max_age``: kept are those that arrived at
        most max_sample_gap before ``now_ns`` or before the oldest joint state waiting. So
        trimming does not change any pairing (unless more than MOTOR_HISTORY motor states are
        that recent: then the oldest go).
        """
        # Trimming changes no pairing: do it when the history has doubled since the last time.
        if self._motor_stamp.size < max(64, 2 * self._motor_kept):
            return
        oldest = now_ns
        if self._pending.stamp.size:
            oldest = min(now_ns, int(self._pending.arrival[0]))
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

    def _add_joint_states(self, messages):
        k = messages.arrival_ns.size
        self.received['joint_states'] += k
        if not k:
            return
        torque = self.settings.deflection_source == 'torque_sensor'
        ok, stamps, position, velocity, effort, present, unknown, has_velocity = self._scatter(
            messages, True, torque)
        rows = slice(None) if ok.all() else np.flatnonzero(ok)
        accepted, restart, self._last_joint_stamp = accept_stamps(
            stamps[rows], self._last_joint_stamp, self._max_gap_ns)
        if not accepted.all():
            self._count('stamp_not_increasing', (~accepted).sum())
            rows = np.flatnonzero(ok)[accepted]
            restart = restart[accepted]
        arrival = messages.arrival_ns[rows]
        if not arrival.size:
            return
        position, velocity, effort = position[rows], velocity[rows], effort[rows]
        present, stamps, has_velocity = present[rows], stamps[rows], has_velocity[rows]
        finite = np.isfinite(position) & (np.isfinite(velocity) | ~has_velocity[:, None])
        if torque:
            finite &= np.isfinite(effort)
        kinematic = present & finite
        if not kinematic.all():
            self._count('non_finite', (present & ~finite).any(axis=1).sum())
            position, velocity, effort = (np.where(kinematic, v, np.nan)
                                          for v in (position, velocity, effort))
        if unknown.any():
            self._count('unknown_joint', unknown[rows].sum())
        frozen_for = self._frozen_durations(stamps, present, position, velocity, effort)
        frozen = ~np.isnan(frozen_for)
        if frozen.any():
            self._count('frozen', frozen.sum())
        self.accepted['joint_states'] += int(frozen.size - frozen.sum())
        self._newest_has_velocity = bool(has_velocity[-1])
        block = _Rows(stamps, arrival, position, velocity, effort, present, kinematic, restart,
                      frozen_for)
        self._pending = (block if not self._pending.stamp.size
                         else _Rows.concat([self._pending, block]))

    def _frozen_durations(self, stamps, present, position, velocity, effort):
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

    # ---- pairing and use -------------------------------------------------------------------

    def _pair(self, now_ns):
        """
        Decide which pending joint states can be used by ``now_ns``, and with which motor state.

        Returns (count of pending rows used, their ready times, partner index into the motor
        history or -1, exact flag); without dual encoders the last two are None.
        """
        rows = self._pending
        k = rows.stamp.size
        frozen = ~np.isnan(rows.frozen_for)
        if self.settings.deflection_source != 'dual_encoder':
            return k, rows.arrival.copy(), None, None      # no partners to find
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
        ready = np.maximum.accumulate(np.maximum(ready[:used], self._last_ready))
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

    def process(self, joint_states=None, motor_states=None, now_ns=None, assess_each=False,
                assess_at=()):
        """
        Take blocks of messages and grade at the requested instants.

        Parameters
        ----------
        joint_states, motor_states : Messages, optional
            Blocks in arrival order (motor states only with dual encoders).
        now_ns : int
            The caller's clock [ns], at or after every arrival given so far: joint states that
            have waited ``motor_state_max_age`` by then are used without an exact partner.
        assess_each : bool
            Grade after each joint state used (``stability_rate_hz`` 0).
        assess_at : sequence of int
            Also grade at these instants [ns] (increasing, at most ``now_ns``), each after the
            joint states used by then.

        Returns
        -------
        Assessments
            In time order: one per joint state used (``assess_each``) and one per
            ``assess_at``, an assessment at an instant coming after the joint states used by
            then.

        """
        if motor_states is not None and self.settings.deflection_source == 'dual_encoder':
            self._add_motor_states(motor_states)
        elif motor_states is not None:
            self.received['motor_states'] += motor_states.arrival_ns.size
        if joint_states is not None:
            self._add_joint_states(joint_states)
        assess_at = np.asarray(assess_at, dtype=np.int64)
        used = 0
        if self._pending.stamp.size:
            used, ready, partner, exact = self._pair(now_ns)
        if used:
            rows = self._pending.take(slice(0, used))
            self._pending = self._pending.take(slice(used, None))
            result = self._use(rows, ready, partner, exact, assess_each, assess_at)
        elif assess_at.size:
            result = self._grade(None, assess_at.size, assess_at, None, None)
        else:
            result = self._nothing
        self._trim_motor_history(now_ns)
        return result

    def assess(self, now_ns):
        """Grade every joint at ``now_ns`` from the data used so far; Assessments with K = 1."""
        return self.process(now_ns=now_ns, assess_at=[now_ns])

    def _use(self, rows, ready, partner, exact, assess_each, assess_at):
        n = self.arm.n_joints
        u = rows.stamp.size
        normal = np.isnan(rows.frozen_for)
        source = self.settings.deflection_source
        if source == 'dual_encoder':
            beta = np.full((u, n), np.nan)
            paired = partner >= 0
            beta[paired] = rows.position[paired] - self._motor_position[partner[paired]]
            unpaired = normal & ~paired
            if unpaired.any():                 # (rare: the usual path stays as cheap)
                first = self._first_motor_arrival
                early = unpaired if first is None else unpaired & (rows.arrival <= first)
                before = int(early.sum())
                self._count('no_motor_state', int(unpaired.sum()) - before)
                self.pairings['unpaired_before_motor_states'] += before
            self.pairings['paired_exact'] += int((exact & normal).sum())
            self.pairings['paired_approximate'] += int((paired & ~exact & normal).sum())
        elif source == 'torque_sensor':
            beta = rows.effort / self.arm.joint_stiffness
        else:
            beta = None                            # model: from the acceleration, per assessment
        graded = rows.kinematic & normal[:, None]
        if beta is not None:
            graded &= np.isfinite(beta)
        # Estimation: the used, unfrozen joint states, in order.
        first_new = len(self._history)
        if normal.any():
            samples = normal if not normal.all() else slice(None)
            self._history.append(rows.stamp[samples],
                                 {'velocity': rows.velocity[samples],
                                  'position': rows.position[samples]},
                                 rows.restart[samples])
            first_new = self._history.first_new
        self._last_ready = int(ready[-1])
        # Assessment instants, as the number of used rows before each and the time it holds:
        # after each used unfrozen row, and at the requested times.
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
            counts = None
        # Per joint, the newest row (so far) whose sample grades it, and that names it.
        index = np.arange(u)[:, None]
        newest_graded = np.maximum.accumulate(np.where(graded, index, -1), axis=0)
        newest_present = np.maximum.accumulate(np.where(rows.present, index, -1), axis=0)
        newest_normal = np.maximum.accumulate(np.where(normal, np.arange(u), -1))
        state = _BlockState(rows, beta, newest_graded, newest_present, newest_normal,
                            np.cumsum(normal) - 1 + first_new, first_new)
        result = (self._grade(state, counts.size, nows, counts, requested)
                  if counts is not None and counts.size else self._nothing)
        self._take_state(state, np.array([u]))
        if normal.any():
            self._update_advice()
        return result

    def _take_state(self, state, counts):
        """Move the per-joint state to what it is after the first ``counts[0]`` used rows."""
        (self._last_valid_arrival, self._deflection_angle, self._frozen_for, stamp,
         arrival) = (v[0] for v in state.at(counts, self))
        self._newest_stamp, self._newest_arrival = int(stamp), int(arrival)

    def _grade(self, state, K, nows, counts, requested):
        """Grade at K instants: after the first ``counts`` rows of ``state`` (None: no rows)."""
        n = self.arm.n_joints
        if state is None:
            last_arrival = np.broadcast_to(self._last_valid_arrival, (K, n))
            angle = np.broadcast_to(self._deflection_angle, (K, n))
            frozen_for = np.broadcast_to(self._frozen_for, (K, n))
            stamp_rows = np.full(K, self._newest_stamp)
            sample_arrival = np.full(K, self._newest_arrival)
            newest = np.full(K, len(self._history) - 1)
            requested = np.ones(K, dtype=bool)
        else:
            last_arrival, angle, frozen_for, stamp_rows, sample_arrival = state.at(counts, self)
            newest = state.newest_sample(counts)
        # The fits at the newest sample as of each assessment.
        estimate = np.full((K, n), np.nan)
        have = newest >= 0
        if have.any():
            ends = newest[have]
            history = self._history
            starts = history.windows(ends)
            fits = self._velocity_fit.evaluate(history.stamps_ns, history.values['velocity'],
                                               starts, ends)
            missing = np.isnan(fits).any(axis=1)
            if missing.any():
                by_position = self._position_fit.evaluate(
                    history.stamps_ns, history.values['position'], starts[missing],
                    ends[missing])
                fits[missing] = np.where(np.isnan(fits[missing]), by_position, fits[missing])
            estimate[have] = fits
        # Keep the last estimate through an estimator restart, but only while it is recent:
        # it ages from the arrival of the newest sample it was made from.
        held = np.concatenate([self._held_acceleration[None, :], estimate])
        made = np.concatenate([self._estimated_at[None, :],
                               np.broadcast_to(sample_arrival[:, None], (K, n))])
        last = np.maximum.accumulate(np.where(np.isfinite(held), np.arange(K + 1)[:, None], 0),
                                     axis=0)
        joints = np.arange(n)
        alpha = held[last, joints][1:]
        estimated_at = made[last, joints][1:]
        self._held_acceleration = alpha[-1].copy()
        self._estimated_at = estimated_at[-1].copy()
        arm = self.arm
        acceleration = np.abs(alpha) * arm.link_length
        if self.settings.deflection_source == 'model':
            # Eq. (10): I_arm (gamma'' + beta'') + S beta = 0, so beta = -I_arm alpha / S.
            deflection = arm.arm_inertia * acceleration / arm.joint_stiffness
        else:
            deflection = np.abs(angle) * arm.link_length
        inertia = np.broadcast_to(arm.arm_inertia, (K, n))
        scale_acc, scale_mi, scale_def = self._scale
        result = self.classifier.evaluate(acceleration / scale_acc, inertia / scale_mi,
                                          deflection / scale_def)
        never = last_arrival == NEVER
        age_ns = nows[:, None] - last_arrival
        valid = ((age_ns <= self._stale_ns) & np.isfinite(acceleration)
                 & np.isfinite(deflection) & np.isnan(frozen_for) & ~never
                 & (nows[:, None] - estimated_at <= self._stale_ns))
        return Assessments(valid=valid, acceleration=acceleration, deflection=deflection,
                           moment_of_inertia=np.array(inertia), score=result.score,
                           grade=result.grade,
                           index=stability_index(acceleration, inertia, deflection),
                           age=np.where(never, np.inf, age_ns * 1e-9), frozen_for=frozen_for,
                           stamp_ns=stamp_rows, now_ns=nows, requested=requested)

    def _update_advice(self):
        """Say when the window cannot hold the samples the fit needs at the observed rate."""
        history = self._history
        m = len(history)
        if not m:
            return
        fit = self._velocity_fit if self._newest_has_velocity else self._position_fit
        needed = fit.min_samples
        segment = history.stamps_ns[history.segment_start[m - 1]:]
        if segment.size < 4:                 # too few to tell the rate
            return
        # The typical interval: one missing or late sample does not change it.
        interval_ns = float(np.median(np.diff(segment[-16:])))
        holds = int(self._window_ns // interval_ns) + 1
        if holds >= needed:
            self.window_advice = None
            return
        interval = interval_ns * 1e-9
        # The shortest window that holds `needed` samples with half an interval to spare for
        # jitter: a longer one only adds bias (the fit is evaluated at the newest sample).
        self.window_advice = WindowAdvice(1.0 / interval, holds, needed,
                                          _round_up((needed - 0.5) * interval))


def _round_up(value, digits=2):
    """Return ``value`` > 0 rounded up to ``digits`` significant digits."""
    scale = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    return round(math.ceil(round(value / scale, 9)) * scale, 12)


def joint_scale(values):
    """Return the three ``fuzzy.<input>.joint_scale`` arrays of validated values."""
    return tuple(values[f'fuzzy.{name}.joint_scale']
                 for name in ('acceleration', 'moment_of_inertia', 'deflection'))


def _no_assessments(n):
    empty = np.zeros((0, n))
    return Assessments(valid=np.zeros((0, n), dtype=bool), acceleration=empty, deflection=empty,
                       moment_of_inertia=empty, score=empty,
                       grade=np.zeros((0, n), dtype='<U6'), index=empty, age=empty,
                       frozen_for=empty, stamp_ns=np.zeros(0, dtype=np.int64),
                       now_ns=np.zeros(0, dtype=np.int64), requested=np.zeros(0, dtype=bool))
