"""
monitor_node: grades the stability of every joint and publishes it as diagnostics.

Subscribes (relative names, best-effort QoS so that reliable and best-effort publishers both
match): ``joint_states`` and, for dual-encoder deflection, ``motor_states``
(sensor_msgs/JointState), taken serialized and decoded in bulk (:mod:`crb_stability.serde`).

Publishes ``stability`` (diagnostic_msgs/DiagnosticArray), one DiagnosticStatus per joint
(:mod:`crb_stability.monitor.statuses`), and with each array, while something subscribes to
it, ``stability_scores`` (std_msgs/Float64MultiArray, one score per joint in ``joint_names``
order, NaN when STALE);
``header.stamp`` of ``stability`` is the stamp of the newest joint state used. Every
``diagnostics_period`` the same statuses (names prefixed with the node's name, as
diagnostic_updater does), with each joint's modes (:mod:`crb_stability.model.lyapunov`: natural
frequency, damping ratio, decay rates; ERROR where the model is not asymptotically stable) when
the model's parameters are set, and a status of the node's own input go to ``/diagnostics``.

With ``robot_description_topic`` it takes the arm's URDF from that topic
(:mod:`.description_source`): every joint is STALE until it comes.

The node only translates: messages, parameters and timers in, :class:`StabilityMonitor` (the
same core the offline analyser runs) does the rest.
"""

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .description_source import DescriptionSource
from .lean_executor import batched, unbatched
from .node_support import (declare_parameters, main_for, QOS_OVERRIDES, status_prefix,
                           ValidatedParameters)
from ..fuzzy import design_provenance
from ..model import analyze_values, at_pose
from ..monitor import (acceleration_note, as_faults, IGNORED, ignored_names_note, input_status,
                       joint_scale, joint_statuses, levels_in_force, Messages,
                       MONITOR_PARAMETERS, stability_array, stability_scores, StabilityMonitor,
                       stale_hints, watchdog_period_ns, with_description, with_modal_analysis)
from ..params import seconds_to_ns
from ..serde import encode_diagnostic_array, JointStateDecoder, STALE
from ..vibration import vibration_array, vibration_frequencies, vibration_statuses

WARN_THROTTLE_S = 5.0
#: Queue depth of the publishers (a block's arrays go out at once: a 20 ms hold at 1 kHz
#: makes about 25).
QUEUE_DEPTH = 100
#: Queue depth of the input subscriptions: a block taken every HOLD_S or ``input_hold`` (at
#: most 50 ms) holds at most this many per topic (4 kHz for 50 ms: 200, and the block's time).
INPUT_QUEUE_DEPTH = 500
#: With stability_rate_hz > 0, messages coalesce this long before being taken as one batch.
HOLD_S = 0.02
#: With stability_rate_hz 0 and joint states faster than this, they coalesce for ``input_hold``
#: (one wake-up and one block for a few: what makes 1 kHz affordable; latency + at most that).
FAST_INPUT_HZ = 250.0


def optional_inputs(values):
    """
    Return whether monitor_node takes ``motor_states`` and the command topic under ``values``.

    ``motor_states`` only when the deflection comes from them (each message costs a wake-up);
    the command only while vibration is monitored (``command_topic`` is read-only).
    """
    return (values['deflection_source'] == 'dual_encoder',
            bool(values['command_topic']) and values['vibration.enabled'])


def report_description(logger, monitor, previous):
    """Log the arm taken from a new URDF: the joints, what is locked, what weighs nothing."""
    description = monitor.description
    if description is None or (previous is not None and previous.settings.robot_description
                               == monitor.settings.robot_description):
        return
    lengths = ', '.join(f'{length:.4g}' for length in description.link_length)
    logger.info(f'robot_description: {len(description.joint_names)} joints, tool frame '
                f'{description.tool_frame}, link lengths {lengths} m'
                + (f'; locked at 0: {", ".join(description.locked_joints)}'
                   if description.locked_joints else ''))
    if description.light_links:
        logger.warning(f'robot_description: {", ".join(description.light_links)} in the '
                       'moving chain have no <inertial>, or less than 1 g: their share of '
                       'the moment of inertia is nil')


