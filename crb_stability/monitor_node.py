"""
monitor_node: grades the stability of every joint and publishes it as diagnostics.

Subscribes (relative names, best-effort QoS so that reliable and best-effort publishers both
match): ``joint_states`` and, for dual-encoder deflection, ``motor_states``
(sensor_msgs/JointState).

Publishes ``stability`` (diagnostic_msgs/DiagnosticArray), one DiagnosticStatus per joint:
level OK / WARN / ERROR for high / medium / low stability, STALE without valid data for
``stale_timeout`` (and before the first); ``values`` grade, score, index, acceleration [m/s^2],
deflection [m], moment_of_inertia [kg m^2]; ``header.stamp`` is the stamp of the newest joint
state used. Every ``diagnostics_period`` the same statuses (names prefixed with the node's name,
as diagnostic_updater does) and a status of the node's own input go to ``/diagnostics``.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from .fuzzy import FUZZY_SPECS, StabilityClassifier
from .monitor import MonitorSettings, REJECTION_REASONS, StabilityMonitor
from .node_support import declare_parameters, main_for, ValidatedParameters
from .params import default_params_path, MONITOR_SPECS, NODE_SPECS, read_params_file, \
    ROBOT_SPECS, RobotParams

WARN_THROTTLE_S = 5.0
VALUE_KEYS = ('grade', 'score', 'index', 'acceleration', 'deflection', 'moment_of_inertia')
LEVEL_OF_GRADE = {'high': DiagnosticStatus.OK, 'medium': DiagnosticStatus.WARN,
                  'low': DiagnosticStatus.ERROR}
SPECS = ROBOT_SPECS + MONITOR_SPECS + NODE_SPECS + FUZZY_SPECS


def _stamp_seconds(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


def build_monitor(values):
    """Return a StabilityMonitor for validated parameter values (raises ParameterError)."""
    return StabilityMonitor(RobotParams.from_values(values),
                            StabilityClassifier.from_params(values),
                            MonitorSettings.from_values(values))


class MonitorNode(Node):
    """Stability monitor; see the module docstring for its interface."""

    NODE_NAME = 'monitor_node'

    def __init__(self, **node_options):
        super().__init__(self.NODE_NAME, **node_options)
        values = declare_parameters(self, SPECS, read_params_file(default_params_path()))
        self._params = ValidatedParameters(self, SPECS, values, self._apply, check=build_monitor)
        self._names = list(values['joint_names'])
        self._monitor = None
        self._newest_stamp_msg = None
        self._rate_window = None
        self._last_publish = None
        self._sensor_qos = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                                      reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, 'joint_states', self._on_joint_state,
                                 self._sensor_qos)
        self._motor_subscription = None
        self._stability_pub = self.create_publisher(DiagnosticArray, 'stability', 10)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._rate_timer = None
        self._watchdog = None
        self._diagnostics_timer = None
        self._apply(values)
        self._stability_set = self._status_set()
        self._diagnostics_set = self._status_set(
            self.get_fully_qualified_name().lstrip('/') + ': ')
        self.get_logger().info(
            f'monitoring {len(self._names)} joints of {values["robot_model"]}, '
            f'/stability at {values["stability_rate_hz"]:g} Hz (0 = per joint state)')

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _apply(self, values):
        """Take validated parameter values into effect (at start and after set_parameters)."""
        monitor = build_monitor(values)
        if self._monitor is None or monitor.settings != self._monitor.settings:
            self._monitor = monitor                   # new estimator windows: start afresh
        else:
            self._monitor.reconfigure(monitor.robot, monitor.classifier)
        # motor_states only when the deflection comes from them: each message costs a wake-up.
        dual_encoder = values['deflection_source'] == 'dual_encoder'
        if dual_encoder and self._motor_subscription is None:
            self._motor_subscription = self.create_subscription(
                JointState, 'motor_states', self._on_motor_state, self._sensor_qos)
        elif not dual_encoder and self._motor_subscription is not None:
            self.destroy_subscription(self._motor_subscription)
            self._motor_subscription = None
        for timer in (self._rate_timer, self._watchdog, self._diagnostics_timer):
            if timer is not None:
                self.destroy_timer(timer)
        rate = values['stability_rate_hz']
        self._rate_timer = self.create_timer(1.0 / rate, self._publish) if rate > 0 else None
        # Keeps /stability coming (and STALE visible) when no joint states drive it.
        self._watch_period = min(0.5, values['stale_timeout'] / 2)
        self._watchdog = self.create_timer(self._watch_period, self._watch)
        self._diagnostics_timer = self.create_timer(values['diagnostics_period'],
                                                    self._publish_diagnostics)

    def _warn_rejected(self, topic, reason):
        self.get_logger().warn(
            f'dropped {topic} message: {reason} ({self._monitor.rejected[reason]} so far)',
            throttle_duration_sec=WARN_THROTTLE_S)

    def _on_joint_state(self, msg):
        now = self._now()
        reason = self._monitor.add_joint_state(
            _stamp_seconds(msg.header.stamp), msg.name, msg.position, msg.velocity, msg.effort,
            now)
        if reason is not None:
            self._warn_rejected('joint_states', reason)
            return
        self._newest_stamp_msg = msg.header.stamp
        if self._params.values['stability_rate_hz'] == 0:
            self._publish(now)

    def _on_motor_state(self, msg):
        reason = self._monitor.add_motor_state(_stamp_seconds(msg.header.stamp), msg.name,
                                               msg.position)
        if reason is not None:
            self._warn_rejected('motor_states', reason)

    def _status_set(self, prefix=''):
        """Return reusable statuses for every joint, their graded and their stale values."""
        hardware_id = self._params.values['robot_model']
        statuses = [DiagnosticStatus(name=prefix + name, hardware_id=hardware_id,
                                     level=DiagnosticStatus.STALE, message='no valid data yet')
                    for name in self._names]
        graded = [[KeyValue(key=key) for key in VALUE_KEYS] for _ in self._names]
        stale = [[KeyValue(key='grade', value='stale')] for _ in self._names]
        for status, values in zip(statuses, stale):
            status.values = values
        return statuses, graded, stale

    def _fill(self, status_set, now):
        """Update a status set from an assessment at ``now``; return its statuses."""
        statuses, graded, stale = status_set
        a = self._monitor.assess(now)
        rows = zip(a.valid.tolist(), a.grade.tolist(), a.score.tolist(), a.index.tolist(),
                   a.acceleration.tolist(), a.deflection.tolist(),
                   a.moment_of_inertia.tolist(), a.age.tolist())
        for j, (status, row) in enumerate(zip(statuses, rows)):
            valid, grade, score, index, acceleration, deflection, inertia, age = row
            if valid:
                status.level = LEVEL_OF_GRADE[grade]
                status.message = f'{grade} stability (score {score:.3f})'
                values = graded[j]
                values[0].value = grade
                values[1].value = repr(score)
                values[2].value = repr(index)
                values[3].value = repr(acceleration)
                values[4].value = repr(deflection)
                values[5].value = repr(inertia)
            else:
                status.level = DiagnosticStatus.STALE
                status.message = ('no valid data yet' if age == float('inf')
                                  else f'no valid data for {age:.2f} s')
                values = stale[j]
            if status.values is not values:
                status.values = values
        return statuses

    def _array(self, statuses):
        array = DiagnosticArray(status=statuses)
        array.header.stamp = (self._newest_stamp_msg if self._newest_stamp_msg is not None
                              else self.get_clock().now().to_msg())
        return array

    def _publish(self, now=None):
        now = self._now() if now is None else now
        # The message objects are reused: publish() serialises them at once.
        self._stability_pub.publish(self._array(self._fill(self._stability_set, now)))
        self._last_publish = now

    def _watch(self):
        if self._last_publish is None or self._now() - self._last_publish >= self._watch_period:
            self._publish()

    def _publish_diagnostics(self):
        prefix = self.get_fully_qualified_name().lstrip('/') + ': '
        statuses = list(self._fill(self._diagnostics_set, self._now()))
        statuses.append(self._input_status(prefix))
        self._diagnostics_pub.publish(self._array(statuses))

    def _input_status(self, prefix):
        monitor = self._monitor
        rejected = sum(monitor.rejected[r] for r in REJECTION_REASONS if r != 'unknown_joint')
        status = DiagnosticStatus(name=prefix + 'input', hardware_id=self._params.values[
            'robot_model'])
        status.level = DiagnosticStatus.WARN if rejected else DiagnosticStatus.OK
        status.message = f'{rejected} messages rejected' if rejected else 'all input valid'
        status.values = [KeyValue(key=f'received_{topic}', value=str(count))
                         for topic, count in monitor.received.items()]
        status.values += [KeyValue(key=f'accepted_{topic}', value=str(count))
                          for topic, count in monitor.accepted.items()]
        status.values += [KeyValue(key=f'rejected_{reason}', value=str(count))
                          for reason, count in monitor.rejected.items()]
        status.values.append(KeyValue(key='estimator_restarts',
                                      value=str(monitor.estimator_restarts)))
        # Accepted joint states per second since the previous input status.
        now = self._now()
        accepted = monitor.accepted['joint_states']
        if self._rate_window is not None:
            then, count = self._rate_window
            rate = (accepted - count) / (now - then) if now > then else 0.0
            status.values.append(KeyValue(key='input_rate_hz', value=repr(rate)))
        self._rate_window = (now, accepted)
        newest = monitor.newest_stamp
        status.values.append(KeyValue(key='last_valid_stamp',
                                      value=repr(newest) if newest == newest else 'none'))
        return status


main = main_for(MonitorNode)

if __name__ == '__main__':
    main()
