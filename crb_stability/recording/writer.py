"""Bags written with rosbags, in any storage: JointStates serialized as a recorder would."""

import os

import numpy as np

from .reader import JOINT_STATE
from ..targets import read_capped

STORAGES = ('mcap', 'sqlite3', 'ros1')
#: The ``custom_data`` key of a rosbag2 bag's metadata.yaml that says which tool of the package
#: wrote it: the tool replaces a bag of its own, and nothing else, without ``--force``. A ROS 1
#: bag has no such field, so it carries no mark.
MARK_KEY = 'crb_stability.written_by'


def is_marked_bag(path, mark):
    """
    Whether ``path`` is a rosbag2 folder that ``mark`` wrote (:data:`MARK_KEY`), and only that.

    Only metadata.yaml and the storage files rosbags names after the folder may be there,
    each a regular file; metadata.yaml is read no further than 1 MiB.
    """
    name = os.path.basename(os.path.abspath(path))
    allowed = {'metadata.yaml', f'{name}.mcap', f'{name}.db3'}
    try:
        entries = list(os.scandir(path))
    except OSError:
        return False
    if not all(e.name in allowed and e.is_file(follow_symlinks=False) for e in entries):
        return False
    text = read_capped(os.path.join(path, 'metadata.yaml'))
    if text is None:
        return False
    import yaml
    try:
        data = yaml.safe_load(text)
        return data['rosbag2_bagfile_information']['custom_data'][MARK_KEY] == mark
    except (yaml.YAMLError, TypeError, KeyError, RecursionError):
        return False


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


def open_writer(path, storage, mark=None):
    """
    Open a rosbags writer for ``storage``; return (writer, add_connection(topic, type)).

    ``mark``: the tool that writes it, in a rosbag2 bag's metadata (:data:`MARK_KEY`).
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin, Writer
    store, _ = serializer(storage)
    if storage == 'ros1':
        writer = Writer1(path)
    else:
        writer = Writer(path, version=9, storage_plugin=StoragePlugin[storage.upper()])
        if mark is not None:
            writer.set_custom_data(MARK_KEY, mark)
    writer.open()

    def add(topic, msgtype=JOINT_STATE):
        return writer.add_connection(topic, msgtype, typestore=store)

    return writer, add


def write_messages(path, storage, messages, mark=None):
    """
    Write a recording.

    ``messages`` are ``(topic, receive_time_ns, bytes)`` in receive order; every topic is a
    JointState topic. ``mark``: as :func:`open_writer` takes it.
    """
    writer, add = open_writer(path, storage, mark)
    connections = {}
    try:
        for topic, when, data in messages:
            if topic not in connections:
                connections[topic] = add(topic)
            writer.write(connections[topic], int(when), data)
    finally:
        writer.close()
