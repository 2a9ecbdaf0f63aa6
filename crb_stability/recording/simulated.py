"""
A simulated recording: what sim_node publishes, written to a bag as ``ros2 bag record`` would.

The joint and motor states of a :class:`~crb_stability.model.Stream` get receive times a
little after their stamps, motor state first, as the topics arrive from sim_node; messages are
serialized and the bag written by the ``rosbags`` library (:mod:`.writer`).
"""

import numpy as np

from .writer import serializer, write_messages

#: Receive time after the stamp [ns] of the motor state, the joint state and the applied
#: voltage (sim_node to recorder).
ARRIVAL_DELAY_NS = (300_000, 350_000, 380_000)


def write_stream(path, storage, stream, names, velocity=True, motor_states=True, topics=(
        '/joint_states', '/motor_states', '/applied_voltages'), applied_voltages=False,
        mark=None):
    """
    Write a :class:`Stream` as sim_node's topics would be recorded.

    ``applied_voltages``: also the voltage of each step (sim_node's ``applied_voltages``,
    the command), received after the joint state. ``mark``: as
    :func:`~crb_stability.recording.writer.open_writer` takes it.
    """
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
            if applied_voltages:
                yield (topics[2], stamp + ARRIVAL_DELAY_NS[2],
                       serialize(stamp, names, empty, empty, stream.voltages[k]))

    write_messages(path, storage, messages(), mark)
