"""
The baseline of the end-to-end benchmark: the least an rclpy node can do per joint state.

Answers every ``joint_states`` message with a DiagnosticArray of the same shape as
monitor_node's (one status per joint, six KeyValues each, stamped with the joint state's
stamp), computing nothing, spun by rclpy's SingleThreadedExecutor. It takes what monitor_node
would take under the same parameters: ``motor_states`` with ``deflection_source:
dual_encoder`` and the command topic while vibration is monitored, each taken raw (serialized:
the cheapest take) and dropped; ``inputs: joint_states`` (``-p inputs:=joint_states``) takes
the joint states alone, as the relay did before 2026-12-22. ``python -m bench.relay``.
"""

from crb_stability.params import read_params_file
from crb_stability.ros import main_for
from crb_stability.ros.monitor_node import optional_inputs
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

KEYS = ('grade', 'score', 'index', 'acceleration', 'deflection', 'moment_of_inertia')


class Relay(Node):
    """Subscribe joint_states, publish a same-shaped stability array per message."""

    NODE_NAME = 'relay'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        qos = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, 'joint_states', self._on_joint_state, qos)
        self._publisher = self.create_publisher(DiagnosticArray, 'stability', 10)
        # The monitor's subscriptions under the same parameters (its defaults: the package's).
        defaults = read_params_file(None)
        values = {name: self.declare_parameter(name, defaults[name]).value
                  for name in ('deflection_source', 'command_topic', 'vibration.enabled')}
        if self.declare_parameter('inputs', 'monitor').value == 'monitor':
            motor, command = optional_inputs(values)
            for topic in (['motor_states'] if motor else []) + (
                    [values['command_topic']] if command else []):
                self.create_subscription(JointState, topic, lambda data: None, qos, raw=True)

    def _on_joint_state(self, msg):
        array = DiagnosticArray()
        array.header.stamp = msg.header.stamp
        array.status = [DiagnosticStatus(level=DiagnosticStatus.OK, name=name, message='ok',
                                         hardware_id='relay',
                                         values=[KeyValue(key=k, value='0.0') for k in KEYS])
                        for name in msg.name]
        self._publisher.publish(array)


# The baseline is plain rclpy: its SingleThreadedExecutor, one callback per message.
main = main_for(Relay, SingleThreadedExecutor)

if __name__ == '__main__':
    main()
