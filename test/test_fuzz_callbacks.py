"""
Fuzzing monitor_node's message handling in-process: garbage never raises nor poisons.

The node takes messages serialized (as DDS delivers them), so the fuzzed messages are serialized
by rclpy and some of them then corrupted byte by byte.
"""

from crb_stability.model import FlexibleJointArm
from crb_stability.params import load_robot_params
import numpy as np
import pytest

pytestmark = pytest.mark.ros

NAMES = [f'joint_{i}' for i in range(1, 7)]
NAME_POOL = NAMES + ['gripper', '', 'joint_1 ', 'JOINT_1', 'joint_7']
VALUE_POOL = [0.0, -0.0, 1.0, -1.5, 1e308, -1e308, float('nan'), float('inf'), float('-inf'),
              5e-324]
FUZZ_MESSAGES = 10000
LAST_FUZZ_SEC = 2 ** 31 - 1000       # the valid stream comes later than any fuzzed stamp


def _values(rng, size):
    return [VALUE_POOL[i] if i < len(VALUE_POOL) else float(rng.normal(0.0, 10.0))
            for i in rng.integers(0, 2 * len(VALUE_POOL), size)]


def _random_state(rng, JointState):
    msg = JointState()
    msg.header.stamp.sec = int(rng.integers(0, LAST_FUZZ_SEC))
    msg.header.stamp.nanosec = int(rng.integers(0, 10 ** 9))
    if rng.random() < 0.4:                       # anything at all
        picks = rng.integers(0, len(NAME_POOL), rng.integers(0, 9))
        msg.name = [NAME_POOL[i] for i in picks]
        msg.position, msg.velocity, msg.effort = (_values(rng, rng.integers(0, 9))
                                                  for _ in range(3))
        return msg
    # A valid message with one to three mutations.
    msg.name = list(rng.permutation(NAMES))
    msg.position, msg.velocity, msg.effort = (list(rng.normal(0.0, 1.0, 6)) for _ in range(3))
    for _ in range(rng.integers(1, 4)):
        field = ('position', 'velocity', 'effort')[rng.integers(0, 3)]
        values = list(getattr(msg, field))
        names = list(msg.name)
        choice = rng.integers(0, 6)
        if choice == 0 and values:                   # one value short
            values.pop(int(rng.integers(0, len(values))))
        elif choice == 1 and values:                 # one value replaced (NaN, inf, huge, ...)
            values[int(rng.integers(0, len(values)))] = _values(rng, 1)[0]
        elif choice == 2 and names:                  # one name replaced (unknown, empty, dup)
            names[int(rng.integers(0, len(names)))] = NAME_POOL[rng.integers(0, len(NAME_POOL))]
        elif choice == 3:                            # no names
            names = []
        elif choice == 4:                            # a stamp far back
            msg.header.stamp.sec = 0
        else:                                        # all values from the pool
            values = _values(rng, 6)
        msg.name = names
        setattr(msg, field, values)
    return msg


def _valid_stream(JointState, start_sec, steps=300, dt=0.01):
    """Joint and motor states of a simulated arm under a sine voltage, 100 Hz."""
    arm = FlexibleJointArm(load_robot_params())
    t = np.arange(steps) * dt
    voltages = 6.0 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.ones(6)
    states = arm.simulate(voltages, dt)[1:]
    out = arm.outputs(states, voltages)
    stream = []
    for k in range(steps):
        nanosec = int(round(k * dt * 1e9))
        stamp = (start_sec + nanosec // 10 ** 9, nanosec % 10 ** 9)
        joint = JointState(name=NAMES, position=list(out.link_position[k]),
                           velocity=list(out.link_velocity[k]), effort=list(out.spring_torque[k]))
        motor = JointState(name=NAMES, position=list(out.motor_position[k]),
                           velocity=list(out.motor_velocity[k]), effort=list(out.motor_torque[k]))
        for msg in (joint, motor):
            msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        stream.append((motor, joint))
    return stream


def _serialized(rng, msg):
    from rclpy.serialization import serialize_message
    data = bytearray(serialize_message(msg))
    if rng.random() < 0.1 and data:                 # corrupted on the way (a bag, a bridge)
        for _ in range(rng.integers(1, 4)):
            data[rng.integers(0, len(data))] = int(rng.integers(0, 256))
    if rng.random() < 0.05:
        data = data[:rng.integers(0, len(data) + 1)]  # truncated
    return bytes(data)


def test_fuzzed_callbacks_never_raise_and_leave_no_trace(rclpy_context):
    from crb_stability.monitor import REJECTION_REASONS
    from crb_stability.ros import MonitorNode
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    fuzzed = MonitorNode(cli_args=['--ros-args', '-r', '__node:=fuzzed_monitor',
                                   '-p', 'stability_rate_hz:=0.0'])
    fresh = MonitorNode(cli_args=['--ros-args', '-r', '__node:=fresh_monitor',
                                  '-p', 'stability_rate_hz:=0.0'])
    try:
        rng = np.random.default_rng(2023)
        for k in range(FUZZ_MESSAGES):
            data = _serialized(rng, _random_state(rng, JointState))
            if k % 3:
                fuzzed._on_joint_state(data)      # publishes an array when accepted (rate 0)
            else:
                fuzzed._on_motor_state(data)
        counts = fuzzed._monitor.rejected
        assert sum(counts.values()) > FUZZ_MESSAGES / 3
        # Every reason occurs ("frozen" needs 2 s of identical values: not fuzzed here).
        for reason in REJECTION_REASONS:
            if reason != 'frozen':
                assert counts[reason] > 0, reason
        graded = []
        for node in (fuzzed, fresh):
            for motor, joint in _valid_stream(JointState, LAST_FUZZ_SEC + 100):
                node._on_motor_state(serialize_message(motor))
                node._on_joint_state(serialize_message(joint))
            # Graded right after its own stream: on a slow machine, feeding the other node
            # could take longer than stale_timeout.
            graded.append(node._monitor.assess(node._now_ns()))
        after, clean = graded
        assert clean.valid.all() and after.valid.all()
        np.testing.assert_array_equal(after.grade, clean.grade)
        np.testing.assert_array_equal(after.score, clean.score)
        np.testing.assert_array_equal(after.acceleration, clean.acceleration)
        np.testing.assert_array_equal(after.deflection, clean.deflection)
    finally:
        fuzzed.destroy_node()
        fresh.destroy_node()
