"""
Recordings opened with rosbags: rosbag2 (sqlite3, MCAP) and ROS 1 bags, read as one.

A recording that was cut off (no metadata.yaml, an MCAP without its footer) is read by
:mod:`.salvage` as far as it goes. The analysis reads batches (:meth:`Recording.batches`); one
whole MCAP file is read for them by :mod:`.mcap_chunks`, chunk by chunk.
"""

from pathlib import Path

from .batches import batches_of
from .decompression import bound_ros1_chunks, expanded
from .mcap_chunks import check_chunks, McapChunks
from .merged import MergedRecordings
from .salvage import compressed_by_rosbag2, needs_salvage, SalvagedRecording, storage_files
from ..errors import AnalysisError, McapChunkError

JOINT_STATE = 'sensor_msgs/msg/JointState'
STRING = 'std_msgs/msg/String'


class Recording:
    """
    Bags opened with rosbags, read as one recording.

    One rosbag2 recording is read with ``rosbags.rosbag2.Reader``, several with
    :class:`.merged.MergedRecordings` (a Reader each, merged in time order); ROS 1 bags with
    ``rosbags.highlevel.AnyReader``.
    """

    def __init__(self, reader, ros1, chunks=None):
        self.reader = reader
        #: the McapChunks of a recording in one whole MCAP file (None: rosbags reads batches)
        self.chunks = chunks
        self.ros1 = ros1
        self.connections = reader.connections
        self.topics = reader.topics
        self.start_time = reader.start_time
        self.end_time = reader.end_time
        #: warnings found while opening (none: a whole recording)
        self.notes = []

    def messages(self, connections):
        """Yield ``(connection, receive time [ns], raw bytes)`` in time order (zstd: expanded)."""
        return expanded(self.reader.messages(connections=connections))

    def batches(self, connections_by_kind, size, keep_order=False):
        """
        Yield the messages of the connections as Batches of ``size`` (:func:`.batches_of`).

        One whole MCAP file gives batches of whole chunks of at least ``size`` messages
        (:mod:`.mcap_chunks`), except when ``keep_order`` asks for the messages as read.
        """
        if self.chunks is None or keep_order:
            return batches_of(self, connections_by_kind, size, keep_order)
        kinds = {(c.topic, c.msgtype): kind for kind, group in enumerate(connections_by_kind)
                 for c in group}
        return self.chunks.batches(kinds, len(connections_by_kind), size)

    def close(self):
        """Close the bags."""
        self.reader.close()


def open_recording(paths):
    """Open bags (:class:`Recording`); raise AnalysisError with what is wrong."""
    paths = [Path(p) for p in paths]
    for path in paths:
        if not path.exists():
            raise AnalysisError(f'{path}: no such file or directory')
        if path.is_dir() and not (path / 'metadata.yaml').is_file() \
                and not storage_files(path):
            raise AnalysisError(f'{path}: not a rosbag2 recording (a directory without '
                                'metadata.yaml or .mcap / .db3 files)')
        if path.is_file() and path.suffix not in ('.bag', '.mcap', '.db3'):
            raise AnalysisError(f'{path}: not a recording (expected a rosbag2 directory, an '
                                '.mcap or .db3 file, or a ROS 1 .bag)')
    if len({p.suffix == '.bag' for p in paths}) > 1:
        raise AnalysisError('ROS 1 .bag files and rosbag2 recordings cannot be mixed')
    ros1 = paths[0].suffix == '.bag'
    if not ros1 and any(needs_salvage(p) or compressed_by_rosbag2(p) for p in paths):
        return SalvagedRecording(paths)
    try:
        reader = _reader(paths, ros1)
        reader.open()
        if ros1:
            bound_ros1_chunks(reader.readers)
        chunks = _chunks(paths, reader)
        if chunks is None and not ros1:
            # rosbags decompresses a chunk without a limit: each is checked within its
            # header's size first (a decompression bomb ends here, in one line).
            for path in paths:
                for file in (storage_files(path) if path.is_dir() else [path]):
                    if file.suffix == '.mcap':
                        check_chunks(file)
        return Recording(reader, ros1, chunks)
    except McapChunkError as err:
        raise AnalysisError(f'corrupt recording ({err})') from None
    except Exception as err:          # rosbags, sqlite, mcap and yaml errors: all bad input
        raise AnalysisError(f'{", ".join(map(str, paths))}: cannot read the recording '
                            f'({type(err).__name__}: {err})') from None


