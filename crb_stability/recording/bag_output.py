"""The analyser's ``--write-bag`` output: the input topics as read, ``/stability`` as published."""

import os
from pathlib import Path
import shutil

from .reader import JOINT_STATE
from ..errors import MalformedMessage
from ..serde import ros1_joint_state_to_cdr


class BagOutput:
    """The ``--write-bag`` recording: input topics as read, ``/stability`` as published."""

    def __init__(self, path, connections, ros1):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores
        self.path = Path(path)
        # Written as OUT inside OUT.partial/: rosbags names the storage file after the bag's
        # folder (OUT.mcap, and metadata.yaml says so), so the folder must be called OUT.
        self.partial = self.path.with_name(self.path.name + '.partial')
        shutil.rmtree(self.partial, ignore_errors=True)
        self.partial.mkdir(parents=True)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.ros1 = ros1
        self.writer = Writer(self.partial / self.path.name, version=9,
                             storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.inputs = {}
        for connection in connections:
            if connection.topic not in self.inputs:
                self.inputs[connection.topic] = self.writer.add_connection(
                    connection.topic, JOINT_STATE, typestore=self.typestore)
        self.stability = self.writer.add_connection(
            '/stability', 'diagnostic_msgs/msg/DiagnosticArray', typestore=self.typestore)
        self.scores = self.writer.add_connection(
            '/stability_scores', 'std_msgs/msg/Float64MultiArray', typestore=self.typestore)
        self.vibration = self.writer.add_connection(
            '/vibration', 'diagnostic_msgs/msg/DiagnosticArray', typestore=self.typestore)
        self.frequencies = self.writer.add_connection(
            '/vibration_frequencies', 'std_msgs/msg/Float64MultiArray', typestore=self.typestore)

    def write(self, entries):
        """Write ``(time_ns, connection, bytes)`` entries in time order."""
        entries.sort(key=lambda entry: entry[0])
        for stamp, connection, data in entries:
            self.writer.write(connection, int(stamp), data)

    def input_bytes(self, raw):
        """Return the CDR bytes of an input message (ROS 1 messages are converted)."""
        if self.ros1:
            try:
                return ros1_joint_state_to_cdr(raw)
            except MalformedMessage:
                return bytes(raw)           # written as read; counted as malformed anyway
        return bytes(raw)

    def close(self, keep):
        """Close; move the bag to its name if ``keep``, else remove it."""
        self.writer.close()
        if keep:
            shutil.rmtree(self.path, ignore_errors=True)
            os.replace(self.partial / self.path.name, self.path)
        shutil.rmtree(self.partial, ignore_errors=True)