class MonitorNode(Node):
    """Stability monitor; see the module docstring for its interface."""

    NODE_NAME = 'monitor_node'

    def __init__(self, **node_options):
        super().__init__(self.NODE_NAME, **node_options)
        values = declare_parameters(self, MONITOR_PARAMETERS)
        self._params = ValidatedParameters(self, MONITOR_PARAMETERS, values, self._apply,
                                           check=StabilityMonitor.from_values)
        self._names = tuple(values['joint_names'])
        self._prefix = None                       # 'node: ' (diagnostic_updater.use_fqn)
        self._monitor = None
        self._decoders = {topic: JointStateDecoder()
                          for topic in ('joint_states', 'motor_states', 'command_states')}
        self._rate_window = None
        self._input_rate_hz = 0.0                 # as of the last input status [Hz]
        self._last_publish = None
        self._advised = False
        self._acceleration_note = None      # the acceleration band advice last logged
        self._ignored_said = 0          # names not in joint_names logged so far
        self._sensor_qos = QoSProfile(depth=INPUT_QUEUE_DEPTH, history=HistoryPolicy.KEEP_LAST,
                                      reliability=ReliabilityPolicy.BEST_EFFORT)
        self._joint_subscription = self.create_subscription(
            JointState, 'joint_states', self._on_joint_state, self._sensor_qos, raw=True,
            qos_overriding_options=QOS_OVERRIDES)
        # The motor states; the command (command_topic, read-only): an oscillation's cause.
        self._motor_subscription = self._command_subscription = self._last_vibration = None
        publish = (lambda kind, topic, depth: self.create_publisher(
            kind, topic, depth, qos_overriding_options=QOS_OVERRIDES))
        self._stability_pub = publish(DiagnosticArray, 'stability', QUEUE_DEPTH)
        self._vibration_pub = publish(DiagnosticArray, 'vibration', QUEUE_DEPTH)
        self._frequencies_pub = publish(Float64MultiArray, 'vibration_frequencies', QUEUE_DEPTH)
        self._scores_pub = publish(Float64MultiArray, 'stability_scores', QUEUE_DEPTH)
        self._diagnostics_pub = publish(DiagnosticArray, '/diagnostics', 10)
        # Messages from an executor other than the lean one (callbacks), waiting for _drain.
        self._pending = {'joint_states': [], 'motor_states': [], 'command_states': []}
        self._drain_timer, self._drain_ns = None, None
        self._rate_timer = self._watchdog = self._diagnostics_timer = None
        self._modes, self._modes_missing = None, None
        self._apply(values)
        self._params.retype_declared(self)
        if values['robot_description_topic']:        # the subscription keeps the source alive
            DescriptionSource(self, values['robot_description_topic'])
        self.get_logger().info(
            f'monitoring {len(self._names)} joints of {values["robot_model"]}, '
            '/stability ' + (f'at {values["stability_rate_hz"]:g} Hz'
                             if values['stability_rate_hz'] > 0 else 'after every joint state')
            + f', deflection from {values["deflection_source"]}, design: '
            f'{self.design["source"]}')

    def _now_ns(self):
        return self.get_clock().now().nanoseconds

    def _apply(self, values):
        """Take validated parameter values into effect (at start and after set_parameters)."""
        #: where the fuzzy design in use comes from (crb_stability.fuzzy.design_provenance)
        self.design = design_provenance(values)
        self._prefix = status_prefix(self, values['diagnostic_updater.use_fqn'])
        self._hardware_id = values['hardware_id'] or values['robot_model']
        self._levels = levels_in_force(values['diagnostics_levels'], self.design['kind'])
        if self._monitor is not None:
            self._drain()                             # what waits, under the settings it came in
        self._report_modes(with_description(values)[0])     # a URDF's inertias, not Table 5's
        monitor = StabilityMonitor.from_values(values)
        if (self._monitor is None or monitor.settings != self._monitor.settings
                or monitor.vibration_settings != self._monitor.vibration_settings):
            report_description(self.get_logger(), monitor, self._monitor)
            self._monitor = monitor                   # new estimator windows: start afresh
        else:
            self._monitor.reconfigure(monitor.arm, monitor.classifier, joint_scale(values),
                                      self._model_frequency(), monitor.description)
        dual_encoder, wants_command = optional_inputs(values)
        if dual_encoder and self._motor_subscription is None:
            self._motor_subscription = self.create_subscription(
                JointState, 'motor_states', self._on_motor_state, self._sensor_qos, raw=True,
                qos_overriding_options=QOS_OVERRIDES)
        elif not dual_encoder and self._motor_subscription is not None:
            unbatched(self, [self._motor_subscription])
            self.destroy_subscription(self._motor_subscription)
            self._motor_subscription = None
        if wants_command and self._command_subscription is None:
            self._command_subscription = self.create_subscription(
                JointState, values['command_topic'], self._on_command_state, self._sensor_qos,
                raw=True, qos_overriding_options=QOS_OVERRIDES)
        elif not wants_command and self._command_subscription is not None:
            unbatched(self, [self._command_subscription])
            self.destroy_subscription(self._command_subscription)
            self._command_subscription = None
        # Each wake-up takes every waiting message (coalesced over HOLD_S with a rate).
        inputs = [subscription for subscription in (
            self._joint_subscription, self._motor_subscription, self._command_subscription)
            if subscription is not None]
        hold_s = self._hold_s()
        self._batches = batched(self, inputs, self._on_batch, hold_s)
        self._set_drain(hold_s)
        for timer in (self._rate_timer, self._watchdog, self._diagnostics_timer):
            if timer is not None:
                self.destroy_timer(timer)
        rate = values['stability_rate_hz']
        self._rate_timer = self.create_timer(1.0 / rate, self._publish_now) if rate > 0 else None
        # Keeps /stability coming (and STALE visible) when no joint states drive it.
        self._watch_period_ns = watchdog_period_ns(values['stale_timeout'])
        self._watchdog = self.create_timer(self._watch_period_ns * 1e-9, self._watch)
        self._diagnostics_timer = self.create_timer(values['diagnostics_period'],
                                                    self._publish_diagnostics)

    def _model_frequency(self):
        """Return the model's flexible mode per joint [Hz], or None without the model."""
        return None if self._modes is None else self._modes.natural_frequency / (2 * np.pi)

    def _report_modes(self, values):
        """(Re)compute the modal analysis for the inertia case in force; log what changes."""
        self._modes, missing = analyze_values(values)
        if missing and missing != self._modes_missing:
            self.get_logger().info('no modal analysis on /diagnostics: needs '
                                   + ', '.join(missing))
        self._modes_missing = missing
        for name, reason in zip(values['joint_names'], self._modes.reason if self._modes
                                else ()):
            if reason:
                self.get_logger().error(f'{name}: model {reason}')

    def _hold_s(self):
        """Return how long input messages coalesce before they are taken (HOLD_S, input_hold)."""
        if self._params.values['stability_rate_hz'] > 0:
            return HOLD_S
        return (self._params.values['input_hold'] if self._input_rate_hz > FAST_INPUT_HZ
                else 0.0)

    def _warn_rejected(self, before):
        for reason, count in self._monitor.rejected.items():
            if count > before[reason] and reason not in ('no_motor_state',) + IGNORED:
                self.get_logger().warn(
                    f'dropped or skipped input: {reason} ({count} so far)',
                    throttle_duration_sec=WARN_THROTTLE_S)
        # Names joint_names leaves out (a gripper): said once each, as they first come.
        other = list(self._monitor.layouts.other_names)
        if len(other) > self._ignored_said:
            self.get_logger().info(ignored_names_note(other[self._ignored_said:]) + ' (the '
                                   'input status counts their messages)')
            self._ignored_said = len(other)

    def _take(self, joint_states=(), motor_states=(), command_states=()):
        """Feed serialized messages to the core as one block; publish what it assesses."""
        now = self._now_ns()
        blocks = {}
        for topic, data in (('joint_states', joint_states), ('motor_states', motor_states),
                            ('command_states', command_states)):
            if data:
                blocks[topic] = Messages(self._decoders[topic].decode(data),
                                         np.full(len(data), now, dtype=np.int64))
        before = dict(self._monitor.rejected)
        result = self._monitor.process(now_ns=now, assess_each=self._params.values[
            'stability_rate_hz'] == 0, **blocks)
        if self._monitor.rejected != before:
            self._warn_rejected(before)
        self._advise()
        hints = stale_hints(self._monitor)         # once a block, not once an array
        for k in range(len(result)):
            self._publish(result, k, now, hints)
        vibration = self._monitor.vibration
        if vibration is not None:
            estimates = vibration.take()
            for k in range(len(estimates)):
                self._publish_vibration(estimates, k, now)

    def _on_batch(self, batch):
        """Take what the lean executor drained from the input subscriptions."""
        self._take(batch.get(self._joint_subscription, ()),
                   batch.get(self._motor_subscription, ()) if self._motor_subscription
                   else (),
                   batch.get(self._command_subscription, ()) if self._command_subscription
                   else ())

    def _on_command_state(self, data):
        self._queue('command_states', data)

    def _on_joint_state(self, data):
        self._queue('joint_states', data)

    def _on_motor_state(self, data):
        self._queue('motor_states', data)

    def _queue(self, topic, data):
        """
        Take a message another executor delivered: at once, or at the next drain with a hold.

        Any executor but the lean one calls a callback per message; with a hold (as the lean
        executor's batches have) the messages wait in a list that a timer drains as one block.
        The timer is made at the first such message, so the lean executor never wakes for it.
        """
        if self._batches.hold_ns == 0:
            self._take(**{topic: [data]})
            return
        self._pending[topic].append(data)
        if self._drain_timer is None:
            self._drain_ns = self._batches.hold_ns
            self._drain_timer = self.create_timer(self._drain_ns * 1e-9, self._drain)

    def _drain(self):
        """Take every message waiting in the lists as one block."""
        if any(self._pending.values()):
            pending = self._pending
            self._pending = {topic: [] for topic in pending}
            self._take(**pending)

    def _set_drain(self, hold_s):
        """Set the hold of the input messages (both executors' ways); drain what waits."""
        hold_ns = round(hold_s * 1e9)
        if self._drain_timer is not None and hold_ns != self._drain_ns:
            self.destroy_timer(self._drain_timer)
            self._drain_timer = None
            self._drain()
        self._batches.hold_ns = hold_ns

    def _advise(self):
        """Say once, as a warning, when the estimation window is too short for the input."""
        advice = self._monitor.window_advice
        if advice is not None and not self._advised:
            self.get_logger().warn(advice.message(self._params.values['estimation_window']))
        self._advised = advice is not None

    def _advise_band(self):
        """Say once (when it changes) that a model mode lies above the acceleration's band."""
        values = self._params.values
        note = acceleration_note(self._monitor, self._model_frequency(),
                                 values['estimation_window'], values['estimation_polyorder'])
        if note is not None and note != self._acceleration_note:
            self.get_logger().warn(note)
        self._acceleration_note = note

    def _publish(self, assessments, k, now, hints=None):
        values = self._params.values
        self._stability_pub.publish(stability_array(
            assessments, k, self._names, self._hardware_id, self._monitor.window_advice,
            values['estimation_window'], stale_hints(self._monitor) if hints is None else hints))
        if self._scores_pub.get_subscription_count():      # nobody listening: not encoded
            self._scores_pub.publish(stability_scores(assessments, k))
        self._last_publish = now

    def _publish_vibration(self, estimates, k, now, stale=None):
        modes = at_pose(self._modes, self._monitor.vibration_feed.pose_modes)
        self._vibration_pub.publish(vibration_array(estimates, k, self._names, self._hardware_id,
                                                    modes, stale))
        self._frequencies_pub.publish(vibration_frequencies(estimates, k, stale))
        self._last_vibration = now

    def _stale_reasons(self, now):
        """Return per joint why its grade is STALE at ``now`` ('' where it is not)."""
        statuses = joint_statuses(self._monitor.assess(now), 0, self._names, '',
                                  hints=stale_hints(self._monitor))
        return [message if level == STALE else '' for level, _, message, _, _ in statuses]

    def _publish_now(self):
        now = self._now_ns()
        self._publish(self._monitor.assess(now), 0, now)

    def _watch(self):
        now = self._now_ns()
        if self._last_publish is None or now - self._last_publish >= self._watch_period_ns:
            self._publish_now()
        vibration = self._monitor.vibration
        if vibration is not None and vibration.latest is not None:
            # No estimate for a while (no joint state came): the last one, STALE as the grades.
            period = max(self._watch_period_ns, seconds_to_ns(1.0 / vibration.settings.rate_hz))
            if self._last_vibration is None or now - self._last_vibration >= period:
                self._publish_vibration(vibration.latest, 0, now, self._stale_reasons(now))

    def _publish_diagnostics(self):
        values = self._params.values
        now = self._now_ns()
        assessments = self._monitor.assess(now)
        statuses = joint_statuses(assessments, 0, self._names, self._hardware_id,
                                  self._prefix, self._monitor.window_advice,
                                  values['estimation_window'], stale_hints(self._monitor))
        if self._levels == 'faults':
            statuses = as_faults(statuses)
        modes = at_pose(self._modes, self._monitor.vibration_feed.pose_modes)
        if modes is not None:
            statuses = with_modal_analysis(statuses, modes)
        vibration = self._monitor.vibration
        if vibration is not None and vibration.latest is not None:
            statuses += vibration_statuses(vibration.latest, 0, self._names,
                                           self._hardware_id, self._prefix, ' vibration',
                                           modes, self._stale_reasons(now))
        # Accepted joint states per second since the previous input status.
        accepted = self._monitor.accepted['joint_states']
        rate = None
        if self._rate_window is not None:
            then, count = self._rate_window
            rate = (accepted - count) / ((now - then) * 1e-9) if now > then else 0.0
        self._rate_window = (now, accepted)
        if rate is not None:
            self._input_rate_hz = rate
            self._set_drain(self._hold_s())
        statuses.append(input_status(self._monitor, self._prefix + 'input', self.get_name(),
                                     values['estimation_window'], rate))
        self._diagnostics_pub.publish(encode_diagnostic_array(now, statuses))
        self._advise_band()          # at the diagnostics' pace: not on each block's path


main = main_for(MonitorNode)

if __name__ == '__main__':
    main()