def _reader(paths, ros1):
    """Return the (unopened) reader of ``paths``: one rosbag2 recording, several, or ROS 1."""
    if ros1:
        from rosbags.highlevel import AnyReader
        return AnyReader(paths)
    if len(paths) == 1:
        from rosbags.rosbag2 import Reader
        return Reader(paths[0])
    return MergedRecordings(paths)


def _chunks(paths, reader):
    """Return the McapChunks of a rosbag2 recording in one MCAP file, else None (rosbags)."""
    if len(paths) != 1 or paths[0].suffix == '.bag':
        return None
    path = paths[0]
    files = storage_files(path) if path.is_dir() else [path]
    if len(files) != 1 or files[0].suffix != '.mcap' or reader.compression_mode:
        return None        # split files, sqlite, per-file or per-message compression: rosbags
    return McapChunks.scan(files[0])


def _topics_text(reader):
    return ', '.join(f'{name} ({info.msgtype})' for name, info in sorted(reader.topics.items()))


def select_connections(reader, topic):
    """
    Return the connections of ``topic`` (a JointState topic), or raise AnalysisError.

    Where the topic also carries another type (recordings merged from several sources), its
    JointState connections are read, and a note on ``reader.notes`` (code ``other_types``)
    says what else it carries and how many of those messages are not read.
    """
    connections = _typed(reader, topic, JOINT_STATE)
    if not connections:
        raise AnalysisError(f'no topic {topic} in the recording; it has: '
                            f'{_topics_text(reader) or "no topics"}')
    others = [c for c in reader.connections if c.topic == topic and c.msgtype != JOINT_STATE]
    if others:
        types = ', '.join(sorted({c.msgtype for c in others}))
        reader.notes.append({'code': 'other_types', 'joints': [], 'message': (
            f'topic {topic} also carries {types} ({sum(c.msgcount for c in others)} '
            f'message(s), not read): its {JOINT_STATE} messages are read')})
    return connections


def _typed(reader, topic, msgtype):
    """
    Return the connections of ``topic`` of ``msgtype`` (maybe none).

    AnalysisError where the topic is there but carries no ``msgtype`` at all.
    """
    connections = [c for c in reader.connections if c.topic == topic]
    typed = [c for c in connections if c.msgtype == msgtype]
    if connections and not typed:
        wrong = sorted({c.msgtype for c in connections})
        raise AnalysisError(f'topic {topic} has type {", ".join(wrong)}; expected {msgtype}')
    return typed


def recorded_text(paths, topic):
    """
    Return the last std_msgs/String on ``topic`` in the recording ``paths``, or None.

    ``ros2 bag record`` keeps a transient-local topic's message (robot_state_publisher's
    ``/robot_description``) however early it was published. ``topic`` is read from the root
    (``robot_description`` as ``/robot_description``). Raises AnalysisError: unreadable, or
    the topic of another type.
    """
    name = topic if topic.startswith('/') else '/' + topic
    recording = open_recording(paths)
    try:
        connections = _typed(recording, name, STRING)
        last = None
        for _, _, raw in recording.messages(connections) if connections else ():
            last = bytes(raw)
    finally:
        recording.close()
    return None if last is None else _string(last, recording.ros1, name)


def _string(raw, ros1, topic):
    """
    Return the text of a serialized std_msgs/String (CDR: after its 4-byte header).

    Bytes that are not UTF-8 become U+FFFD (a URDF is XML: the parser then names the place).
    """
    start = 0 if ros1 else 4
    if len(raw) < start + 4:
        raise AnalysisError(f'topic {topic}: a message too short for a std_msgs/String')
    size = int.from_bytes(raw[start:start + 4], 'little')
    text = raw[start + 4:start + 4 + size]
    if len(text) != size:
        raise AnalysisError(f'topic {topic}: a std_msgs/String of {size} bytes in a message '
                            f'of {len(raw)}')
    # CDR counts the string's terminating NUL, ROS 1 does not
    return (text if ros1 else text[:-1]).decode('utf-8', 'replace')
