"""
A listener run on a test host (a network namespace): prints what it hears as JSON lines.

``python host_probe.py TOPIC:TYPE ...`` with TYPE ``joint_state`` or ``stability``. Each line:
``{"topic", "t" (time.time() at arrival, shared by all namespaces), "stamp" [ns], ...}`` plus
the joint state's fields, or the statuses' levels and values. Reliable subscriptions, depth
1000. Stops on SIGINT or SIGTERM.
"""

import json
import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException


def _stamp(msg):
    return msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec


def main():
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    rclpy.init()
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = rclpy.create_node('host_probe')

    def emit(record):
        sys.stdout.write(json.dumps(record) + '\n')
        sys.stdout.flush()

    def joint_state(topic):
        return lambda msg: emit({'topic': topic, 't': time.time(), 'stamp': _stamp(msg),
                                 'name': list(msg.name), 'position': list(msg.position),
                                 'velocity': list(msg.velocity), 'effort': list(msg.effort)})

    def stability(topic):
        return lambda msg: emit({
            'topic': topic, 't': time.time(), 'stamp': _stamp(msg),
            'level': [s.level[0] for s in msg.status], 'name': [s.name for s in msg.status],
            'values': [{kv.key: kv.value for kv in s.values} for s in msg.status]})

    for argument in sys.argv[1:]:
        topic, kind = argument.rsplit(':', 1)
        msg_type, callback = {'joint_state': (JointState, joint_state),
                              'stability': (DiagnosticArray, stability)}[kind]
        node.create_subscription(msg_type, topic, callback(topic), 1000)
    emit({'topic': '', 'ready': True})
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
