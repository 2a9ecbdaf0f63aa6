"""
Per-joint stability monitoring from joint-state messages: what monitor_node and the analyser run.

:class:`StabilityMonitor` is what monitor_node runs and what ``stability_analyze`` runs on a
recording, without ROS. It takes blocks of decoded JointState messages
(:mod:`crb_stability.serde`) with their arrival times, one message at a time (the live node)
or a whole chunk of a recording at once (the analyser): the result is the same however the
stream is cut into blocks (tested), because every input rule is a function of the messages,
their order and their arrival times only. Times are integer nanoseconds; arrival times are on
the caller's clock (the node clock live, the bag's receive time offline).

Each job has its own module: admission of joint states (:mod:`.admission`, with
:mod:`.layouts` and :mod:`.frozen`), pairing with motor states (:mod:`.pairing`), estimation
(:mod:`.estimator`), the per-joint state (:mod:`.state`) and grading (:mod:`.grading`). The
input rules, once, in words: ``doc/input-rules.md``.
"""

import numpy as np

from .admission import JointStateAdmission
from .assessments import acceleration_band_note, no_assessments
from .estimator import AccelerationEstimator
from .grading import Grader
from .layouts import Layouts
from .pairing import MotorStateHistory
from .rows import JointStateRows, NO_ROWS
from .rules import InputCounts
from .settings import joint_scale, MonitorSettings
from .state import assessment_instants, BlockState, PerJointState
from .urdf_arm import pose_of, with_description
from .vibration_feed import VibrationFeed
from ..errors import ParameterError
from ..fuzzy import StabilityClassifier
from ..model import analyze_values, FlexibleJointArm, with_payload
from ..params import (ArmParams, DEFLECTION_SOURCES, ModelParams, NEVER, seconds_to_ns,
                      STIFFNESS_SOURCES)
