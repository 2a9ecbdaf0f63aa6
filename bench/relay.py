"""
The baseline of the end-to-end benchmark: the least an rclpy node can do per joint state.

Answers every ``joint_states`` message with a DiagnosticArray of the same shape as
monitor_node's (one status per joint, six KeyValues each, stamped with the joint state's
stamp), computing nothing, spun by the same executor loop as the package's nodes.
``python -m bench.relay``.
"""

from crb_stability.ros import main_for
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
