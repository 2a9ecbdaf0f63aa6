"""
sim_node: integrates armature voltages through the flexible-joint model, publishes joint states.

Publishes (relative names, so ``--ros-args -r __ns:=/arm3`` moves them):

- ``joint_states`` (sensor_msgs/JointState): link angle gamma+beta [rad], link speed [rad/s],
  spring torque S beta [N m].
- ``motor_states`` (sensor_msgs/JointState): motor-side angle gamma [rad], speed [rad/s], motor
  torque T [N m].

Subscribes ``motor_voltages`` (std_msgs/Float64MultiArray, one voltage per joint [V]); a fresh
command overrides the built-in profile, which takes over again after ``command_timeout``.
"""

import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .dynamics import FlexibleJointArm
from .node_support import declare_parameters, main_for, ValidatedParameters
from .params import default_params_path, read_params_file, ROBOT_SPECS, RobotParams, SIM_SPECS
from .profiles import voltage_profile

WARN_THROTTLE_S = 5.0
#: Most model steps integrated in one timer callback; a longer stall skips ahead instead.
MAX_CATCH_UP_STEPS = 1000


class SimNode(Node):
    """Flexible-joint arm simulator; see the module docstring for its interface."""

    NODE_NAME = 'sim_node'

    def __init__(self, **node_options):
        super().__init__(self.NODE_NAME, **node_options)
        specs = ROBOT_SPECS + SIM_SPECS
        defaults_path = default_params_path()
        values = declare_parameters(self, specs, read_params_file(defaults_path))
        self._robot = RobotParams.from_values(values)
        self._params = ValidatedParameters(self, specs, values, self._apply,
                                           check=RobotParams.from_values)
        self._names = list(self._robot.joint_names)
        n = self._robot.n_joints
        self._state = np.zeros((n, 4))
        self._command = None            # (receive time, voltages)
        self.rejected_commands = 0
        self.limit_violations = 0
        self.skipped_steps = 0
        self._rng = np.random.default_rng(None if values['noise_seed'] < 0
                                          else values['noise_seed'])
        self._joint_pub = self.create_publisher(JointState, 'joint_states', 10)
        self._motor_pub = self.create_publisher(JointState, 'motor_states', 10)
        self.create_subscription(Float64MultiArray, 'motor_voltages', self._on_voltages, 10)
        self._timer = None
        self._dt = None
        self._model_time_offset = 0.0
        self._apply(values)
        self.get_logger().info(
            f"simulating {n} joints of {self._robot.robot_model} at {values['rate_hz']:g} Hz, "
            f"profile '{values['voltage_profile']}'; defaults from {defaults_path}")

    def _apply(self, values):
        """Take validated parameter values into effect (at start and after set_parameters)."""
        self._robot = RobotParams.from_values(values)
        self._arm = FlexibleJointArm(self._robot)
        dt = 1.0 / values['rate_hz']
        self._arm.discretize(dt)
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

    def _on_voltages(self, msg):
        data = np.asarray(msg.data, dtype=float)
        n = self._robot.n_joints
        if data.shape != (n,) or not np.all(np.isfinite(data)):
            self.rejected_commands += 1
            self.get_logger().warn(
                f'rejected motor_voltages command #{self.rejected_commands}: expected {n} finite '
                f'values [V], got {data.size} ({data.tolist()[:n + 1]})',
                throttle_duration_sec=WARN_THROTTLE_S)
            return
        vmax = self._robot.armature_voltage_max
        self._command = (self.get_clock().now(), np.clip(data, -vmax, vmax))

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
        if behind <= 0:
            return
        if behind > MAX_CATCH_UP_STEPS:
            self.skipped_steps += behind - 1
            self.get_logger().warn(f'stalled for {behind} steps; skipping ahead',
                                   throttle_duration_sec=WARN_THROTTLE_S)
            self._steps = due - 1
            behind = 1
        for _ in range(behind):
            voltage = self._voltage(now, self._model_time_offset + self._steps * self._dt)
            self._state = self._arm.step(self._state, voltage, self._dt)
            self._steps += 1
        stamp = (self._origin + Duration(nanoseconds=round(self._steps * self._dt * 1e9)))
        self._publish(stamp, voltage)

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

    def _message(self, stamp_msg, position, velocity, effort):
        msg = JointState(name=self._names, position=position.tolist(),
                         velocity=velocity.tolist(), effort=effort.tolist())
        msg.header.stamp = stamp_msg
        return msg


main = main_for(SimNode)

if __name__ == '__main__':
    main()