from ..vibration import VibrationSettings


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
    vibration : crb_stability.vibration.VibrationSettings, optional
        Monitor each joint's oscillation too (:attr:`vibration`); None: not.
    model_frequency : ndarray, shape (n,), optional
        The model's flexible mode per joint [Hz], for the vibration monitor.
    models : (FlexibleJointArm, FlexibleJointArm), optional
        The model without and with the payload: a voltage command's response, for the
        vibration's cause (:func:`~crb_stability.monitor.vibration_feed.command_response`).
    description : crb_stability.model.description.ArmDescription, optional
        The arm from its URDF, its payload in force (:mod:`.grading`); None: the constants.

    Attributes
    ----------
    counts : crb_stability.monitor.rules.InputCounts
        Messages received, accepted, rejected per reason, and the pairings.
    layouts : crb_stability.monitor.layouts.Layouts
        The name lists seen.
    admission : crb_stability.monitor.admission.JointStateAdmission
        The input rules of joint states, and the fields seen (``never_finite``).

    """

    def __init__(self, arm, classifier, settings=MonitorSettings(), joint_scale=None,
                 vibration=None, model_frequency=None, models=None, description=None):
        if settings.deflection_source not in DEFLECTION_SOURCES:
            raise ValueError(f'deflection_source must be one of {DEFLECTION_SOURCES}')
        n = arm.n_joints
        self.arm, self.settings = arm, settings  # reconfigure compares the joint names
        self._stale_ns = seconds_to_ns(settings.stale_timeout)
        self.description, self._held_pose = description, np.zeros(n)   # (the last finite pose)
        #: the topic the URDF is awaited on ('' none): every joint STALE until it comes
        self.awaiting_description = settings.awaited_topic
        self.reconfigure(arm, classifier, joint_scale, description=description)
        self.counts = InputCounts()
        self.layouts = Layouts(arm.joint_names, self.counts)
        max_gap_ns = seconds_to_ns(settings.max_sample_gap)
        self._dual_encoder = settings.deflection_source == 'dual_encoder'
        self.admission = JointStateAdmission(
            self.layouts, self.counts, max_gap_ns, seconds_to_ns(settings.frozen_timeout),
            settings.deflection_source == 'torque_sensor')
        self._motor_states = MotorStateHistory(n, self.layouts, self.counts, max_gap_ns,
                                               seconds_to_ns(settings.motor_state_max_age))
        #: the AccelerationEstimator (``sample_interval_s``: the joint states' typical interval)
        self.estimator = AccelerationEstimator(n, seconds_to_ns(settings.estimation_window),
                                               settings.estimation_polyorder)
        self._state = PerJointState(n)
        self._pending = NO_ROWS                  # admitted joint states not used yet
        self._last_ready = NEVER
        self._nothing = no_assessments(n)
        #: stamp and arrival of the first joint state used [ns] (None before): they relate the
        #: stamps' clock to the receive clock
        self.first_stamp_ns = self.first_arrival_ns = None
        #: the VibrationFeed (its ``pose_modes``: the model's mode at the pose, with a URDF)
        self.vibration_feed = VibrationFeed(vibration, arm, settings.deflection_source,
                                            self._stale_ns, model_frequency, models, description)

    @classmethod
    def from_values(cls, values):
        """Build a monitor from validated parameter values (raises ParameterError)."""
        values, description = with_description(values)
        vibration = VibrationSettings.from_values(values)
        modes, _ = analyze_values(values) if vibration.enabled else (None, ())
        models = None
        if modes is not None:
            robot = ModelParams.from_values(values)
            models = tuple(FlexibleJointArm(with_payload(robot, attached))
                           for attached in (False, True))
        return cls(ArmParams.from_values(values), StabilityClassifier.from_params(values),
                   MonitorSettings.from_values(values), joint_scale(values),
                   vibration if vibration.enabled else None,
                   None if modes is None else modes.natural_frequency / (2 * np.pi), models,
                   description)

    def keep_vibration_signal(self):
        """Keep the vibration signal for ``vibration.drain_signal()`` (the analyser's figure)."""
        self.vibration_feed.keep_signal()

    @property
    def vibration_settings(self):
        """Return the VibrationSettings, None when vibration monitoring is off."""
        return self.vibration_feed.settings

    @property
    def vibration(self):
        """Return the VibrationMonitor, or None (disabled; ``model``: before the first use)."""
        return self.vibration_feed.monitor

    @property
    def received(self):
        """Return the messages received per topic, ``{'joint_states': k, 'motor_states': k}``."""
        return self.counts.received

    @property
    def accepted(self):
        """Return the messages accepted per topic."""
        return self.counts.accepted

    @property
    def rejected(self):
        """Return how many messages were dropped or skipped, per reason."""
        return self.counts.rejected

    @property
    def pairings(self):
        """Return how dual-encoder joint states found their motor state (PAIRINGS)."""
        return self.counts.pairings

    @property
    def unpublished_fields(self):
        """Return the joint-state fields carried as NaN only, in words (see admission)."""
        return self.admission.unpublished()

    @property
    def window_advice(self):
        """Return a WindowAdvice while the window holds too few samples for the fit, or None."""
        return self.estimator.advice

    @property
    def newest_stamp_ns(self):
        """Return the stamp of the newest joint state used [ns], -1 before the first."""
        return self._state.newest_stamp

    @property
    def estimator_restarts(self):
        """Return how often the estimator restarted (gaps, stamps jumping back)."""
        return self.estimator.restarts

    @property
    def awaiting_motor_states(self):
        """Return whether dual-encoder joint states were accepted and no motor state yet."""
        return (self._dual_encoder and self._motor_states.first_arrival is None
                and self.accepted['joint_states'] > 0)

    @property
    def pending(self):
        """Return the number of joint states waiting for their motor state."""
        return self._pending.stamp.size

    def reconfigure(self, arm, classifier, joint_scale=None, model_frequency=None,
                    description=None):
        """Swap what needs no new estimator state (payload, fuzzy design; None: as before)."""
        if arm.joint_names != self.arm.joint_names:
            raise ValueError('joint_names cannot change at runtime')
        source = self.settings.deflection_source
        if source in STIFFNESS_SOURCES and arm.joint_stiffness is None:
            raise ParameterError('joint_stiffness', f'missing; deflection_source {source} '
                                 'needs it (one positive value per joint [N m/rad])')
        self.arm, self.classifier = arm, classifier
        scale = joint_scale if joint_scale is not None else (np.ones(arm.n_joints),) * 3
        if description is not None:
            self.description = description
        self._grader = Grader(arm, classifier, scale, self._stale_ns, source,
                              self.description, self.settings.deflection_includes_gravity,
                              bool(self.awaiting_description))
        if hasattr(self, 'vibration_feed'):
            self.vibration_feed.reconfigure(arm, model_frequency, description)

    def process(self, joint_states=None, motor_states=None, now_ns=None, assess_each=False,
                assess_at=(), command_states=None):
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
        command_states : Messages, optional
            Commands (``command_topic``), for the cause of an oscillation: kept by the
            vibration monitor, from the ``vibration.command_field`` of each message.

        Returns
        -------
        Assessments
            In time order: one per joint state used (``assess_each``) and one per
            ``assess_at``, an assessment at an instant coming after the joint states used by
            then.

        """
        if motor_states is not None and self._dual_encoder:
            self._motor_states.add(motor_states)
        elif motor_states is not None:
            self.received['motor_states'] += motor_states.arrival_ns.size
        if command_states is not None:
            self.vibration_feed.add_commands(self.layouts, self.counts, command_states)
        if joint_states is not None:
            block = self.admission.admit(joint_states)
            if block is not None:
                self._pending = (block if not self._pending.stamp.size
                                 else JointStateRows.concat([self._pending, block]))
        assess_at = np.asarray(assess_at, dtype=np.int64)
        used = 0
        if self._pending.stamp.size:
            if self._dual_encoder:
                used, ready, partner, exact = self._motor_states.pair(self._pending, now_ns,
                                                                      self._last_ready)
            else:                                   # no partners to find
                used, ready, partner, exact = (self._pending.stamp.size,
                                               self._pending.arrival.copy(), None, None)
        if used:
            rows = self._pending.take(slice(0, used))
            self._pending = self._pending.take(slice(used, None))
            result = self._use(rows, ready, partner, exact, assess_each, assess_at)
        elif assess_at.size:
            result = self._grade(None, np.full(assess_at.size, len(self.estimator) - 1),
                                 assess_at, np.ones(assess_at.size, dtype=bool))
        else:
            result = self._nothing
        self._motor_states.trim(now_ns, int(self._pending.arrival[0])
                                if self._pending.stamp.size else None)
        return result

    def assess(self, now_ns):
        """Grade every joint at ``now_ns`` from the data used so far; Assessments with K = 1."""
        return self.process(now_ns=now_ns, assess_at=[now_ns])

    def _deflection_angles(self, rows, partner, exact, normal):
        """Return beta (u, n) [rad] of used rows (None: ``model``); count the pairings."""
        source = self.settings.deflection_source
        if source == 'torque_sensor':
            return rows.effort / self.arm.joint_stiffness
        if source == 'model':
            return None                            # from the acceleration, per assessment
        return self._motor_states.deflection_angles(rows, partner, exact, normal)

    def _use(self, rows, ready, partner, exact, assess_each, assess_at):
        normal = np.isnan(rows.frozen_for)
        beta = self._deflection_angles(rows, partner, exact, normal)
        graded = rows.kinematic & normal[:, None]
        if beta is not None:
            graded &= np.isfinite(beta)
        # Estimation: the used, unfrozen joint states, in order.
        first_new = len(self.estimator)
        if normal.any():
            samples = normal if not normal.all() else slice(None)
            if self.first_stamp_ns is None:
                first = np.argmax(normal)
                self.first_stamp_ns = int(rows.stamp[first])
                self.first_arrival_ns = int(rows.arrival[first])
            first_new = self.estimator.append(rows.stamp[samples], rows.velocity[samples],
                                              rows.position[samples], rows.restart[samples])
            self.vibration_feed.feed(rows, beta, samples, ready)
        self._last_ready = int(ready[-1])
        block = BlockState.of(rows, beta, graded, first_new)
        instants = assessment_instants(ready, normal, assess_each, assess_at)
        counts = instants[0] if instants is not None else np.zeros(0, dtype=np.intp)
        # The state at each assessment and after the whole block, in one pass.
        states = block.at(np.append(counts, rows.stamp.size), self._state)
        result = self._nothing
        if counts.size:
            result = self._grade(tuple(v[:-1] for v in states), block.newest_sample(counts),
                                 *instants[1:])
        self._state.move_to(*(v[-1] for v in states))
        if normal.any():
            self.estimator.update_advice(self.admission.newest_has_velocity)
        return result

    def _grade(self, states, newest, nows, requested):
        """
        Grade at ``nows`` (K,) from the per-joint state and the newest sample as of each.

        ``states``: :meth:`BlockState.at`'s five arrays (None: the state after the last
        block); ``newest`` (K,): the history index of the newest sample as of each instant.
        """
        K, n = nows.size, self.arm.n_joints
        if states is None:
            state = self._state
            last_arrival = np.broadcast_to(state.last_valid_arrival, (K, n))
            angle = np.broadcast_to(state.deflection_angle, (K, n))
            frozen_for = np.broadcast_to(state.frozen_for, (K, n))
            stamp_rows = np.full(K, state.newest_stamp)
            sample_arrival = np.full(K, state.newest_arrival)
        else:
            last_arrival, angle, frozen_for, stamp_rows, sample_arrival = states
        alpha, estimated_at = self.estimator.at(newest, sample_arrival)
        pose = None
        if self.description is not None:
            *pose, self._held_pose = pose_of(self.estimator.history, newest, self._held_pose)
        return self._grader.grade(nows, last_arrival, angle, frozen_for, stamp_rows, alpha,
                                  estimated_at, requested, pose)


def acceleration_note(monitor, mode_hz, window_s, polyorder):
    """
    Return :func:`~.assessments.acceleration_band_note` for a monitor's stream, or None.

    ``mode_hz`` (n,) the model's modes [Hz] (None: no model); ``window_s``, ``polyorder`` the
    ``estimation_*`` in force. None too before the rate is seen: the advice depends on it.
    """
    interval_s = monitor.estimator.sample_interval_s
    if mode_hz is None or not interval_s:
        return None
    return acceleration_band_note(monitor.arm.joint_names, mode_hz, window_s, polyorder,
                                  monitor.admission.newest_has_velocity, interval_s)
