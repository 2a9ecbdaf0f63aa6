"""Bags written with rosbags, in any storage: JointStates serialized as a recorder would."""

import numpy as np

from .reader import JOINT_STATE

STORAGES = ('mcap', 'sqlite3', 'ros1')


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
