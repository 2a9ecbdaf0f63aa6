"""
A simulated recording: what sim_node publishes, written to a bag as ``ros2 bag record`` would.

``python -m crb_stability.recording OUT [--seconds S] [--rate-hz R] [--storage mcap|sqlite3|ros1]
[--params-file F] [--no-velocity] [--no-motor-states]`` simulates the arm of the parameters file
(the packaged CRB 15000 by default) under sim_node's voltage profile, and writes
``/joint_states`` and ``/motor_states`` (sensor_msgs/JointState, the same content as sim_node's)
with receive times a little after the stamps, motor state first, as the topics arrive from
sim_node. Messages are serialized and the bag written by the ``rosbags`` library. Use it to try
``stability_analyze`` without a robot (README, worked example).
"""

import argparse
from pathlib import Path
import sys

import numpy as np

from .dynamics import FlexibleJointArm
from .params import read_params_files, RobotParams
from .profiles import voltage_profile

STORAGES = ('mcap', 'sqlite3', 'ros1')
JOINT_STATE = 'sensor_msgs/msg/JointState'
#: Receive time after the stamp [ns] of the motor and the joint state (sim_node to recorder).
ARRIVAL_DELAY_NS = (300_000, 350_000)


class Stream:
    """A simulated stream: stamps [ns] and the sensor readings of every step."""

    def __init__(self, values, rate_hz, seconds, start_ns=1_700_000_000_000_000_000,
                 noise_std=None, seed=0):
        robot = RobotParams.from_values(values)
        arm = FlexibleJointArm(robot)
        steps = int(round(seconds * rate_hz))
        dt = 1.0 / rate_hz
        time = np.arange(steps) * dt
        voltages = np.array([voltage_profile(
            values['voltage_profile'], t, values['voltage_amplitude'],
            robot.armature_voltage_max, values['voltage_frequency'],
            values['chirp_end_frequency'], values['chirp_duration'], values['step_time'])
            for t in time])
        self.states = arm.simulate(voltages, dt)[1:]            # state k holds at (k + 1) dt
        self.outputs = arm.outputs(self.states, voltages)
        self.link_acceleration = arm.link_acceleration(self.states)
        self.robot = robot
        self.stamps_ns = start_ns + np.round(np.arange(1, steps + 1) * dt * 1e9).astype(np.int64)
        std = values['sensor_noise_std'] if noise_std is None else noise_std
        rng = np.random.default_rng(seed)
        self.noise = rng.normal(0.0, std, size=(4,) + self.states.shape[:2]) if std > 0 else \
            np.zeros((4,) + self.states.shape[:2])

    def joint_states(self):
        """Return (position, velocity, effort) of joint_states, each (steps, n)."""
        out = self.outputs
        return (out.link_position + self.noise[0], out.link_velocity + self.noise[1],
                out.spring_torque)

    def motor_states(self):
        """Return (position, velocity, effort) of motor_states, each (steps, n)."""
        out = self.outputs
        return (out.motor_position + self.noise[2], out.motor_velocity + self.noise[3],
                out.motor_torque)


def serializer(storage):
    """Return ``(typestore, serialize(fields) -> bytes)`` for a storage's message format."""
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS1_NOETIC if storage == 'ros1' else Stores.ROS2_JAZZY)
    JointState = store.types[JOINT_STATE]
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    ros1 = storage == 'ros1'

    def serialize(stamp_ns, names, position, velocity, effort, frame_id=''):
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        header = (Header(seq=0, stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)
                  if ros1 else Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id))
        msg = JointState(header=header, name=list(names),
                         position=np.asarray(position, dtype=np.float64),
                         velocity=np.asarray(velocity, dtype=np.float64),
                         effort=np.asarray(effort, dtype=np.float64))
        return store.serialize_ros1(msg, JOINT_STATE) if ros1 else \
            store.serialize_cdr(msg, JOINT_STATE)

    return store, serialize


def open_writer(path, storage):
    """Open a rosbags writer for ``storage``; return (writer, add_connection(topic, type))."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin, Writer
    store, _ = serializer(storage)
    if storage == 'ros1':
        writer = Writer1(path)
    else:
        writer = Writer(path, version=9, storage_plugin=StoragePlugin[storage.upper()])
    writer.open()

    def add(topic, msgtype=JOINT_STATE):
        return writer.add_connection(topic, msgtype, typestore=store)

    return writer, add


def write_messages(path, storage, messages):
    """
    Write a recording.

    ``messages`` are ``(topic, receive_time_ns, bytes)`` in receive order; every topic is a
    JointState topic.
    """
    writer, add = open_writer(path, storage)
    connections = {}
    try:
        for topic, when, data in messages:
            if topic not in connections:
                connections[topic] = add(topic)
            writer.write(connections[topic], int(when), data)
    finally:
        writer.close()


def write_stream(path, storage, stream, names, velocity=True, motor_states=True, topics=(
        '/joint_states', '/motor_states')):
    """Write a :class:`Stream` as sim_node's topics would be recorded."""
    _, serialize = serializer(storage)
    joint = stream.joint_states()
    motor = stream.motor_states()
    empty = np.zeros(0)

    def messages():
        for k, stamp in enumerate(stream.stamps_ns.tolist()):
            if motor_states:
                yield (topics[1], stamp + ARRIVAL_DELAY_NS[0],
                       serialize(stamp, names, motor[0][k], motor[1][k], motor[2][k]))
            yield (topics[0], stamp + ARRIVAL_DELAY_NS[1],
                   serialize(stamp, names, joint[0][k], joint[1][k] if velocity else empty,
                             joint[2][k]))

    write_messages(path, storage, messages())


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(prog='crb_stability.recording',
                                     description=__doc__.split('\n')[1])
    parser.add_argument('out', type=Path, help='bag to write (a directory for rosbag2, a .bag '
                        'file for ros1)')
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--rate-hz', type=float, default=100.0)
    parser.add_argument('--storage', choices=STORAGES, default='mcap')
    parser.add_argument('--params-file', action='append', default=[], metavar='F')
    parser.add_argument('-p', action='append', default=[], metavar='NAME:=VALUE', dest='set')
    parser.add_argument('--no-velocity', action='store_true',
                        help='empty velocity arrays, as a position-only driver sends')
    parser.add_argument('--no-motor-states', action='store_true')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    values = read_params_files([None] + args.params_file, 'sim_node', args.set)
    stream = Stream(values, args.rate_hz, args.seconds)
    write_stream(args.out, args.storage, stream, stream.robot.joint_names,
                 velocity=not args.no_velocity, motor_states=not args.no_motor_states)
    print(args.out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
