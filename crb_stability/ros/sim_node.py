"""
sim_node: integrates armature voltages through the flexible-joint model, publishes joint states.

Publishes (relative names, so ``--ros-args -r __ns:=/arm3`` moves them):

- ``joint_states`` (sensor_msgs/JointState): link angle gamma+beta [rad], link speed [rad/s],
  spring torque S beta [N m].
- ``motor_states`` (sensor_msgs/JointState): motor-side angle gamma [rad], speed [rad/s], motor
  torque T [N m].
- ``applied_voltages`` (sensor_msgs/JointState): the armature voltage applied over the step
  [V] in ``effort`` (position and velocity empty): the command, for the cause of an
  oscillation (monitor_node's ``command_topic``).

Subscribes ``motor_voltages`` (std_msgs/Float64MultiArray, one voltage per joint [V]); a fresh
command overrides the built-in profile, which takes over again after ``command_timeout``.

With ``robot_description`` (or ``robot_description_topic``) it is the **twin of the URDF arm**
(:mod:`crb_stability.model.twin`): Spong's flexible-joint model on the URDF's rigid-body
dynamics under gravity, the payload on ``tool_frame``. It starts at rest at
``initial_position``, which its joint controller holds until ``joint_commands``
(sensor_msgs/JointState, positions by name; a NaN keeps the joint's target) set another; the
voltage profile (or ``motor_voltages``) adds on top. ``effort`` of ``joint_states`` is then the
spring's torque on the link S(theta - q), ros2_control's sign.

Every ``diagnostics_period`` its own status goes to ``/diagnostics`` (``sim_node: input``):
commands received, accepted and rejected per reason, joint-limit warnings, skipped steps,
samples with a saturated voltage.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .description_source import DescriptionSource
from .node_support import (declare_parameters, main_for, QOS_OVERRIDES, status_prefix,
                           ValidatedParameters)
from ..errors import excerpt
from ..model import FlexibleJointArm, voltage_profile
from ..monitor.urdf_arm import arm_description
from ..params import (default_params_path, DESCRIPTION_SPECS, NODE_SPECS, ROBOT_SPECS,
                      RobotParams, SIM_SPECS)

WARN_THROTTLE_S = 5.0
#: Reasons a motor_voltages command is rejected (counted per reason on /diagnostics).
COMMAND_REJECTIONS = ('length_mismatch', 'non_finite')
#: Reasons a joint_commands message is rejected (counted per reason on /diagnostics).
JOINT_COMMAND_REJECTIONS = ('no_twin', 'length_mismatch', 'unknown_joint', 'outside_limits')
#: What a rejected joint_commands message lacked, per reason.
JOINT_COMMAND_HELP = {
    'no_twin': 'joint positions are followed only by the twin of a URDF arm with '
               'joint_controller (robot_description)',
    'length_mismatch': 'one position per name',
    'unknown_joint': 'names among joint_names',
    'outside_limits': 'positions within position_lower_limit and position_upper_limit',
}
#: The URDF arm's parameters that sim_node takes (the monitor's grading ones it has not).
TWIN_DESCRIPTION_SPECS = tuple(spec for spec in DESCRIPTION_SPECS
                               if spec.name != 'deflection_includes_gravity')
#: Most model steps integrated in one timer callback; a longer stall skips ahead instead.
MAX_CATCH_UP_STEPS = 1000


class SimNode(Node):
    """Flexible-joint arm simulator; see the module docstring for its interface."""

    NODE_NAME = 'sim_node'

    def __init__(self, **node_options):
        super().__init__(self.NODE_NAME, **node_options)
        specs = ROBOT_SPECS + SIM_SPECS + TWIN_DESCRIPTION_SPECS + NODE_SPECS
        defaults_path = default_params_path()
        values = declare_parameters(self, specs)
        self._params = ValidatedParameters(self, specs, values, self._apply,
                                           check=arm_of)
        self._names = list(values['joint_names'])
        n = len(self._names)
        self._arm = self._state = None
        self._substeps, self._twin_key = 1, None
        self._command = None            # (receive time, voltages)
        self.commands = {'received': 0, 'accepted': 0}
        self.rejected_commands = dict.fromkeys(COMMAND_REJECTIONS, 0)
        self.joint_commands = {'received': 0, 'accepted': 0}
        self.rejected_joint_commands = dict.fromkeys(JOINT_COMMAND_REJECTIONS, 0)
        self.saturated_samples = self._saturated_reported = 0
        self.limit_violations = 0
        self.skipped_steps = 0
        self.published_states = 0
        self._rng = np.random.default_rng(None if values['noise_seed'] < 0
                                          else values['noise_seed'])
        publish = (lambda kind, topic: self.create_publisher(
            kind, topic, 10, qos_overriding_options=QOS_OVERRIDES))
        self._joint_pub = publish(JointState, 'joint_states')
        self._motor_pub = publish(JointState, 'motor_states')
        self._voltage_pub = publish(JointState, 'applied_voltages')
        # Raw, converted in the callback: a Ctrl-C during rclpy's own conversion is lost (view.py).
        self.create_subscription(Float64MultiArray, 'motor_voltages', self._on_voltages, 10,
                                 raw=True, qos_overriding_options=QOS_OVERRIDES)
        self.create_subscription(JointState, 'joint_commands', self._on_joint_command, 10,
                                 raw=True, qos_overriding_options=QOS_OVERRIDES)
        self._diagnostics_pub = publish(DiagnosticArray, '/diagnostics')
        self._diagnostics_timer = None
        self._timer = None
        self._dt = None
        self._model_time_offset = 0.0
        self._apply(values)
        self._params.retype_declared(self)
        if values['robot_description_topic']:        # the subscription keeps the source alive
            DescriptionSource(self, values['robot_description_topic'])
        self.get_logger().info(
            f"simulating {n} joints of {values['robot_model']} at {values['rate_hz']:g} Hz, "
            f"profile '{values['voltage_profile']}'; defaults from {defaults_path}")

    def _apply(self, values):
        """Take validated parameter values into effect (at start and after set_parameters)."""
        former = self._arm
        self._robot, self._arm = arm_of(values)
        dt = 1.0 / values['rate_hz']
        if self._arm is None:
            self.get_logger().info('waiting for robot_description on '
                                   f"{values['robot_description_topic']}")
        elif not self._twin():
            self._arm.discretize(dt)
            if not isinstance(former, FlexibleJointArm):    # first, or after a twin's (4, n)
                self._state = np.zeros((len(self._names), 4))
        else:
            self._take_twin(former, values, dt)
        if dt != self._dt:
            # Model time is locked to the node clock: step k holds at origin + k dt.
            if self._dt is not None:
                self._model_time_offset += self._steps * self._dt
            self._dt = dt
            self._origin = self.get_clock().now()
            self._steps = 0
            if self._timer is not None:
                self.destroy_timer(self._timer)
            self._timer = self.create_timer(dt, self._tick)
        if self._diagnostics_timer is not None:
            self.destroy_timer(self._diagnostics_timer)
        self._diagnostics_timer = self.create_timer(values['diagnostics_period'],
                                                    self._publish_diagnostics)

    def _on_voltages(self, raw):
        self.commands['received'] += 1
        data = np.asarray(deserialize_message(raw, Float64MultiArray).data, dtype=float)
        n = self._robot.n_joints
        reason = ('length_mismatch' if data.shape != (n,) else
                  'non_finite' if not np.all(np.isfinite(data)) else None)
        if reason is not None:
            self.rejected_commands[reason] += 1
            self.get_logger().warn(
                f'rejected motor_voltages command ({reason}, {self.rejected_commands[reason]} so '
                f'far): expected {n} finite values [V], got {data.size} '
                f'({excerpt(data[:n + 1].tolist())})', throttle_duration_sec=WARN_THROTTLE_S)
            return
        self.commands['accepted'] += 1
        vmax = self._robot.armature_voltage_max
        self._command = (self.get_clock().now(), np.clip(data, -vmax, vmax))

    def _twin(self):
        """Return whether the arm integrated is a URDF arm's twin (not the paper's model)."""
        return self._arm is not None and not isinstance(self._arm, FlexibleJointArm)

    def _take_twin(self, former, values, dt):
        """Start a new twin at rest at initial_position; the same arm again goes on as it is."""
        arm, start = self._arm, np.asarray(values['initial_position'], dtype=float)
        key = (values['robot_description'], tuple(start), values['joint_controller'])
        if self._twin_key == key and former is not None:
            if arm.gains is not None and former.target is not None:
                arm.hold(former.target)           # a payload changed: it sags and rings
        else:
            self._state = arm.rest_state(start)
        self._twin_key = key
        self._substeps = values['integration_substeps'] or arm.substeps(start, dt)
        frequencies, ratios = arm.modes(start)
        ringing = ', '.join(f'{f:.3g}' for f, z in zip(frequencies, ratios) if z < 0.2)
        self.get_logger().info(
            f'the twin of the URDF arm: {arm.n_joints} joints, {self._substeps} RK4 steps per '
            f'sample ({dt / self._substeps * 1e3:.3g} ms), '
            + ('holding initial_position' if arm.gains is not None else 'no joint controller')
            + f'; its modes there with damping ratio < 0.2: {ringing or "none"} Hz')

    def _saturation(self, applied, saturated):
        """Count and warn a sample whose voltage the armature limit clamped; return ``applied``."""
        if saturated.any():
            self.saturated_samples += 1
            self.get_logger().warn(
                f'armature voltage saturated at +/-{self._robot.armature_voltage_max:g} V on '
                + ', '.join(np.asarray(self._names)[saturated])
                + f' ({self.saturated_samples} samples so far)',
                throttle_duration_sec=WARN_THROTTLE_S)
        return applied

    def _on_joint_command(self, raw):
        self.joint_commands['received'] += 1
        reason, target = self._joint_target(deserialize_message(raw, JointState))
        if reason is not None:
            self.rejected_joint_commands[reason] += 1
            self.get_logger().warn(
                f'rejected joint_commands ({reason}, {self.rejected_joint_commands[reason]} so '
                f'far): {JOINT_COMMAND_HELP[reason]}', throttle_duration_sec=WARN_THROTTLE_S)
            return
        self.joint_commands['accepted'] += 1
        self._arm.hold(target)

    def _joint_target(self, message):
        """Return (rejection reason or None, the target pose (n,) [rad]) of a joint command."""
        if not self._twin() or self._arm.gains is None:
            return 'no_twin', None
        positions = np.asarray(message.position, dtype=float)
        if len(message.name) != positions.size:
            return 'length_mismatch', None
        index = {name: i for i, name in enumerate(self._names)}
        if any(name not in index for name in message.name):
            return 'unknown_joint', None
        target = self._arm.target.copy()
        chosen = np.array([index[name] for name in message.name], dtype=int)
        finite = np.isfinite(positions)
        target[chosen[finite]] = positions[finite]
        robot = self._robot
        if np.any((target < robot.position_lower_limit) | (target > robot.position_upper_limit)):
            return 'outside_limits', None
        return None, target

    def _voltage(self, now, model_time):
        values = self._params.values
        if self._command is not None:
            received, voltages = self._command
            if now - received <= Duration(seconds=values['command_timeout']):
                return voltages
            self._command = None
        return voltage_profile(
            values['voltage_profile'], model_time, values['voltage_amplitude'],
            self._robot.armature_voltage_max, values['voltage_frequency'],
            values['chirp_end_frequency'], values['chirp_duration'], values['step_time'])

    def _tick(self):
        now = self.get_clock().now()
        if now < self._origin:          # the clock went back (e.g. a sim-time restart)
            self._origin, self._steps = now, 0
        due = int((now - self._origin).nanoseconds // round(self._dt * 1e9))
        behind = due - self._steps
        if behind <= 0 or self._arm is None:      # (no arm: a URDF awaited on its topic)
            return
        if behind > MAX_CATCH_UP_STEPS:
            self.skipped_steps += behind - 1
            self.get_logger().warn(f'stalled for {behind} steps; skipping ahead',
                                   throttle_duration_sec=WARN_THROTTLE_S)
            self._steps = due - 1
            behind = 1
        # Every step due is published, stamped when it holds: a late tick catches up with a
        # burst of the states it owes, none is dropped.
        for _ in range(behind):
            voltage = self._voltage(now, self._model_time_offset + self._steps * self._dt)
            if self._twin():
                self._state = self._arm.step(self._state, voltage, self._dt, self._substeps)
                voltage = self._saturation(*self._arm.applied_voltage(self._state, voltage))
            else:
                self._state = self._arm.step(self._state, voltage, self._dt)
            self._steps += 1
            stamp = self._origin + Duration(nanoseconds=round(self._steps * self._dt * 1e9))
            self._publish(stamp, voltage)
            self.published_states += 1

    def _publish(self, stamp, voltage):
        out = self._arm.outputs(self._state, voltage)
        robot = self._robot
        outside = ((out.link_position < robot.position_lower_limit)
                   | (out.link_position > robot.position_upper_limit))
        if outside.any():
            self.limit_violations += 1
            self.get_logger().warn(
                'link position outside the joint limits for '
                + ', '.join(np.asarray(self._names)[outside])
                + ' (the model has no end stops)', throttle_duration_sec=WARN_THROTTLE_S)
        noise_std = self._params.values['sensor_noise_std']
        n = robot.n_joints
        if noise_std > 0.0:
            noise = self._rng.normal(0.0, noise_std, size=(4, n))
        else:
            noise = np.zeros((4, n))
        stamp_msg = stamp.to_msg()
        self._motor_pub.publish(self._message(stamp_msg, out.motor_position + noise[2],
                                              out.motor_velocity + noise[3], out.motor_torque))
        self._joint_pub.publish(self._message(stamp_msg, out.link_position + noise[0],
                                              out.link_velocity + noise[1], out.spring_torque))
        applied = JointState(name=self._names, effort=np.asarray(voltage, dtype=float).tolist())
        applied.header.stamp = stamp_msg
        self._voltage_pub.publish(applied)

    def _message(self, stamp_msg, position, velocity, effort):
        msg = JointState(name=self._names, position=position.tolist(),
                         velocity=velocity.tolist(), effort=effort.tolist())
        msg.header.stamp = stamp_msg
        return msg

    def _publish_diagnostics(self):
        """Publish the node's own status: commands received, rejected by reason, stalls."""
        rejected = (sum(self.rejected_commands.values())
                    + sum(self.rejected_joint_commands.values()))
        saturated = self.saturated_samples - self._saturated_reported
        self._saturated_reported = self.saturated_samples
        message = (f'{rejected} commands rejected' if rejected else 'all commands valid') + (
            f'; the voltage saturated in {saturated} samples' if saturated else '')
        status = DiagnosticStatus(
            name=status_prefix(self, self._params.values['diagnostic_updater.use_fqn'])
            + 'input', hardware_id=self.get_name(),
            level=DiagnosticStatus.WARN if rejected or saturated else DiagnosticStatus.OK,
            message=message)
        counts = {f'{k}_commands': v for k, v in self.commands.items()}
        counts.update({f'rejected_{k}': v for k, v in self.rejected_commands.items()})
        counts.update({f'{k}_joint_commands': v for k, v in self.joint_commands.items()})
        counts.update({f'rejected_joint_commands_{k}': v
                       for k, v in self.rejected_joint_commands.items()})
        counts.update(saturated_samples=self.saturated_samples)
        counts.update(limit_violations=self.limit_violations, skipped_steps=self.skipped_steps,
                      model_steps=self._steps, published_states=self.published_states)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in counts.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(array)


def arm_of(values):
    """
    Return (RobotParams, the arm to integrate) of validated parameter ``values``.

    The twin of ``robot_description`` (:func:`crb_stability.model.twin.twin_of`); None while
    one is awaited on ``robot_description_topic``; else the paper's FlexibleJointArm.
    """
    robot = RobotParams.from_values(values)
    description = arm_description(values)
    if description is not None:
        from ..model.twin import twin_of       # Pinocchio's arm: loaded where first needed
        return robot, twin_of(values, description)
    if values['robot_description_topic']:
        return robot, None
    return robot, FlexibleJointArm(robot)


main = main_for(SimNode)

if __name__ == '__main__':
    main()
