"""The analyser's ``--write-bag`` output: the input topics as read, ``/stability`` as published."""

from .reader import JOINT_STATE
from .writer import is_marked_bag, MARK_KEY
from ..errors import MalformedMessage
from ..serde import ros1_joint_state_to_cdr
from ..targets import BagTarget

#: The mark of a ``--write-bag`` bag (:data:`~crb_stability.recording.writer.MARK_KEY`).
BAG_OUTPUT_MARK = 'stability_analyze --write-bag'


def bag_output_target(path, force=False):
    """Return the :class:`~crb_stability.targets.BagTarget` of ``--write-bag PATH``, claimed."""
    return BagTarget('--write-bag', path, lambda p: is_marked_bag(p, BAG_OUTPUT_MARK), force,
                     tool='stability_analyze --write-bag')


class BagOutput:
    """
    The ``--write-bag`` recording: input topics as read, ``/stability`` as published.

    ``target``: a path, or the :class:`~crb_stability.targets.BagTarget` already claimed
    (:func:`bag_output_target`). The bag is written aside and put in place by :meth:`close`.
    """

    def __init__(self, target, connections, ros1):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores
        self.target = target if isinstance(target, BagTarget) else bag_output_target(target)
        self.path = self.target.path
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.ros1 = ros1
        # Written as OUT in a fresh folder beside it: rosbags names the storage file after
        # the bag's folder (OUT.mcap, and metadata.yaml says so), so the folder must be OUT.
        self.writer = Writer(self.target.temporary, version=9,
                             storage_plugin=StoragePlugin.MCAP)
        self.writer.set_custom_data(MARK_KEY, BAG_OUTPUT_MARK)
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
        try:
            self.writer.close()
        except BaseException:
            self.target.discard()
            raise
        if keep:
            self.target.commit()
        else:
            self.target.discard()
