"""bringup runs both nodes in one process; stability_view prints the live table."""

import pytest

pytestmark = pytest.mark.ros


def test_bringup_with_view_publishes_and_prints(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    joints = listener.subscribe(JointState, 'joint_states')
    node = start_node('bringup', '--view')
    assert listener.spin_until(
        lambda: joints and arrays and all(s.level != b'\x03' for s in arrays[-1][1].status),
        20.0)
    listener.spin_for(1.0)
    assert node.stop() == 0, node.stderr      # Ctrl-C: a clean exit
    assert 'joint_1' in node.stdout and 'moment_of_inertia' in node.stdout
