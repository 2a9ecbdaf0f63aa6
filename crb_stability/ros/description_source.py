"""
monitor_node's ``robot_description_topic``: the arm's URDF taken from a topic, as published.

robot_state_publisher publishes its ``robot_description`` on ``/robot_description``
(std_msgs/String) reliable and transient local: a subscriber that comes later still gets the
last message. :class:`DescriptionSource` subscribes with that QoS and sets the node's own
``robot_description`` parameter from each new message, through the node's parameter
validation: a URDF that cannot be the arm is refused with its reason (logged, the one in force
kept), one that is taken restarts the windows and is logged (``report_description``).
"""

from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

__all__ = ['DescriptionSource', 'DESCRIPTION_QOS']

#: robot_state_publisher's QoS for robot_description: the last message kept for late joiners.
DESCRIPTION_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


class DescriptionSource:
    """Set ``node``'s ``robot_description`` from the std_msgs/String messages on ``topic``."""

    def __init__(self, node, topic):
        self._node, self._topic = node, topic
        self._last = self._pending = None     # the last text received; the one to take
        node.create_subscription(String, topic, self._on_message, DESCRIPTION_QOS)
        # Taken from a guard condition's callback, not the subscription's: setting the
        # parameter re-creates the node's timers, and an executor re-reads its entities after
        # a guard condition's callback (LeanExecutor does after timers, services and guards).
        self._guard = node.create_guard_condition(self._take)

    def _on_message(self, message):
        if message.data != self._last:
            self._last = self._pending = message.data
            self._guard.trigger()

    def _take(self):
        text, self._pending = self._pending, None
        if text is None:
            return
        logger = self._node.get_logger()
        result = self._node.set_parameters([Parameter('robot_description',
                                                      Parameter.Type.STRING, text)])[0]
        if result.successful:
            logger.info(f'robot_description taken from {self._topic} ({len(text)} characters)')
        else:
            logger.error(f'robot_description from {self._topic} refused: {result.reason}')
